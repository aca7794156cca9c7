# Task-space plugins proven in the lockstep sim, through the real HAL and supervisor. One
# executable; every TEST runs its own HAL + supervisor on its own udpm port (7900-7999).
# RUN_SERIAL: each test is already three busy processes (HAL, supervisor, recorder). With two
# at once on a 2-core host one orientation-step run once deviated 22 % from the closed form
# (not reproduced alone, cause not found; the wall-clock bounds are widened in stack.h since).
# Serial, the suite takes ~20-35 s.
# (torquelab_test() spelled out here only to add RUN_SERIAL.)
add_executable(test_task_space test_task_space.cpp test_switching.cpp test_nullspace.cpp test_hybrid.cpp
  test_defaults.cpp test_reflex.cpp test_planar.cpp test_singular.cpp test_task_guard.cpp
  ${PROJECT_SOURCE_DIR}/tools/torquelab/smoothness.cpp)  # test_defaults reports summarize's spectrum figure
target_include_directories(test_task_space PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests
                                                   ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(test_task_space PRIVATE torquelab_model torquelab_lcmtypes torquelab_alloc_guard
  torquelab_controller torquelab_sim GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_definitions(test_task_space PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
torquelab_timeout(timeout 300)
torquelab_timeout(discovery 60)
gtest_discover_tests(test_task_space DISCOVERY_TIMEOUT ${discovery} PROPERTIES TIMEOUT ${timeout} RUN_SERIAL TRUE)
# The nullspace law with the Moore–Penrose projector in place of Nᵀ: the shipped source built a
# second time (plugins/nullspace/nullspace.cpp), loaded by the tests that show it disturbs the task.
torquelab_plugin(nullspace_moore_penrose ${PROJECT_SOURCE_DIR}/plugins/nullspace/nullspace.cpp
                 OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
target_compile_definitions(torquelab_plugin_nullspace_moore_penrose PRIVATE TORQUELAB_NULLSPACE_MOORE_PENROSE)
target_include_directories(torquelab_plugin_nullspace_moore_penrose PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_task_space PRIVATE
  TORQUELAB_MOORE_PENROSE_PLUGIN="$<TARGET_FILE:torquelab_plugin_nullspace_moore_penrose>")
add_dependencies(test_task_space torquelab_plugin_nullspace_moore_penrose torquelab-hal torquelab-supervisor torquelab
  torquelab-arm-emulator torquelab_plugin_computed_torque
  torquelab_plugin_nullspace torquelab_plugin_hybrid_force_position torquelab_plugin_joint_pd)

# The robustness matrix (test_robustness.cpp): the same goal set on a realistic plant and on one
# that differs from the model, every plugin on every robot. Label `matrix`: the ASan stage leaves
# it out (24 more runs of the code test_defaults already runs there under the sanitizers).
add_executable(test_robustness test_robustness.cpp ${PROJECT_SOURCE_DIR}/tools/torquelab/smoothness.cpp)
target_include_directories(test_robustness PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests
                                                   ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(test_robustness PRIVATE torquelab_model torquelab_lcmtypes torquelab_controller torquelab_sim
  GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_definitions(test_robustness PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
gtest_discover_tests(test_robustness DISCOVERY_TIMEOUT ${discovery} PROPERTIES TIMEOUT ${timeout} RUN_SERIAL TRUE
                     LABELS matrix)
add_dependencies(test_robustness torquelab-hal torquelab-supervisor torquelab torquelab_plugin_computed_torque
  torquelab_plugin_nullspace torquelab_plugin_hybrid_force_position torquelab_plugin_joint_pd)
