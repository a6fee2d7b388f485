# The example controllers and tools (issue 11): python/granular_drag is
# installed by catkin_python_setup(); the scripts go where rosrun looks.
catkin_install_python(PROGRAMS
  examples/pi_speed.py examples/force_ramp.py examples/velocity_drag.py examples/live_plot.py
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
