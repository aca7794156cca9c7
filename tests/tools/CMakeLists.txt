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
