add_executable(bench_plugins bench_plugins.cpp)
target_link_libraries(bench_plugins PRIVATE torquelab_supervisor_core)
target_compile_definitions(bench_plugins PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                  TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_plugins torquelab_plugin_joint_pd torquelab_plugin_computed_torque
  torquelab_plugin_nullspace torquelab_plugin_hybrid_force_position)
