add_executable(torquelab torquelab/main.cpp torquelab/cmd_model.cpp torquelab/args.cpp)
target_include_directories(torquelab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab PRIVATE torquelab_model nlohmann_json::nlohmann_json)
