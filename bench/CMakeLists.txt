# Benchmarks (Google Benchmark or benchmark programs). Results and the commands that made
# them are recorded in bench/README.md. Built with the project, run by hand (not by ctest).
foreach(dir model sim hal supervisor plugins smoothness)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
