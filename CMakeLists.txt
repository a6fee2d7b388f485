cmake_minimum_required(VERSION 3.16)
project(granular_drag CXX)

# Release by default: the engine is a hot loop.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
option(GD_NATIVE "Build with -march=native (benchmarks on this machine only)" OFF)
option(GD_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

set(GD_WARNINGS -Wall -Wextra)

find_package(catkin REQUIRED COMPONENTS
  roscpp rosbag std_msgs std_srvs geometry_msgs visualization_msgs diagnostic_msgs
  diagnostic_updater rosgraph_msgs tf2_ros message_generation)
find_package(Eigen3 REQUIRED)
find_package(yaml-cpp REQUIRED)

add_message_files(DIRECTORY msg FILES StressGrid.msg SurfaceStress.msg)
generate_messages(DEPENDENCIES std_msgs)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES granular_drag_engine
  CATKIN_DEPENDS message_runtime roscpp rosbag std_msgs std_srvs geometry_msgs visualization_msgs
                 diagnostic_msgs diagnostic_updater rosgraph_msgs tf2_ros)

# ---------------------------------------------------------------- the engine (no ROS)
add_library(granular_drag_engine STATIC
  src/engine/scene.cpp
  src/engine/state.cpp
  src/engine/neighbors.cpp
  src/engine/packing.cpp
  src/engine/engine.cpp
  src/engine/observables.cpp
  src/engine/collision.cpp
  src/engine/checkpoint.cpp
  src/io/scene_file.cpp
  src/io/summary.cpp)

target_include_directories(granular_drag_engine PUBLIC include ${EIGEN3_INCLUDE_DIR})
target_link_libraries(granular_drag_engine PUBLIC yaml-cpp)
# compute.threads: the step on several cores (results bitwise independent of it)
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(granular_drag_engine PUBLIC OpenMP::OpenMP_CXX)
endif()
target_compile_options(granular_drag_engine PRIVATE ${GD_WARNINGS})
set_target_properties(granular_drag_engine PROPERTIES POSITION_INDEPENDENT_CODE ON)

function(gd_flags tgt)
  if(GD_NATIVE)
    target_compile_options(${tgt} PRIVATE -march=native)
  endif()
  if(GD_SANITIZE)
    target_compile_options(${tgt} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${tgt} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  endif()
endfunction()
gd_flags(granular_drag_engine)

# ---------------------------------------------------------------- ROS message conversion + bag writing
add_library(granular_drag_ros_io STATIC src/io/ros_conversions.cpp src/io/observer.cpp src/io/bag_recorder.cpp)
target_include_directories(granular_drag_ros_io PUBLIC include ${catkin_INCLUDE_DIRS} ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(granular_drag_ros_io PUBLIC granular_drag_engine ${catkin_LIBRARIES})
target_compile_options(granular_drag_ros_io PRIVATE ${GD_WARNINGS})
add_dependencies(granular_drag_ros_io ${PROJECT_NAME}_generate_messages_cpp)
gd_flags(granular_drag_ros_io)
set_target_properties(granular_drag_ros_io PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---------------------------------------------------------------- headless tool
add_executable(granular_drag_sim src/tools/granular_drag_sim.cpp src/tools/progress.cpp)
target_link_libraries(granular_drag_sim granular_drag_ros_io)
target_compile_options(granular_drag_sim PRIVATE ${GD_WARNINGS})
gd_flags(granular_drag_sim)

# ---------------------------------------------------------------- the ROS node (cmake/node.cmake)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/node.cmake)
  include(cmake/node.cmake)
endif()

# ---------------------------------------------------------------- benchmarks
add_executable(granular_drag_bench bench/bench_engine.cpp)
target_link_libraries(granular_drag_bench granular_drag_engine)
target_compile_options(granular_drag_bench PRIVATE ${GD_WARNINGS})
gd_flags(granular_drag_bench)

# ---------------------------------------------------------------- tests
if(CATKIN_ENABLE_TESTING)
  if(NOT TARGET tests)
    add_custom_target(tests)
  endif()
  file(GLOB GD_UNIT_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/unit/test_*.cpp)
  catkin_add_gtest(granular_drag_unit_tests tests/unit/main.cpp ${GD_UNIT_TESTS})
  target_link_libraries(granular_drag_unit_tests granular_drag_engine)
  target_compile_definitions(granular_drag_unit_tests PRIVATE GD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  target_compile_options(granular_drag_unit_tests PRIVATE ${GD_WARNINGS})
  gd_flags(granular_drag_unit_tests)
  add_dependencies(tests granular_drag_unit_tests granular_drag_sim)
  # the headless tool end to end: bad input, bag + summary, Ctrl-C
  add_test(NAME sim_tool COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/tools/test_sim_tool.py)
  set_tests_properties(sim_tool PROPERTIES TIMEOUT 600
    ENVIRONMENT "GD_SIM=$<TARGET_FILE:granular_drag_sim>;GD_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}")
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/tests_extra.cmake)
    include(cmake/tests_extra.cmake)
  endif()
endif()
if(CATKIN_ENABLE_TESTING AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/python_tests.cmake)
  include(cmake/python_tests.cmake)
endif()
