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

option(GD_WERROR "Treat warnings as errors (CI and the quick start's test build)" OFF)
set(GD_WARNINGS -Wall -Wextra)
if(GD_WERROR)
  list(APPEND GD_WARNINGS -Werror)
endif()

find_package(catkin REQUIRED COMPONENTS
  roscpp rosbag roslz4 std_msgs std_srvs geometry_msgs visualization_msgs diagnostic_msgs
  diagnostic_updater rosgraph_msgs tf2_ros message_generation actionlib actionlib_msgs dynamic_reconfigure)
find_package(yaml-cpp REQUIRED)

# the Python package python/granular_drag (RigClient, controllers: issue 11);
# before generate_dynamic_reconfigure_options, which adds granular_drag.cfg to it
catkin_python_setup()
add_message_files(DIRECTORY msg FILES StressGrid.msg SurfaceStress.msg DriveCommand.msg RigState.msg)
add_service_files(DIRECTORY srv FILES Step.srv Reset.srv SaveCheckpoint.srv)
add_action_files(DIRECTORY action FILES Advance.action)
generate_messages(DEPENDENCIES std_msgs actionlib_msgs)
# the node's run-time parameters (cfg/Rig.cfg); before catkin_package()
generate_dynamic_reconfigure_options(cfg/Rig.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES granular_drag_core granular_drag_io
  CATKIN_DEPENDS message_runtime roscpp rosbag roslz4 std_msgs std_srvs geometry_msgs visualization_msgs
                 diagnostic_msgs diagnostic_updater rosgraph_msgs tf2_ros actionlib actionlib_msgs dynamic_reconfigure)

# Three layers, one-way (docs/ARCHITECTURE.md):
#   core/  the DEM engine: plain C++17, no ROS, no files      -> granular_drag_core
#   io/    scene files, checkpoints, summaries: no ROS         -> granular_drag_io
#   ros/   messages, bags, the node                            -> granular_drag_ros
# cmake/layering.cmake (ctest layering) fails if a core file includes io/ or
# ros/ headers, or an io file includes ros/ headers.
function(gd_flags tgt)
  target_compile_options(${tgt} PRIVATE ${GD_WARNINGS})
  if(GD_NATIVE)
    target_compile_options(${tgt} PRIVATE -march=native)
  endif()
  if(GD_SANITIZE)
    target_compile_options(${tgt} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${tgt} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  endif()
endfunction()

# ---------------------------------------------------------------- core: the engine (no ROS, no io)
file(GLOB GD_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/*.cpp)
add_library(granular_drag_core STATIC ${GD_CORE_SOURCES})
target_include_directories(granular_drag_core PUBLIC include)
# compute.threads: the step on several cores; the rig controller's sim thread
find_package(Threads REQUIRED)
target_link_libraries(granular_drag_core PUBLIC Threads::Threads)
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(granular_drag_core PUBLIC OpenMP::OpenMP_CXX)
endif()
set_target_properties(granular_drag_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
gd_flags(granular_drag_core)
# Two flags that change no result and let the compiler vectorise the half
# kick (docs/PERFORMANCE.md, "The kernel at t_c/50"):
#   -fno-math-errno     nothing in the engine reads errno: sqrt is one
#                       instruction, not a check and a possible library call;
#   -fno-trapping-math  no FP trap is ever enabled (nothing calls
#                       feenableexcept): both arms of a select may be
#                       computed, so a loop with selects is if-converted.
# Neither allows reassociation or contraction, so every sum keeps its order
# and its bits (sqrt and divisions are correctly rounded in any form); the
# golden state hashes are unchanged.  And one that keeps it so:
#   -ffp-contract=off   no a * b + c fused into one FMA (GNU C++ contracts by
#                       default wherever the target has FMA, as the AVX-512
#                       clone does), so every function clone computes the
#                       baseline's bits.
target_compile_options(granular_drag_core PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)

# ---------------------------------------------------------------- io: files (no ROS)
file(GLOB GD_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/io/*.cpp)
add_library(granular_drag_io STATIC ${GD_IO_SOURCES})
target_link_libraries(granular_drag_io PUBLIC granular_drag_core yaml-cpp)
set_target_properties(granular_drag_io PROPERTIES POSITION_INDEPENDENT_CODE ON)
gd_flags(granular_drag_io)

# ---------------------------------------------------------------- ros: message conversion + bag writing
file(GLOB GD_ROS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/ros/*.cpp)
add_library(granular_drag_ros STATIC ${GD_ROS_SOURCES})
target_include_directories(granular_drag_ros PUBLIC include ${catkin_INCLUDE_DIRS} ${CATKIN_DEVEL_PREFIX}/include)
target_link_libraries(granular_drag_ros PUBLIC granular_drag_io ${catkin_LIBRARIES})
add_dependencies(granular_drag_ros ${PROJECT_NAME}_generate_messages_cpp)
set_target_properties(granular_drag_ros PROPERTIES POSITION_INDEPENDENT_CODE ON)
gd_flags(granular_drag_ros)

# ---------------------------------------------------------------- headless tool
add_executable(granular_drag_sim src/tools/granular_drag_sim.cpp src/tools/progress.cpp src/tools/sim_checks.cpp
               src/tools/sim_options.cpp)
target_link_libraries(granular_drag_sim granular_drag_ros)
gd_flags(granular_drag_sim)

# ---------------------------------------------------------------- the ROS node (cmake/node.cmake)
include(cmake/node.cmake)
include(cmake/rosrun.cmake)  # rosrun finds the executables (a devel link outside build/)

# ---------------------------------------------------------------- example controllers (Python)
include(cmake/examples.cmake)

# ---------------------------------------------------------------- benchmarks
add_executable(granular_drag_bench bench/bench_engine.cpp)
target_link_libraries(granular_drag_bench granular_drag_core)
gd_flags(granular_drag_bench)

# ---------------------------------------------------------------- tests
if(CATKIN_ENABLE_TESTING)
  if(NOT TARGET tests)
    add_custom_target(tests)
  endif()
  file(GLOB GD_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/unit/test_*.cpp)
  catkin_add_gtest(granular_drag_unit_tests tests/unit/main.cpp ${GD_UNIT_TESTS})
  target_link_libraries(granular_drag_unit_tests granular_drag_io)
  target_compile_definitions(granular_drag_unit_tests PRIVATE GD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  gd_flags(granular_drag_unit_tests)
  add_dependencies(tests granular_drag_unit_tests granular_drag_sim)
  # the headless tool end to end: bad input, bag + summary, Ctrl-C
  add_test(NAME sim_tool COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/tools/test_sim_tool.py)
  set_tests_properties(sim_tool PROPERTIES TIMEOUT 600
    ENVIRONMENT "GD_SIM=$<TARGET_FILE:granular_drag_sim>;GD_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}")
  # the ROS shell's own unit tests (the bag writer against rosbag::Bag)
  file(GLOB GD_ROS_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/ros_unit/test_*.cpp)
  catkin_add_gtest(granular_drag_ros_unit_tests tests/unit/main.cpp ${GD_ROS_UNIT_TESTS})
  target_link_libraries(granular_drag_ros_unit_tests granular_drag_ros)
  add_dependencies(granular_drag_ros_unit_tests ${PROJECT_NAME}_gencfg)  # test_rig_config.cpp reads RigConfig.h
  gd_flags(granular_drag_ros_unit_tests)
  add_dependencies(tests granular_drag_ros_unit_tests)
  include(cmake/tests_extra.cmake)
  include(cmake/python_tests.cmake)
  include(cmake/layering.cmake)
endif()
