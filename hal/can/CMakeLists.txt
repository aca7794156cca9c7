# hal/can: the CAN backend's layers (docs/architecture.md §3), each a library testable alone:
#   port/     CanPort: SocketCAN (PF_CAN) and the userspace hub stand-in (AF_UNIX SEQPACKET),
#             the SocketCAN filter rule, an in-process virtual bus
#   canopen/  frame codecs: NMT, SYNC, SDO (expedited), PDO mapping, EMCY, heartbeat, CiA 402
#             statusword/controlword and state machine, ATI Net CAN OEM, bus budget
#   master/   the CANopen master (SDO client, §9 bring-up, SYNC, heartbeat/EMCY watch), the
#             CiA 402 drive and ATI sensor drivers, CanBackend (hal::Backend) and can.yaml
# The emulated devices on the other side of the bus (drive nodes, ATI sensor, the arm
# emulator) are the robot's side: they live in sim/can/.
foreach(layer port canopen master)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
