# hal/can/port: CanPort (can_port.h) with its two implementations, SocketCAN and the
# userspace hub client, the SocketCAN filter rule, and the hub itself (library + program).
add_library(torquelab_can_port STATIC
  can_port.cpp
  filter.cpp
  socketcan_port.cpp
  hub_protocol.cpp
  hub.cpp
  hub_port.cpp)
target_include_directories(torquelab_can_port PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_can_port PUBLIC Threads::Threads)

add_executable(torquelab-can-hub hub_main.cpp)
target_link_libraries(torquelab-can-hub PRIVATE torquelab_can_port)
set_target_properties(torquelab-can-hub PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
