# The stack as processes through the CLI (needs the HAL with the sim backend).
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  torquelab_test(test_stack test_stack.cpp LIBS torquelab_lcmtypes TIMEOUT 90)
  add_dependencies(test_stack torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
endif()

# `torquelab experiment`: file checks, and a short run of the real stack.
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM)
  torquelab_test(test_experiment test_experiment.cpp LIBS torquelab_lcmtypes TIMEOUT 120)
  add_dependencies(test_experiment torquelab torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
endif()

# The same experiment on the sim backend and on the CAN backend with the drive emulator.
# RUN_SERIAL: two runs of five processes each (emulator, HAL, supervisor, logger, runner), the
# CAN one with a 1 kHz SYNC answered across processes: on a 2-core host it needs the machine.
# Work in progress, so only with -DTORQUELAB_WIP_CAN_ARM_TESTS=ON: alone it passed 5 of 5 runs
# (largest joint difference 0.8–3.1 mrad), but 1 of 3 full-suite runs failed (cause not found).
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM AND TARGET torquelab-arm-emulator AND TORQUELAB_WIP_CAN_ARM_TESTS)
  add_executable(test_sim_vs_can test_sim_vs_can.cpp)
  target_include_directories(test_sim_vs_can PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(test_sim_vs_can PRIVATE torquelab_lcmtypes GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(test_sim_vs_can PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                     TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(test_sim_vs_can DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
  add_dependencies(test_sim_vs_can torquelab torquelab-hal torquelab-supervisor torquelab-arm-emulator
                   torquelab_plugin_joint_pd)
endif()
