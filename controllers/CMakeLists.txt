# Robot description (yaml + URDF), no Eigen, no Simbody.
add_library(torquelab_robot STATIC model/robot.cpp model/install_paths.cpp)
# install_paths.cpp: a build-tree program falls back to this source tree and build tree (robots/, plugins/).
set_source_files_properties(model/install_paths.cpp PROPERTIES COMPILE_DEFINITIONS
  "TORQUELAB_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";TORQUELAB_BINARY_DIR=\"${PROJECT_BINARY_DIR}\"")
target_include_directories(torquelab_robot PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include/torquelab>)
target_link_libraries(torquelab_robot PUBLIC yaml-cpp urdfdom::urdfdom_model)

# Simbody arm builder (model/simbody_arm.h includes Simbody: consumers are Simbody targets).
add_library(torquelab_simbody_arm STATIC model/simbody_arm.cpp)
torquelab_simbody_target(torquelab_simbody_arm)
target_link_libraries(torquelab_simbody_arm PUBLIC torquelab_robot ${Simbody_LIBRARIES})

# The model: the Simbody engine in its own library ...
add_library(torquelab_model_engine STATIC model/model_engine_simbody.cpp)
torquelab_simbody_target(torquelab_model_engine)
target_link_libraries(torquelab_model_engine PUBLIC torquelab_robot PRIVATE torquelab_simbody_arm)
# ... and the Eigen algebra on top (Release flags, NDEBUG).
add_library(torquelab_model STATIC model/model.cpp model/model_engine_recursive.cpp)
target_link_libraries(torquelab_model PUBLIC torquelab_model_engine Eigen3::Eigen)

# ---- The plugin contract, the plugin loader and the supervisor (controllers/controller.h,
# controllers/plugin_loader.*, controllers/supervisor/) ----
# The contract for plugins: controller.h, trajectory.h, task_space.h (+ model.h types, Boost.DLL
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
add_library(torquelab_supervisor_lcm STATIC supervisor/lcm_node.cpp supervisor/messages.cpp)
target_link_libraries(torquelab_supervisor_lcm PUBLIC torquelab_supervisor_core torquelab_lcmtypes)
add_executable(torquelab-supervisor supervisor/main.cpp)
target_link_libraries(torquelab-supervisor PRIVATE torquelab_supervisor_lcm)
set_target_properties(torquelab-supervisor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
