# sim/can/arm: the whole simulated arm on CAN — every joint's CiA 402 drive and the
# wrist ATI F/T board on the hub's buses, backed by one Simbody plant (sim/plant.h), and the
# torquelab-arm-emulator program that hosts the hubs.
add_library(torquelab_arm_emulator STATIC plant_joints.cpp arm_emulator.cpp)
target_include_directories(torquelab_arm_emulator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_arm_emulator PUBLIC torquelab_can_emulator torquelab_can_master torquelab_sim)

add_executable(torquelab-arm-emulator arm_emulator_main.cpp)
target_link_libraries(torquelab-arm-emulator PRIVATE torquelab_arm_emulator)
set_target_properties(torquelab-arm-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
