# The ROS node (issue 3).
file(GLOB GD_NODE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/ros/node/*.cpp)
add_executable(granular_drag_node ${GD_NODE_SOURCES})
target_include_directories(granular_drag_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/ros/node)
find_package(Threads REQUIRED)
target_link_libraries(granular_drag_node granular_drag_ros ${catkin_LIBRARIES} Threads::Threads)
add_dependencies(granular_drag_node ${PROJECT_NAME}_generate_messages_cpp ${PROJECT_NAME}_gencfg)
gd_flags(granular_drag_node)
# catkin's devel space: rosrun / roslaunch find it under lib/granular_drag
set_target_properties(granular_drag_node PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS granular_drag_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
