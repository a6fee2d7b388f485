# The ROS node (issue 3): included by CMakeLists.txt when present.
add_executable(granular_drag_node src/node/main.cpp src/node/drag_node.cpp)
target_include_directories(granular_drag_node PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/node)
find_package(Threads REQUIRED)
target_link_libraries(granular_drag_node granular_drag_ros_io ${catkin_LIBRARIES} Threads::Threads)
target_compile_options(granular_drag_node PRIVATE ${GD_WARNINGS})
add_dependencies(granular_drag_node ${PROJECT_NAME}_generate_messages_cpp)
if(COMMAND gd_flags)
  gd_flags(granular_drag_node)
endif()
# catkin's devel space: rosrun / roslaunch find it under lib/granular_drag
set_target_properties(granular_drag_node PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_BIN_DESTINATION})
install(TARGETS granular_drag_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
