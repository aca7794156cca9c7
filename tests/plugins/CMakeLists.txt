# Every shipped plugin: loads, holds, update() allocation-free; joint_pd convergence.
torquelab_test(test_plugins test_plugins.cpp LIBS torquelab_supervisor_core torquelab_alloc_guard TIMEOUT 60)
# Build all of plugins/ first: the test iterates build/plugins/*.so.
get_property(plugin_targets DIRECTORY ${PROJECT_SOURCE_DIR}/plugins PROPERTY SUBDIRECTORIES)
foreach(d ${plugin_targets})
  get_property(ts DIRECTORY ${d} PROPERTY BUILDSYSTEM_TARGETS)
  if(ts)
    add_dependencies(test_plugins ${ts})
  endif()
endforeach()
