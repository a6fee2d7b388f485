# The one-way layering (docs/ARCHITECTURE.md), checked as a test:
#   core/ includes nothing of io/ or ros/ and no ROS or yaml-cpp header;
#   io/ includes nothing of ros/ and no ROS header;
#   every source file is on docs/ARCHITECTURE.md's map of the tree.
add_test(NAME layering
         COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/layering.sh ${CMAKE_CURRENT_SOURCE_DIR})

# The code follows .clang-format (tests/format.sh).
add_test(NAME format COMMAND /bin/bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/format.sh ${CMAKE_CURRENT_SOURCE_DIR})
