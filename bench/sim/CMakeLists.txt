add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE torquelab_sim torquelab_model benchmark::benchmark)
target_compile_definitions(bench_sim PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
