# Tests of sim/can/arm: the arm emulator driven by the real CAN master (CanBackend on
# hubs the test hosts, unique bus names per test) against the Simbody plant.
torquelab_test(test_arm_emulator test_arm_emulator.cpp
  LIBS torquelab_arm_emulator torquelab_model TIMEOUT 120)
# CAN faults end to end (the HAL loop in lockstep over the backend and the emulated arm; LCM
# ports 7717–7722): each fault's status, timing in cycles, and recovery by RESET + ENABLE.
torquelab_test(test_can_faults test_can_faults.cpp
  LIBS torquelab_arm_emulator torquelab_hal torquelab_model TIMEOUT 300)
# Real drives' behaviour seen from the bus (issue 25): bring-up to Switched on, enable with the
# holding torque, disable by 0x0007, a brake that takes time to close.
torquelab_test(test_real_drives test_real_drives.cpp
  LIBS torquelab_arm_emulator torquelab_model TIMEOUT 120)
# The emulated arm's timers on their own deadlines in real time (a frozen master's heartbeat
# timeout seen from the bus, in ms): alone, since a loaded host delays the emulator's wake-up.
torquelab_test(test_emulator_time test_emulator_time.cpp
  LIBS torquelab_arm_emulator torquelab_model TIMEOUT 60 LABELS realtime RUN_SERIAL)
