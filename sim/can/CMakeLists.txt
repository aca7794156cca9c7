# sim/can: emulated CAN devices (docs/architecture.md §3, docs/canopen.md) — CiA 402 drive nodes
# with an object dictionary, SDO server, NMT slave, heartbeat, PDOs and CST on a JointPlant,
# and the ATI Net CAN OEM force-torque board — plus the BusEmulator that puts them on a
# CanPort, and the torquelab-drive-emulator program.
add_library(torquelab_can_emulator STATIC
  object_dictionary.cpp
  sdo_server.cpp
  joint_plant.cpp
  drive_node.cpp
  ati_node.cpp
  bus_emulator.cpp)
target_include_directories(torquelab_can_emulator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_can_emulator PUBLIC torquelab_canopen torquelab_can_port)

add_executable(torquelab-drive-emulator drive_emulator_main.cpp)
target_link_libraries(torquelab-drive-emulator PRIVATE torquelab_can_emulator)
set_target_properties(torquelab-drive-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(TARGET torquelab_sim)
  add_subdirectory(arm)
endif()
