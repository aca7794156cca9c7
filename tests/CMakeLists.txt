# GoogleTest suites, one folder per source folder. Every test runs under ctest with a
# TORQUELAB_SOURCE_DIR environment variable (robots/, tests/data) and its own LCM port.
include(GoogleTest)

# Sanitizer builds run slower: every test's timeout is scaled (ASan+UBSan ×3, TSan ×5).
set(TORQUELAB_TIMEOUT_SCALE 1)
if(TORQUELAB_SANITIZE STREQUAL "address")
  set(TORQUELAB_TIMEOUT_SCALE 3)
elseif(TORQUELAB_SANITIZE STREQUAL "thread")
  set(TORQUELAB_TIMEOUT_SCALE 5)
endif()
# torquelab_timeout(VAR seconds): the test timeout for this build.
function(torquelab_timeout var seconds)
  math(EXPR t "${seconds} * ${TORQUELAB_TIMEOUT_SCALE}")
  set(${var} ${t} PARENT_SCOPE)
endfunction()

# torquelab_test(NAME src... LIBS lib... [TIMEOUT s] [LABELS label...]): one gtest executable,
# registered test by test. Label `threads`: the suite runs several threads or processes at once
# (scripts/test-sanitizers runs these under ThreadSanitizer).
function(torquelab_test name)
  cmake_parse_arguments(T "SERIAL" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(${name} PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  torquelab_timeout(T_TIMEOUT ${T_TIMEOUT})
  torquelab_timeout(discovery 60)
  set(labels "")
  if(T_LABELS)
    set(labels LABELS "${T_LABELS}")
  endif()
  set(serial "")
  if(T_SERIAL)  # alone: e.g. lockstep runs whose exactness needs the supervisor to answer within 30 ms
    set(serial RUN_SERIAL TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT ${discovery} PROPERTIES TIMEOUT ${T_TIMEOUT} ${labels} ${serial})
endfunction()

# Shared test support: the allocation counter and the KDL second implementation.
# (torquelab_alloc_guard, the counter, is tools/alloc/: check-plugin uses it too.)
# The guard's own test, with a library it loads by dlopen as the supervisor loads plugins.
add_library(torquelab_alloc_probe MODULE support/alloc_probe.cpp)
target_link_libraries(torquelab_alloc_probe PRIVATE Eigen3::Eigen)
torquelab_test(test_alloc_guard support/test_alloc_guard.cpp LIBS torquelab_alloc_guard Eigen3::Eigen ${CMAKE_DL_LIBS}
  TIMEOUT 30)
target_compile_definitions(test_alloc_guard PRIVATE TORQUELAB_ALLOC_PROBE="$<TARGET_FILE:torquelab_alloc_probe>")
add_dependencies(test_alloc_guard torquelab_alloc_probe)
add_library(torquelab_kdl_reference STATIC support/kdl_reference.cpp)
target_include_directories(torquelab_kdl_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_kdl_reference PUBLIC torquelab_model Eigen3::Eigen PRIVATE torquelab_kdl)

set(TORQUELAB_TEST_DIRS "lcmtypes;model;sim;hal;can;supervisor;plugins;controllers;tools" CACHE STRING
    "Test folders to build (a subset speeds up work on one component)")
foreach(dir ${TORQUELAB_TEST_DIRS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The documentation names only what exists (tests/docs/check_docs.py): in README.md, docs/ and
# bench/README.md every relative link and every repository path resolves, every `torquelab SUB`
# is a subcommand and every --flag is in that program's --help; then the same for the pages of an
# install into a temporary prefix, under the install's rule; then a broken link, a missing path, an
# unknown subcommand and an unknown flag planted in copies must each fail the check.
find_program(TORQUELAB_DOCS_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
# (Release builds only: a sanitizer build has no benchmarks for the pages to name, and the check is
# of the pages, not of the code.)
if(TORQUELAB_DOCS_PYTHON3 AND TARGET torquelab AND TARGET torquelab-hal AND TARGET torquelab-supervisor
   AND TORQUELAB_SANITIZE STREQUAL "")
  set(docs_programs --program torquelab=$<TARGET_FILE:torquelab> --program torquelab-hal=$<TARGET_FILE:torquelab-hal>
                    --program torquelab-supervisor=$<TARGET_FILE:torquelab-supervisor>)
  foreach(program torquelab-arm-emulator torquelab-drive-emulator torquelab-can-hub)
    if(TARGET ${program})
      list(APPEND docs_programs --program ${program}=$<TARGET_FILE:${program}>)
    endif()
  endforeach()
  add_test(NAME DocsReferences COMMAND ${TORQUELAB_DOCS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_docs.py
                                       --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR}
                                       ${docs_programs} --install --cmake ${CMAKE_COMMAND} --self-test)
  set_tests_properties(DocsReferences PROPERTIES TIMEOUT 300)
endif()

# torquelab-viewer's tests go with the tools' (not a TORQUELAB_TEST_DIRS entry: a build folder
# configured before they existed keeps its cached list, and would silently leave them out).
if("tools" IN_LIST TORQUELAB_TEST_DIRS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/CMakeLists.txt)
  add_subdirectory(viewer)
endif()
