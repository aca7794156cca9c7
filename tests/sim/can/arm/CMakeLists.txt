# Tests of sim/can/arm: the arm emulator driven by the real CAN master (CanBackend on
# hubs the test hosts, unique bus names per test) against the Simbody plant.
torquelab_test(test_arm_emulator test_arm_emulator.cpp
  LIBS torquelab_arm_emulator torquelab_model TIMEOUT 120)
