# hal/can/canopen: frame-level CANopen / CiA 402 / ATI Net CAN OEM codecs and state logic
# (docs/architecture.md §3, docs/canopen.md). Pure: no I/O, no clock, no dependency on hal/can/port —
# frames are Linux `struct can_frame` (<linux/can.h>, linux-libc-dev).
add_library(torquelab_canopen STATIC
  frame.cpp
  nmt.cpp
  sdo.cpp
  pdo.cpp
  emcy.cpp
  cia402.cpp
  cia402_slave.cpp
  cst_units.cpp
  ati_ft.cpp
  bus_budget.cpp)
target_include_directories(torquelab_canopen PUBLIC ${PROJECT_SOURCE_DIR})
