# rosrun granular_drag granular_drag_node / granular_drag_sim / pi_speed.py (issue 11, item 8).
# rosrun looks in the package's catkin libexec dirs (devel/lib/granular_drag)
# and below the package folder, but skips every path under <package>/build/
# (its `! -regex ".*$pkgdir\/build\/.*"`), and the default devel space is
# build/devel.  So the build folder <package>/build gets a link
# <package>/devel -> build/devel: rosrun finds the executables through it,
# under a path outside build/.  Every other path stays as it is (build/devel/
# setup.bash, build/devel/lib/granular_drag/...).  Only for the build folder
# named build: a second build folder (e.g. build-asan) must not make rosrun
# see two executables of one name.  Kept out of git by .gitignore (/devel).
set(GD_ROSRUN_LINK "${CMAKE_CURRENT_SOURCE_DIR}/devel")
if(CMAKE_BINARY_DIR STREQUAL "${CMAKE_CURRENT_SOURCE_DIR}/build")
  if(IS_SYMLINK "${GD_ROSRUN_LINK}" OR NOT EXISTS "${GD_ROSRUN_LINK}")
    file(REMOVE "${GD_ROSRUN_LINK}")
    file(CREATE_LINK "build/devel" "${GD_ROSRUN_LINK}" SYMBOLIC)
    set(GD_ROSRUN_OK ON)
  else()
    message(WARNING "${GD_ROSRUN_LINK} exists and is not a link: rosrun will not find the executables")
  endif()
endif()
if(CATKIN_ENABLE_TESTING AND GD_ROSRUN_OK)
  # rosrun with the devel space sourced, as a user runs it after the quick start
  add_test(NAME rosrun_finds_executables
           COMMAND /bin/bash -c "source '${CATKIN_DEVEL_PREFIX}/setup.bash' && \
rosrun granular_drag granular_drag_sim --help | grep -q -- --scene && \
test \"$(rosrun --prefix echo granular_drag granular_drag_node)\" -ef '$<TARGET_FILE:granular_drag_node>' && \
test \"$(rosrun --prefix echo granular_drag granular_drag_sim)\" -ef '$<TARGET_FILE:granular_drag_sim>' && \
test \"$(rosrun --prefix echo granular_drag pi_speed.py)\" -ef '${CMAKE_CURRENT_SOURCE_DIR}/examples/pi_speed.py'")
endif()
