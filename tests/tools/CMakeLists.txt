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
# Work in progress (see tests/can/emulator/CMakeLists.txt): after enable the CAN drives fault on
# missing TPDOs on this VM, so the CAN run does not get through yet.
if(TARGET torquelab-hal AND TORQUELAB_HAL_HAVE_SIM AND TARGET torquelab-arm-emulator AND TORQUELAB_WIP_CAN_ARM_TESTS)
  torquelab_test(test_sim_vs_can test_sim_vs_can.cpp LIBS torquelab_lcmtypes TIMEOUT 120)
  add_dependencies(test_sim_vs_can torquelab torquelab-hal torquelab-supervisor torquelab-arm-emulator
                   torquelab_plugin_joint_pd)
endif()
