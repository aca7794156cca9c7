# Tests of hal/can/port (docs/canopen.md §11, §12). Hub tests use a distinct bus name per
# test (pid + tag), so they run in parallel.
torquelab_test(test_can_filter test_filter.cpp LIBS torquelab_can_port TIMEOUT 30)
torquelab_test(test_can_hub_port test_hub_port.cpp LIBS torquelab_can_port TIMEOUT 60 LABELS threads)
torquelab_test(test_can_hub_process test_hub_process.cpp LIBS torquelab_can_port TIMEOUT 60 LABELS threads)
add_dependencies(test_can_hub_process torquelab-can-hub)
torquelab_test(test_can_socketcan_open test_socketcan_open.cpp LIBS torquelab_can_port TIMEOUT 30)

# Real SocketCAN loopback on vcan0/can0; exit 77 (skipped) where the kernel has no CAN.
add_executable(test_can_socketcan_runtime socketcan_runtime.cpp)
target_link_libraries(test_can_socketcan_runtime PRIVATE torquelab_can_port)
add_test(NAME can_port.socketcan_runtime COMMAND test_can_socketcan_runtime)
set_tests_properties(can_port.socketcan_runtime PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 30)

# SocketCAN on a real kernel's vcan0 (own-frame flag, filters against filter.h, the interface
# taken down and up under a CanBackend, txqueuelen) and link_kind. scripts/test-socketcan runs it in
# a VM with Debian's kernel; here, without kernel CAN, its vcan tests are SKIPPED with the reason.
torquelab_test(test_can_socketcan_vcan test_socketcan_vcan.cpp LIBS torquelab_can_master TIMEOUT 60)
