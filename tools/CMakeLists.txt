# The experiment-file parser on its own (the CLI and tests/fuzz use it).
add_library(torquelab_experiment_file STATIC torquelab/experiment_file.cpp)
target_include_directories(torquelab_experiment_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_experiment_file PRIVATE yaml-cpp torquelab_robot)

# `torquelab doctor`'s judging rules alone (no I/O: tests/tools/test_doctor_rules.cpp).
add_library(torquelab_doctor_rules STATIC torquelab/doctor_rules.cpp)
target_include_directories(torquelab_doctor_rules PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The allocation counter (tools/alloc/alloc_guard.h): `torquelab check-plugin` and the tests count
# what a controller's update() allocates. It replaces operator new and malloc in the executable it
# is linked into: executables only.
add_library(torquelab_alloc_guard STATIC alloc/alloc_guard.cpp)
target_include_directories(torquelab_alloc_guard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The ELF reader of `torquelab check-plugin` alone (tests/tools/test_elf_symbols.cpp).
add_library(torquelab_elf STATIC torquelab/elf_symbols.cpp)
target_include_directories(torquelab_elf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# `torquelab export`: the recording reader and the tables (CSV always; HDF5 with Debian's
# libhdf5-dev, found by CMake's FindHDF5; without it --format hdf5 says how to get it). The writer
# uses HDF5's C API, but FindHDF5 is asked for the CXX component: this project enables no C
# compiler (FindHDF5's C probe needs one), and the CXX libraries bring the C library with them.
add_library(torquelab_export STATIC torquelab/lcm_log.cpp torquelab/export_tables.cpp torquelab/export_csv.cpp
            torquelab/export_hdf5.cpp torquelab/smoothness.cpp)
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

# CLI11 (Debian libcli11-dev, header-only): the command lines of torquelab, torquelab-hal and
# torquelab-supervisor, their --help and their bash completion (tools/cli/cli11.h).
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
add_library(torquelab_cli11 STATIC cli/cli11.cpp)
target_include_directories(torquelab_cli11 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(torquelab_cli11 SYSTEM PUBLIC ${CLI11_INCLUDE_DIR})

add_executable(torquelab torquelab/main.cpp torquelab/cli_spec.cpp torquelab/cmd_model.cpp torquelab/args.cpp
               torquelab/cmd_stack.cpp torquelab/cmd_up.cpp torquelab/cmd_log.cpp torquelab/cmd_spy.cpp
               torquelab/cmd_experiment.cpp torquelab/cmd_sweep.cpp torquelab/cmd_export.cpp torquelab/cmd_doctor.cpp
               torquelab/cmd_check_plugin.cpp torquelab/cmd_new_controller.cpp torquelab/in_process.cpp
               torquelab/in_process_stack.cpp)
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
# Beside the other programs: `export PATH=$PWD/build/bin:$PATH` gives all of them.
set_target_properties(torquelab PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(torquelab PRIVATE torquelab_experiment_file torquelab_model torquelab_lcmtypes
                      nlohmann_json::nlohmann_json yaml-cpp torquelab_export torquelab_doctor_rules
                      torquelab_hal torquelab_can_master torquelab_elf torquelab_supervisor_core torquelab_cli11
                      torquelab_alloc_guard
                      # `torquelab experiment --in-process`: the HAL's sim backend and the supervisor's node
                      torquelab_sim torquelab_supervisor_lcm)

# Bash completion of the three programs a person types, generated from their CLI11 definitions
# (torquelab completion bash, torquelab-hal --bash-completion, torquelab-supervisor
# --bash-completion); installed into share/bash-completion/completions/. Sanitizer builds leave
# it to the Release build.
if(TORQUELAB_SANITIZE STREQUAL "")
  set(completions ${PROJECT_BINARY_DIR}/completions)
  add_custom_command(
    OUTPUT ${completions}/torquelab ${completions}/torquelab-hal ${completions}/torquelab-supervisor
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/write_completions.sh ${completions} $<TARGET_FILE:torquelab>
            $<TARGET_FILE:torquelab-hal> $<TARGET_FILE:torquelab-supervisor>
    DEPENDS torquelab torquelab-hal torquelab-supervisor
    COMMENT "bash completion of torquelab, torquelab-hal, torquelab-supervisor" VERBATIM)
  add_custom_target(torquelab_completions ALL DEPENDS ${completions}/torquelab)
  install(FILES ${completions}/torquelab ${completions}/torquelab-hal ${completions}/torquelab-supervisor
          DESTINATION share/bash-completion/completions)
endif()

add_subdirectory(viewer)
