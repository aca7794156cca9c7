# The robot description: robot.yaml + URDF read into plain structs (robot.h), where programs find
# robot files, plugins and data (install_paths.h), and the Simbody multibody built from a
# description (simbody_arm.h). The bottom of the house: hal/, sim/, controllers/ and tools/ link
# these libraries; nothing here includes anything above it. Headers are included from the project
# root ("robots/description/robot.h"), installed under include/torquelab/robots/description/.

# The description alone: yaml-cpp + urdfdom, no Eigen, no Simbody.
add_library(torquelab_robot STATIC robot.cpp install_paths.cpp)
# install_paths.cpp: a build-tree program falls back to this source tree and build tree (robots/, plugins/).
set_source_files_properties(install_paths.cpp PROPERTIES COMPILE_DEFINITIONS
  "TORQUELAB_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";TORQUELAB_BINARY_DIR=\"${PROJECT_BINARY_DIR}\"")
target_include_directories(torquelab_robot PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include/torquelab>)
target_link_libraries(torquelab_robot PUBLIC yaml-cpp urdfdom::urdfdom_model)

# The Simbody arm builder (simbody_arm.h includes Simbody: its consumers are Simbody targets). The
# simulator's plant (sim/) and the model's Simbody engine (controllers/model) each build their own
# system from it.
add_library(torquelab_simbody_arm STATIC simbody_arm.cpp)
torquelab_simbody_target(torquelab_simbody_arm)
target_link_libraries(torquelab_simbody_arm PUBLIC torquelab_robot ${Simbody_LIBRARIES})
