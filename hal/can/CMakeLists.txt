# hal/can: the CAN backend's layers (DESIGN §4), each a library testable alone:
#   port/     CanPort: SocketCAN (PF_CAN) and the userspace hub stand-in (AF_UNIX SEQPACKET),
#             the SocketCAN filter rule, an in-process virtual bus
#   canopen/  frame codecs: NMT, SYNC, SDO (expedited), PDO mapping, EMCY, heartbeat, CiA 402
#             statusword/controlword and state machine, ATI Net CAN OEM, bus budget
foreach(layer port canopen)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()
