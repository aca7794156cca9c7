# Simulator tests: the plant against independent expectations (Eigen model, closed forms,
# physical laws) and the SimBackend drive/sensor behaviour. Plain C++/Eigen TUs: the plant
# header carries no Simbody.
torquelab_test(test_sim_plant test_plant.cpp LIBS torquelab_sim torquelab_model)
torquelab_test(test_sim_plant_realism test_plant_realism.cpp LIBS torquelab_sim torquelab_model)
torquelab_test(test_sim_contact test_contact_sensor.cpp LIBS torquelab_sim torquelab_model)
torquelab_test(test_sim_backend test_sim_backend.cpp LIBS torquelab_sim torquelab_model)

# The emulated CAN devices (sim/can/) and the arm emulator (sim/can/arm/).
add_subdirectory(can)
