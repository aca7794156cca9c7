# torquelab-viewer (tools/viewer): the page in Debian's headless chromium (puppeteer-core from the
# project's npm set-up, no browser download), against a live lockstep stack and its recording, and
# the server's bounded queues. Needs node and /usr/bin/chromium (scripts/setup installs both).
find_program(TORQUELAB_NODE node)
find_program(TORQUELAB_CHROMIUM chromium PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT TARGET torquelab-viewer OR NOT TARGET torquelab-hal OR NOT TORQUELAB_HAL_HAVE_SIM)
  return()
endif()
# The fold of messages into the page's state, alone.
torquelab_test(test_view_state test_view_state.cpp LIBS torquelab_viewer_core Eigen3::Eigen TIMEOUT 30)

add_executable(test_viewer test_viewer.cpp)
target_include_directories(test_viewer PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests
                           ${PROJECT_SOURCE_DIR}/controllers)
target_link_libraries(test_viewer PRIVATE torquelab_lcmtypes torquelab_model nlohmann_json::nlohmann_json
                      GTest::gtest Threads::Threads)
target_compile_definitions(test_viewer PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(test_viewer torquelab-viewer torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)

# Bounded queues need no browser: a raw WebSocket client that never reads, 1 kHz input. Label
# `threads`: the server's LCM thread and its Asio thread run under ThreadSanitizer too.
add_test(NAME ViewerQueues COMMAND test_viewer 7982 --gtest_filter=ViewerQueues.*)
torquelab_timeout(queues_timeout 60)
set_tests_properties(ViewerQueues PROPERTIES TIMEOUT ${queues_timeout} LABELS threads)

# The browser tests: one process (the replay test plays the live test's recording). They check the
# page (JavaScript) against the stack; the sanitizer builds, whose instrumented C++ they would only
# slow down, leave them to the Release suite (ViewerQueues runs the server there).
if(NOT TORQUELAB_SANITIZE STREQUAL "")
  return()
endif()
if(TORQUELAB_NODE AND TORQUELAB_CHROMIUM AND EXISTS ${PROJECT_SOURCE_DIR}/tools/npm/node_modules/puppeteer-core)
  add_test(NAME ViewerBrowser COMMAND test_viewer 7981 --gtest_filter=ViewerLive.*:ViewerReplay.*)
  torquelab_timeout(browser_timeout 240)
  # RUN_SERIAL: headless Chromium renders WebGL in software and takes both cores; a real-time
  # stack beside it (CI saw OutOfTreeController's supervisor starved 139 ms) would miss its limits.
  set_tests_properties(ViewerBrowser PROPERTIES TIMEOUT ${browser_timeout} RUN_SERIAL TRUE)
else()
  # Not silently absent: a test that fails and says what is missing.
  add_test(NAME ViewerBrowser COMMAND sh -c
           "echo 'ViewerBrowser needs node, /usr/bin/chromium and tools/npm/node_modules/puppeteer-core: run scripts/setup' >&2; exit 1")
endif()

# docs/viewer.md names only flags and files that exist (and every flag the program has).
find_program(TORQUELAB_VIEWER_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TORQUELAB_VIEWER_PYTHON3)
  add_test(NAME ViewerDocIsTrue COMMAND ${TORQUELAB_VIEWER_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_doc.py
                                        $<TARGET_FILE:torquelab-viewer> ${PROJECT_SOURCE_DIR})
  set_tests_properties(ViewerDocIsTrue PROPERTIES TIMEOUT 30)
endif()
