# libFuzzer targets (configure with clang: -DCMAKE_CXX_COMPILER=clang++-14 -DTORQUELAB_FUZZ=ON;
# scripts/test-fuzz does it). The whole project is then compiled with -fsanitize=address,undefined,
# and the libraries the targets exercise (TORQUELAB_FUZZ_COVERED, top-level CMakeLists.txt) and the
# targets themselves also with -fsanitize=fuzzer-no-link (coverage for libFuzzer's guidance); each
# target links libFuzzer's main. Seed corpora:
# corpus/<target>/ (written by fuzz_seeds, see seeds.cpp). `fuzz_targets` builds them all.
set(fuzz_targets)
function(torquelab_fuzz name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name} ${F_UNPARSED_ARGUMENTS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link)  # the LCM decode inlined here
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             TORQUELAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set(fuzz_targets ${fuzz_targets} ${name} PARENT_SCOPE)
endfunction()

# (a) LCM decode paths of the HAL and the supervisor, and the checks after decode
torquelab_fuzz(fuzz_hal_messages fuzz_hal_messages.cpp LIBS torquelab_hal torquelab_robot)
torquelab_fuzz(fuzz_supervisor_messages fuzz_supervisor_messages.cpp LIBS torquelab_supervisor_lcm)
torquelab_fuzz(fuzz_goals fuzz_goals.cpp LIBS torquelab_supervisor_lcm)
add_dependencies(fuzz_goals torquelab_plugin_joint_pd torquelab_plugin_computed_torque torquelab_plugin_nullspace
                 torquelab_plugin_hybrid_force_position)
# (b) CANopen / CiA 402 / ATI codecs
torquelab_fuzz(fuzz_canopen fuzz_canopen.cpp LIBS torquelab_canopen)
# (c) the CAN hub protocol
torquelab_fuzz(fuzz_can_hub fuzz_can_hub.cpp LIBS torquelab_can_port)
# (d) file loaders: robot.yaml, can.yaml, experiment files
torquelab_fuzz(fuzz_robot_yaml fuzz_robot_yaml.cpp LIBS torquelab_model)
torquelab_fuzz(fuzz_can_yaml fuzz_can_yaml.cpp LIBS torquelab_can_master)
torquelab_fuzz(fuzz_experiment fuzz_experiment.cpp LIBS torquelab_experiment_file)

# The seed writer (an ordinary program, no libFuzzer main).
add_executable(fuzz_seeds seeds.cpp)
target_include_directories(fuzz_seeds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_seeds PRIVATE torquelab_robot torquelab_lcmtypes torquelab_canopen)
target_compile_definitions(fuzz_seeds PRIVATE TORQUELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(fuzz_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

add_custom_target(fuzz_targets DEPENDS ${fuzz_targets} fuzz_seeds)
