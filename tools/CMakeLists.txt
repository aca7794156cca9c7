# The experiment-file parser on its own (the CLI and tests/fuzz use it).
add_library(torquelab_experiment_file STATIC torquelab/experiment_file.cpp)
target_include_directories(torquelab_experiment_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_experiment_file PRIVATE yaml-cpp torquelab_robot)

# `torquelab doctor`'s judging rules alone (no I/O: tests/tools/test_doctor_rules.cpp).
add_library(torquelab_doctor_rules STATIC torquelab/doctor_rules.cpp)
target_include_directories(torquelab_doctor_rules PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The ELF reader of `torquelab check-plugin` alone (tests/tools/test_elf_symbols.cpp).
add_library(torquelab_elf STATIC torquelab/elf_symbols.cpp)
target_include_directories(torquelab_elf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# `torquelab export`: the recording reader and the tables (CSV always; HDF5 with Debian's
# libhdf5-dev, found by CMake's FindHDF5; without it --format hdf5 says how to get it). The writer
# uses HDF5's C API, but FindHDF5 is asked for the CXX component: this project enables no C
# compiler (FindHDF5's C probe needs one), and the CXX libraries bring the C library with them.
add_library(torquelab_export STATIC torquelab/lcm_log.cpp torquelab/export_tables.cpp torquelab/export_csv.cpp
            torquelab/export_hdf5.cpp)
target_include_directories(torquelab_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_export PUBLIC torquelab_lcmtypes nlohmann_json::nlohmann_json)
find_package(HDF5 COMPONENTS CXX)
if(HDF5_FOUND)
  target_compile_definitions(torquelab_export PRIVATE TORQUELAB_HAVE_HDF5 ${HDF5_CXX_DEFINITIONS})
  target_include_directories(torquelab_export SYSTEM PRIVATE ${HDF5_CXX_INCLUDE_DIRS})
  target_link_libraries(torquelab_export PRIVATE ${HDF5_CXX_LIBRARIES})
else()
  message(STATUS "torquelab: HDF5 not found (libhdf5-dev): `torquelab export --format hdf5` is left out")
endif()

add_executable(torquelab torquelab/main.cpp torquelab/cmd_model.cpp torquelab/args.cpp
               torquelab/cmd_stack.cpp torquelab/cmd_up.cpp torquelab/cmd_log.cpp torquelab/cmd_spy.cpp
               torquelab/cmd_experiment.cpp torquelab/cmd_export.cpp torquelab/cmd_doctor.cpp
               torquelab/cmd_check_plugin.cpp torquelab/cmd_new_controller.cpp)
# The tree's `git describe` when the build was configured: what an installed program records in a
# run's metadata (a build-tree program asks git at run time).
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} describe --always --dirty --tags
                OUTPUT_VARIABLE configured_from OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_rc)
if(NOT git_rc EQUAL 0 OR configured_from STREQUAL "")
  set(configured_from "a tree without git")
endif()
target_compile_definitions(torquelab PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}"
                           TORQUELAB_VERSION="${PROJECT_VERSION}" TORQUELAB_CONFIGURED_FROM="${configured_from}")
target_include_directories(torquelab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab PRIVATE torquelab_experiment_file torquelab_model torquelab_lcmtypes
                      nlohmann_json::nlohmann_json yaml-cpp torquelab_export torquelab_doctor_rules
                      torquelab_hal torquelab_can_master torquelab_elf torquelab_supervisor_core)
add_subdirectory(viewer)
