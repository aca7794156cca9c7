# Tests of sim/can against docs/canopen.md (golden frames, abort codes, closed-form
# motion). Hub tests use a distinct bus name per test (pid + tag), so they run in parallel.
torquelab_test(test_can_emulator
  test_sdo_server.cpp
  test_drive_node.cpp
  test_ati_node.cpp
  LIBS torquelab_can_emulator torquelab_alloc_guard TIMEOUT 60)
torquelab_test(test_can_emulator_hub test_emulator_hub.cpp LIBS torquelab_can_emulator TIMEOUT 60)
add_dependencies(test_can_emulator_hub torquelab-drive-emulator)

# arm/: the Simbody-backed arm emulator driven by the real CAN master, in lockstep.
if(TARGET torquelab_sim)
  add_subdirectory(arm)
endif()
