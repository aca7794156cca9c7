# Task-space plugins proven in the lockstep sim, through the real HAL and supervisor. One
# executable; every TEST runs its own HAL + supervisor on its own udpm port (7900-7999).
torquelab_test(test_task_space test_task_space.cpp test_switching.cpp test_nullspace.cpp test_hybrid.cpp TIMEOUT 600
  LIBS torquelab_model torquelab_lcmtypes torquelab_alloc_guard torquelab_controller torquelab_sim)
add_dependencies(test_task_space torquelab-hal torquelab-supervisor torquelab_plugin_computed_torque
  torquelab_plugin_nullspace torquelab_plugin_hybrid_force_position torquelab_plugin_joint_pd)
