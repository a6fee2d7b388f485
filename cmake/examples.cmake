# The example controllers and tools (issue 11): python/granular_drag is
# installed by catkin_python_setup(); the scripts are installed where rosrun
# looks in an install space.  Plain install(PROGRAMS), not
# catkin_install_python: the latter also writes a relay of each script into
# devel/lib/granular_drag, and rosrun, which finds examples/ by searching the
# package folder, then saw every script twice and asked which to run instead
# of running it (ctest's rosrun_finds_executables checks one of them).  The
# scripts' shebang is /usr/bin/python3 already, so nothing needs rewriting.
install(PROGRAMS
  examples/pi_speed.py examples/force_ramp.py examples/velocity_drag.py examples/live_plot.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
