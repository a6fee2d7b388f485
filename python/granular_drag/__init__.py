"""granular_drag: the rig's Python side.

    from granular_drag.rig_client import RigClient, force, velocity, held
    from granular_drag import controllers

The generated messages and services (granular_drag.msg, granular_drag.srv)
live in the same package in the devel space (catkin_python_setup)."""
