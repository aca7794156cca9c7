# The model: the Simbody engine in its own library ...
add_library(torquelab_model_engine STATIC model/model_engine_simbody.cpp)
torquelab_simbody_target(torquelab_model_engine)
target_link_libraries(torquelab_model_engine PUBLIC torquelab_robot PRIVATE torquelab_simbody_arm)
# The model's headers are included as "model/model.h" (this folder is their root, in the build as
# in an install: include/torquelab/model/).
target_include_directories(torquelab_model_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include/torquelab>)
# ... and the Eigen algebra on top (Release flags, NDEBUG).
add_library(torquelab_model STATIC model/model.cpp model/model_engine_recursive.cpp)
target_link_libraries(torquelab_model PUBLIC torquelab_model_engine Eigen3::Eigen)

# ---- The plugin contract, the plugin loader and the supervisor (controllers/controller.h,
# controllers/plugin_loader.*, controllers/supervisor/) ----
# The contract for plugins: controller.h, trajectory.h, the task-space headers task_space.h gathers (+ model.h types, Boost.DLL
# alias) and the model library (a plugin's configure() may build a local Model). Installed as
# torquelab::controller (tools/cmake/TorquelabInstall.cmake).
add_library(torquelab_controller INTERFACE)
target_include_directories(torquelab_controller INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/torquelab>)
target_link_libraries(torquelab_controller INTERFACE torquelab_model Eigen3::Eigen Boost::headers)

# The LCM-free core: loader, hold, switching, safety shell.
add_library(torquelab_supervisor_core STATIC plugin_loader.cpp supervisor/supervisor.cpp supervisor/hold.cpp)
target_link_libraries(torquelab_supervisor_core PUBLIC torquelab_controller torquelab_model Boost::filesystem
                      ${CMAKE_DL_LIBS} Threads::Threads)

# The thin LCM layer and the executable (build/bin/torquelab-supervisor).
# The node's pieces (lease client, rival-owner rule, stale watch, status encoder, message
# decoding) are pure and tested alone (tests/supervisor/test_node_pieces.cpp); lcm_node.cpp
# holds the threads and the transport.
add_library(torquelab_supervisor_lcm STATIC supervisor/lcm_node.cpp supervisor/messages.cpp supervisor/lease_client.cpp
            supervisor/status_encoder.cpp)
target_link_libraries(torquelab_supervisor_lcm PUBLIC torquelab_supervisor_core torquelab_lcmtypes)
add_executable(torquelab-supervisor supervisor/main.cpp)
target_link_libraries(torquelab-supervisor PRIVATE torquelab_supervisor_lcm torquelab_cli11)
set_target_properties(torquelab-supervisor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
