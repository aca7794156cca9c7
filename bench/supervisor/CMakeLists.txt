add_executable(bench_supervisor_cycle bench_supervisor_cycle.cpp)
target_link_libraries(bench_supervisor_cycle PRIVATE torquelab_supervisor_core)
target_compile_definitions(bench_supervisor_cycle PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                           TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_supervisor_cycle torquelab_plugin_joint_pd)
