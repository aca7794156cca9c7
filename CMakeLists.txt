cmake_minimum_required(VERSION 3.22)
project(torquelab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra)
# CI builds with warnings as errors (.ci/run sets TORQUELAB_WERROR=ON for scripts/setup): a new
# warning fails the change that brings it, not a later reader.
option(TORQUELAB_WERROR "Treat compiler warnings as errors" OFF)
if(TORQUELAB_WERROR)
  add_compile_options(-Werror)
endif()
# Plugins are unloaded and reloaded (hot reload): no STB_GNU_UNIQUE symbols anywhere in our
# code, or dlclose becomes a no-op for every plugin that links a project library (docs/architecture.md §4).
# (GCC only: clang never emits STB_GNU_UNIQUE and has no such flag; the fuzz build uses clang.)
add_compile_options($<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)

# Sanitizer builds (scripts/test-sanitizers): `address` = AddressSanitizer + UndefinedBehavior-
# Sanitizer (every UB report is fatal), `thread` = ThreadSanitizer. Applied to every target —
# libraries, programs, plugins and test plugins — so a library loaded with dlopen runs under the
# same runtime as the process. Use a separate build folder (build-asan/, build-tsan/).
set(TORQUELAB_SANITIZE "" CACHE STRING "Sanitizers: address (ASan+UBSan), thread (TSan), or empty for none")
set_property(CACHE TORQUELAB_SANITIZE PROPERTY STRINGS "" address thread)
if(TORQUELAB_SANITIZE STREQUAL "address")
  set(TORQUELAB_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 10-12's -fsanitize=vptr mis-instruments calls through a pointer to member function
    # ((obj->*method)(...)): it checks, and may dereference, a wrong address as the object's vptr,
    # on objects that are fine. LCM's C++ subscriptions (lcm-cpp-impl.hpp cb_func) call handlers
    # that way, so every subscribed handler "fails" (or crashes in the check). Reproduced with a
    # 20-line program that clang's vptr check passes; also dotnet/runtime#73927. The fuzz build
    # (clang) keeps the vptr check.
    list(APPEND TORQUELAB_SANITIZER_FLAGS -fno-sanitize=vptr)
    # gcc leaves this out of -fsanitize=undefined (clang has it in): a NaN or out-of-range double
    # converted to an integer is undefined behaviour, and torque and position codecs do that.
    list(APPEND TORQUELAB_SANITIZER_FLAGS -fsanitize=float-cast-overflow)
  endif()
elseif(TORQUELAB_SANITIZE STREQUAL "thread")
  set(TORQUELAB_SANITIZER_FLAGS -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT TORQUELAB_SANITIZE STREQUAL "")
  message(FATAL_ERROR "TORQUELAB_SANITIZE='${TORQUELAB_SANITIZE}': expected address, thread or empty")
endif()
# Fuzzing (tests/fuzz, scripts/test-fuzz, bench/fuzz): libFuzzer needs clang. TORQUELAB_FUZZ implies
# TORQUELAB_SANITIZE=address (ASan + UBSan everywhere); the libraries holding the code the fuzz
# targets exercise (decoders, frame codecs, file loaders: TORQUELAB_FUZZ_COVERED, below) also get
# libFuzzer's coverage instrumentation, and the fuzz targets link libFuzzer's main. Coverage on
# every target cost about a quarter more compile time (clang-14: model.cpp 79 s -> 104 s) and
# guided no target: the model, the plugins, the simulator and the tests are not what is fuzzed.
# The same build folder then also runs the test suite under ASan + UBSan
# (scripts/test-sanitizers address): one instrumented build serves both stages.
option(TORQUELAB_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)
if(TORQUELAB_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TORQUELAB_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  if(TORQUELAB_SANITIZE STREQUAL "thread")
    message(FATAL_ERROR "TORQUELAB_FUZZ brings ASan + UBSan: use TORQUELAB_SANITIZE=address or leave it empty")
  endif()
  set(TORQUELAB_SANITIZE address CACHE STRING "" FORCE)
  set(TORQUELAB_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined)
endif()
if(TORQUELAB_SANITIZE STREQUAL "address" AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # UBSan stays off in functions defined in system headers (Eigen's templates were half the
  # compile time); the reasons are in the file.
  list(APPEND TORQUELAB_SANITIZER_FLAGS -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/tests/sanitizers/ubsan_ignore.txt)
endif()
if(TORQUELAB_SANITIZER_FLAGS)
  message(STATUS "torquelab: sanitizers ${TORQUELAB_SANITIZER_FLAGS}")
  add_compile_options(${TORQUELAB_SANITIZER_FLAGS})
  add_link_options(${TORQUELAB_SANITIZER_FLAGS})
endif()
if(TORQUELAB_FUZZ)
  add_link_options(-fsanitize=fuzzer-no-link)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/tools/cmake)
include(TorquelabDeps)
# Controller plugins in this tree (plugins/, tests/supervisor) are built by the same
# torquelab_add_controller() an installed torquelab gives a controller outside the tree.
include(TorquelabController)
set(TORQUELAB_CONTROLLER_LINK torquelab_controller)
set(TORQUELAB_CONTROLLER_OUTPUT_DIR ${PROJECT_BINARY_DIR}/plugins)
set(TORQUELAB_CHECK_ROBOT ${PROJECT_SOURCE_DIR}/robots/iiwa14/robot.yaml)
# The build-time plugin check runs this build's CLI; sanitizer builds leave it to the Release build.
if(TORQUELAB_SANITIZE STREQUAL "")
  set(TORQUELAB_CLI $<TARGET_FILE:torquelab>)
  set(TORQUELAB_CLI_DEPENDS torquelab)
endif()

enable_testing()

add_subdirectory(lcmtypes)
add_subdirectory(robots/description)
add_subdirectory(controllers)
add_subdirectory(sim)
add_subdirectory(hal)
add_subdirectory(plugins)
add_subdirectory(tools)
option(TORQUELAB_BUILD_BENCH "Build the benchmarks in bench/ (sanitizer builds skip them)" ON)
if(TORQUELAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(tests)
include(TorquelabInstall)
if(TORQUELAB_FUZZ)
  # What tests/fuzz/*.cpp feed: LCM decode and checks (HAL, supervisor messages, goals), the
  # CANopen/CiA 402/ATI codecs, the CAN hub protocol, robot.yaml, can.yaml and experiment files.
  set(TORQUELAB_FUZZ_COVERED torquelab_lcmtypes torquelab_robot torquelab_hal torquelab_supervisor_core
      torquelab_supervisor_lcm torquelab_canopen torquelab_can_port torquelab_can_master torquelab_experiment_file)
  foreach(t IN LISTS TORQUELAB_FUZZ_COVERED)
    get_target_property(kind ${t} TYPE)
    if(NOT kind STREQUAL "INTERFACE_LIBRARY")
      target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
    endif()
  endforeach()
  add_subdirectory(tests/fuzz)
endif()
