# The rig's rostests (issue 3): included by CMakeLists.txt inside CATKIN_ENABLE_TESTING.
find_package(rostest REQUIRED)
file(GLOB GD_ROSTESTS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/tests/rostest/*.test)
foreach(t ${GD_ROSTESTS})
  add_rostest(${t} DEPENDENCIES granular_drag_node ${PROJECT_NAME}_generate_messages_py)
endforeach()
if(TARGET granular_drag_node)
  add_dependencies(tests granular_drag_node ${PROJECT_NAME}_generate_messages_py)
endif()
