# The simulated backend: Simbody plant (Simbody-only TU) and the HAL backend over it.
add_library(torquelab_sim STATIC plant.cpp sim_backend.cpp)
torquelab_simbody_target(torquelab_sim)
target_include_directories(torquelab_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_sim PUBLIC torquelab_robot PRIVATE torquelab_simbody_arm)

# The robot's side of the CAN bus: emulated CiA 402 drives and the ATI sensor (sim/can/), and
# the arm emulator that puts this plant behind them (sim/can/arm/).
add_subdirectory(can)
