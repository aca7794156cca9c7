# Robot description (yaml + URDF), no Eigen, no Simbody.
add_library(torquelab_robot STATIC model/robot.cpp)
target_include_directories(torquelab_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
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
# Header-only contract for plugins: controller.h, trajectory.h (+ model.h types, Boost.DLL alias).
add_library(torquelab_controller INTERFACE)
target_include_directories(torquelab_controller INTERFACE ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(torquelab_controller INTERFACE Eigen3::Eigen Boost::headers)

# The LCM-free core: loader, hold, switching, safety shell.
add_library(torquelab_supervisor_core STATIC plugin_loader.cpp supervisor/supervisor.cpp supervisor/hold.cpp)
target_link_libraries(torquelab_supervisor_core PUBLIC torquelab_controller torquelab_model Boost::filesystem
                      ${CMAKE_DL_LIBS} Threads::Threads)

# The thin LCM layer and the executable (build/bin/torquelab-supervisor).
add_library(torquelab_supervisor_lcm STATIC supervisor/lcm_node.cpp supervisor/messages.cpp)
target_link_libraries(torquelab_supervisor_lcm PUBLIC torquelab_supervisor_core torquelab_lcmtypes)
add_executable(torquelab-supervisor supervisor/main.cpp)
target_link_libraries(torquelab-supervisor PRIVATE torquelab_supervisor_lcm)
target_compile_definitions(torquelab-supervisor PRIVATE TORQUELAB_PLUGIN_DIR="${PROJECT_BINARY_DIR}/plugins")
set_target_properties(torquelab-supervisor PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
