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
add_library(torquelab_model STATIC model/model.cpp)
target_link_libraries(torquelab_model PUBLIC torquelab_model_engine Eigen3::Eigen)
