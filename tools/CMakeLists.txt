add_executable(torquelab torquelab/main.cpp torquelab/cmd_model.cpp torquelab/args.cpp
               torquelab/cmd_stack.cpp torquelab/cmd_up.cpp)
target_include_directories(torquelab PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab PRIVATE torquelab_model torquelab_lcmtypes nlohmann_json::nlohmann_json)
