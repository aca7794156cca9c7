# bench_smoothness: issue 21's smoothness table (every shipped plugin on every shipped robot, the
# realistic plant, lockstep and real time, sim and CAN over the emulated arm) from the standard
# goal set of tests/controllers/defaults_rig.h. Real time depends on the host's load, so it is a
# benchmark run by hand (bench/README.md), not a test.
if(TARGET torquelab_sim)
  add_executable(bench_smoothness bench_smoothness.cpp ${PROJECT_SOURCE_DIR}/tools/torquelab/smoothness.cpp)
  target_include_directories(bench_smoothness PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests
                                                      ${PROJECT_SOURCE_DIR}/tools)
  target_link_libraries(bench_smoothness PRIVATE torquelab_model torquelab_lcmtypes torquelab_controller torquelab_sim
                        GTest::gtest Threads::Threads)
  target_compile_definitions(bench_smoothness PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                      TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(bench_smoothness torquelab-hal torquelab-supervisor torquelab torquelab_plugin_computed_torque
    torquelab_plugin_nullspace torquelab_plugin_hybrid_force_position torquelab_plugin_joint_pd)
endif()
