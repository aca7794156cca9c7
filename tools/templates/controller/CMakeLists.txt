# @NAME@: a torquelab controller plugin, built outside torquelab's tree.
#   cmake -S . -B build [-DCMAKE_PREFIX_PATH=<torquelab's install prefix>]   (not needed for the .deb's /usr)
#   cmake --build build        builds build/lib@NAME@.so, then checks it (torquelab check-plugin)
#   ctest --test-dir build     runs test/test_@NAME@.cpp
#   torquelab load $PWD/build/lib@NAME@.so && torquelab switch @NAME@      (with a stack up)
#   edit, rebuild, then: torquelab reload @NAME@                           (hot reload, no torque step)
cmake_minimum_required(VERSION 3.22)
project(@NAME@ LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(torquelab 0.1 REQUIRED)

# lib@NAME@.so with what the supervisor needs (-fno-gnu-unique, hidden symbols) and, after every
# build, the ABI check: it loads the plugin as the supervisor does and runs one cycle at rest.
torquelab_add_controller(@NAME@ SOURCES src/@NAME@.cpp)

# The test loads the built plugin as the supervisor does and runs it on the installed iiwa14 model.
enable_testing()
find_package(GTest)
if(GTest_FOUND)
  add_executable(test_@NAME@ test/test_@NAME@.cpp)
  target_link_libraries(test_@NAME@ PRIVATE torquelab::supervisor GTest::gtest_main)
  target_compile_features(test_@NAME@ PRIVATE cxx_std_20)
  target_compile_definitions(test_@NAME@ PRIVATE PLUGIN_FILE="$<TARGET_FILE:@NAME@>"
                                                 ROBOT_FILE="${TORQUELAB_ROBOTS_DIR}/iiwa14/robot.yaml")
  add_dependencies(test_@NAME@ @NAME@)
  add_test(NAME test_@NAME@ COMMAND test_@NAME@)
else()
  message(WARNING "GoogleTest not found (Debian: apt-get install libgtest-dev): test/test_@NAME@.cpp is not built")
endif()
