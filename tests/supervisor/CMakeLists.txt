# Test plugins (built into build/tests/supervisor/plugins*, never into build/plugins/).
set(tp ${CMAKE_CURRENT_BINARY_DIR}/plugins)
torquelab_plugin(faulty plugins/faulty.cpp OUTPUT_DIR ${tp})
torquelab_plugin(configure_throws plugins/configure_throws.cpp OUTPUT_DIR ${tp})
torquelab_plugin(needs_sensor plugins/needs_sensor.cpp OUTPUT_DIR ${tp})
torquelab_plugin(no_factory plugins/no_factory.cpp OUTPUT_DIR ${tp})
# Same faulty source, exporting another controller ABI version.
torquelab_plugin(bad_abi plugins/faulty.cpp OUTPUT_DIR ${tp})
target_compile_definitions(torquelab_plugin_bad_abi PRIVATE TORQUELAB_EXPORTED_ABI_VERSION=999)
# Two versions of one plugin, same file name in two folders (hot reload).
foreach(v 1 2)
  torquelab_plugin(versioned plugins/versioned.cpp OUTPUT_DIR ${tp}/v${v} TARGET test_plugin_versioned_v${v})
  target_compile_definitions(test_plugin_versioned_v${v} PRIVATE TORQUELAB_TEST_VERSION=${v})
endforeach()


set(test_plugins torquelab_plugin_faulty torquelab_plugin_configure_throws torquelab_plugin_needs_sensor
    torquelab_plugin_no_factory torquelab_plugin_bad_abi test_plugin_versioned_v1 test_plugin_versioned_v2
    torquelab_plugin_joint_pd)
torquelab_test(test_supervisor test_supervisor.cpp test_latest_value.cpp LIBS torquelab_supervisor_core torquelab_alloc_guard TIMEOUT 120 LABELS threads)
add_dependencies(test_supervisor ${test_plugins})

# The LCM node's pieces alone: no transport, time as an argument.
torquelab_test(test_node_pieces test_node_pieces.cpp LIBS torquelab_supervisor_lcm TIMEOUT 60)
torquelab_test(test_model_velocity_observer test_model_velocity_observer.cpp TIMEOUT 30)
