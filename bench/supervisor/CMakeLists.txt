add_executable(bench_supervisor_cycle bench_supervisor_cycle.cpp)
target_link_libraries(bench_supervisor_cycle PRIVATE torquelab_supervisor_core)
target_compile_definitions(bench_supervisor_cycle PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                           TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_supervisor_cycle torquelab_plugin_joint_pd)

# State-to-command latency at the HAL through the real processes vs a raw LCM ping-pong.
add_executable(bench_latency bench_latency.cpp)
target_include_directories(bench_latency PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_latency PRIVATE torquelab_hal torquelab_lcmtypes Threads::Threads)
target_compile_definitions(bench_latency PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                  TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_latency torquelab-hal torquelab-supervisor torquelab_plugin_joint_pd)
