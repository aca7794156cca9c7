add_executable(bench_model bench_model.cpp)
target_link_libraries(bench_model PRIVATE torquelab_model torquelab_kdl torquelab_alloc_guard benchmark::benchmark)
target_compile_definitions(bench_model PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
