# hal/can/master: the CANopen master (SDO client, bring-up, SYNC/PDO cycle, heartbeat and EMCY
# consumers), the CiA 402 CST drive driver, the ATI F/T driver and the CAN HAL backend
# (docs/architecture.md §3, docs/canopen.md). Built on the pure codecs of hal/can/canopen and CanPort.
add_library(torquelab_can_master STATIC
  sdo_client.cpp
  bringup.cpp
  cia402_drive.cpp
  ati_ft_sensor.cpp
  can_master.cpp
  can_config.cpp
  can_backend.cpp)
target_include_directories(torquelab_can_master PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_can_master PUBLIC torquelab_canopen torquelab_can_port PRIVATE yaml-cpp torquelab_robot)
