# The experiment-file parser on its own (the CLI and tests/fuzz use it).
add_library(torquelab_experiment_file STATIC torquelab/experiment_file.cpp)
target_include_directories(torquelab_experiment_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_experiment_file PRIVATE yaml-cpp)

add_executable(torquelab torquelab/main.cpp torquelab/cmd_model.cpp torquelab/args.cpp
               torquelab/cmd_stack.cpp torquelab/cmd_up.cpp torquelab/cmd_log.cpp torquelab/cmd_spy.cpp
               torquelab/cmd_experiment.cpp)
target_compile_definitions(torquelab PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_include_directories(torquelab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab PRIVATE torquelab_experiment_file torquelab_model torquelab_lcmtypes
                      nlohmann_json::nlohmann_json yaml-cpp)
