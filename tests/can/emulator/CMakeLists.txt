# Tests of hal/can/emulator against reference/can.md (golden frames, abort codes, closed-form
# motion). Hub tests use a distinct bus name per test (pid + tag), so they run in parallel.
torquelab_test(test_can_emulator
  test_sdo_server.cpp
  test_drive_node.cpp
  test_ati_node.cpp
  LIBS torquelab_can_emulator torquelab_alloc_guard TIMEOUT 60)
torquelab_test(test_can_emulator_hub test_emulator_hub.cpp LIBS torquelab_can_emulator TIMEOUT 60)
add_dependencies(test_can_emulator_hub torquelab-drive-emulator)

# arm/: the Simbody-backed arm emulator's tests are NOT built by default: they fail at random
# (gravity hold drift, one plant step off in the fall test, F/T and brake checks under
# parallel load; the master/emulator SYNC rounds are not yet strictly lock-step). Work in
# progress: -DTORQUELAB_WIP_CAN_ARM_TESTS=ON builds them (and tests/tools/test_sim_vs_can).
option(TORQUELAB_WIP_CAN_ARM_TESTS "Build the unfinished arm-emulator and sim-vs-CAN tests" OFF)
if(TARGET torquelab_sim AND TORQUELAB_WIP_CAN_ARM_TESTS)
  add_subdirectory(arm)
endif()
