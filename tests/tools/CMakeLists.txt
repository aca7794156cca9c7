# The experiment-file parser alone.
torquelab_test(test_experiment_file test_experiment_file.cpp LIBS torquelab_experiment_file TIMEOUT 30)

# The stack as processes through the CLI (needs the HAL with the sim backend).
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  torquelab_test(test_stack test_stack.cpp LIBS torquelab_lcmtypes TIMEOUT 90 LABELS threads)
  add_dependencies(test_stack torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
endif()

# One owner per arm on the bus: second HAL / supervisor / `up` refused, rivals that missed each other hold.
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  torquelab_test(test_owner test_owner.cpp LIBS torquelab_lcmtypes TIMEOUT 120 LABELS threads)
  add_dependencies(test_owner torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
endif()

# `torquelab experiment`: file checks, and a short run of the real stack.
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  torquelab_test(test_experiment test_experiment.cpp LIBS torquelab_lcmtypes TIMEOUT 120 LABELS threads)
  add_dependencies(test_experiment torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
endif()

# `torquelab sweep`: argument checks, and a small sweep of the real stack in lockstep, two runs at once
# (LCM ports 7821..7826).
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  # RUN_SERIAL: two lockstep stacks at once plus a third run compared bit for bit; beside other tests on
  # two cores the supervisor can miss the runner's 30 ms settle pause (cmd_experiment.cpp).
  torquelab_test(test_sweep test_sweep.cpp LIBS torquelab_lcmtypes TIMEOUT 120 LABELS threads RUN_SERIAL)
  add_dependencies(test_sweep torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd
                   torquelab_plugin_computed_torque)
endif()

# The CAN path in real time, smoke (joint goal reached, no fault): alone (RUN_SERIAL), since
# real time on a shared 2-core host is only fair with nothing else running.
if(TARGET torquelab-hal AND TARGET torquelab-arm-emulator)
  add_executable(test_can_realtime test_can_realtime.cpp)
  target_include_directories(test_can_realtime PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(test_can_realtime PRIVATE torquelab_lcmtypes GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(test_can_realtime PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                       TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME RealtimeCanSmoke COMMAND test_can_realtime)
  set_tests_properties(RealtimeCanSmoke PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE LABELS realtime)
  add_dependencies(test_can_realtime torquelab torquelab-hal torquelab-supervisor torquelab-arm-emulator
                   torquelab_plugin_joint_pd)
endif()

# The demo tour in lockstep (experiments/demo.yaml): two runs on sim and two on CAN with the
# arm emulator (bit-identical joint states), and sim vs CAN. RUN_SERIAL: each run is five
# processes (emulator, HAL, supervisor, logger, runner); lockstep makes them exact, not fast.
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM AND TARGET torquelab-arm-emulator)
  add_executable(test_sim_vs_can test_sim_vs_can.cpp)
  target_include_directories(test_sim_vs_can PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(test_sim_vs_can PRIVATE torquelab_lcmtypes torquelab_model torquelab_can_master GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(test_sim_vs_can PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # One ctest for the whole executable (not one per TEST): its four tests share the four runs.
  add_test(NAME LockstepTour COMMAND test_sim_vs_can)
  torquelab_timeout(timeout 600)
  # Label `tour`: the ASan stage leaves it out (its claims, bit-identity and sim-vs-CAN agreement,
  # are the release build's; the CAN path runs under ASan in test_can_faults and test_arm_emulator,
  # the stack's processes in test_experiment and test_sweep), which saves CI about 200 s.
  set_tests_properties(LockstepTour PROPERTIES TIMEOUT ${timeout} RUN_SERIAL TRUE LABELS tour)
  add_dependencies(test_sim_vs_can torquelab torquelab-hal torquelab-supervisor torquelab-arm-emulator
                   torquelab_plugin_joint_pd torquelab_plugin_computed_torque torquelab_plugin_hybrid_force_position
                   torquelab_plugin_nullspace)
endif()

# Debian's interpreter, which has python3-h5py / python3-pandas (scripts/setup), not whatever
# python3 comes first on PATH (a pyenv one has neither; tools/torquelab/cmd_log.cpp does the same).
find_program(TORQUELAB_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)

# The torque-smoothness figures of `torquelab summarize` (tools/torquelab/smoothness.h).
torquelab_test(test_smoothness test_smoothness.cpp LIBS torquelab_export TIMEOUT 30)

# `torquelab doctor`'s judging rules, one rule per test (tools/torquelab/doctor_rules.h).
torquelab_test(test_doctor_rules test_doctor_rules.cpp LIBS torquelab_doctor_rules TIMEOUT 30)

# `torquelab doctor` as a user runs it: an absent CAN interface, no kernel CAN, bad input.
if(TORQUELAB_PYTHON3)
  add_test(NAME DoctorCli COMMAND ${TORQUELAB_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_doctor_cli.py
                                  $<TARGET_FILE:torquelab> ${PROJECT_SOURCE_DIR} 7991)
  set_tests_properties(DoctorCli PROPERTIES TIMEOUT 120)
endif()

# `torquelab export` read back with h5py and pandas, against the recording decoded independently
# (the test makes its own recording: a short lockstep experiment on the simulated iiwa14).
if(TORQUELAB_PYTHON3 AND TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  add_test(NAME ExportReadBack COMMAND ${TORQUELAB_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_export.py
                                       $<TARGET_FILE:torquelab> ${PROJECT_SOURCE_DIR} 7992)
  torquelab_timeout(export_timeout 300)  # scaled in sanitizer builds
  set_tests_properties(ExportReadBack PROPERTIES TIMEOUT ${export_timeout} LABELS threads)
endif()

# docs/channels.md is what tools/lcm_channels_doc.py makes of lcmtypes/*.lcm (so it cannot drift),
# and every double and every time field there has a unit.
if(TORQUELAB_PYTHON3)
  add_test(NAME ChannelsDocMatchesLcm COMMAND ${TORQUELAB_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/lcm_channels_doc.py
                                              --lcm-dir ${PROJECT_SOURCE_DIR}/lcmtypes --check
                                              ${PROJECT_SOURCE_DIR}/docs/channels.md)
  set_tests_properties(ChannelsDocMatchesLcm PROPERTIES TIMEOUT 30)
endif()

# A controller outside the tree (docs/sdk.md): install into a temporary prefix,
# `torquelab new-controller`, build it against the installed package from a clean folder (its own
# test included), then load, switch, rebuild and hot-reload it on the installed stack.
if(TORQUELAB_PYTHON3 AND TORQUELAB_HAL_HAVE_SIM AND TORQUELAB_SANITIZE STREQUAL "")
  add_test(NAME OutOfTreeController COMMAND ${TORQUELAB_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/test_out_of_tree.py
                                            ${PROJECT_BINARY_DIR} 7993)
  # RUN_SERIAL: a real-time stack and a compiler beside it are already the two cores' load; a
  # third test beside them starved the supervisor past its 100 ms stale limit (CI, twice).
  set_tests_properties(OutOfTreeController PROPERTIES TIMEOUT 600 LABELS threads RUN_SERIAL TRUE)
endif()

# `torquelab check-plugin` and its ELF reader, against readelf. The STB_GNU_UNIQUE plugin is built
# by hand (not torquelab_add_controller, which prevents exactly that); clang never emits such symbols.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND TORQUELAB_SANITIZE STREQUAL "")
  add_library(test_plugin_gnu_unique MODULE plugins/gnu_unique.cpp)
  target_link_libraries(test_plugin_gnu_unique PRIVATE torquelab_controller)
  target_compile_options(test_plugin_gnu_unique PRIVATE -fgnu-unique)
  set_target_properties(test_plugin_gnu_unique PROPERTIES OUTPUT_NAME gnu_unique PREFIX "lib"
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/plugins)
  # Two that break what check-plugin measures: an update() that allocates, a damping that rings.
  torquelab_plugin(allocating plugins/allocating.cpp OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
  torquelab_plugin(heavy_damper plugins/heavy_damper.cpp OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
  torquelab_test(test_elf_symbols test_elf_symbols.cpp LIBS torquelab_elf torquelab_model TIMEOUT 60)
  target_compile_definitions(test_elf_symbols PRIVATE
                             TORQUELAB_GNU_UNIQUE_PLUGIN="$<TARGET_FILE:test_plugin_gnu_unique>"
                             TORQUELAB_ALLOCATING_PLUGIN="$<TARGET_FILE:torquelab_plugin_allocating>"
                             TORQUELAB_HEAVY_DAMPER_PLUGIN="$<TARGET_FILE:torquelab_plugin_heavy_damper>")
  add_dependencies(test_elf_symbols test_plugin_gnu_unique torquelab torquelab_plugin_joint_pd torquelab_plugin_bad_abi
                   torquelab_plugin_allocating torquelab_plugin_heavy_damper)
endif()

# The programs' command lines: --help everywhere, bad flags named, bash completion.
# (Release build only: sanitizer builds generate no completion.)
if(TARGET torquelab_completions)
  torquelab_test(test_cli_help test_cli_help.cpp TIMEOUT 60)
  add_dependencies(test_cli_help torquelab torquelab-hal torquelab-supervisor torquelab_completions)
endif()
