# Tests of hal/can/master: SDO client, bring-up against the reference's golden frames, the
# CiA 402 drive driver, the master's cycle on the userspace hub (closed-form motion, heartbeat
# loss, EMCY, missing TPDOs), the bus budget, and can.yaml. Fake drive nodes: fake_cst_node.h.
torquelab_test(test_can_master
  test_sdo_client.cpp
  test_bringup.cpp
  test_cia402_drive.cpp
  test_can_master.cpp
  test_can_config.cpp
  test_ati_ft_sensor.cpp
  test_can_master_frames.cpp
  LIBS torquelab_can_master torquelab_alloc_guard TIMEOUT 120 LABELS threads)
