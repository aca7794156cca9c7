# torquelab_add_controller(NAME SOURCES src... [LIBS lib...] [OUTPUT_DIR dir] [TARGET target]
#                          [CHECK_ROBOT robot.yaml] [NO_CHECK])
#
# Builds the controller plugin lib<NAME>.so, the way the supervisor needs it (docs/architecture.md §4):
#   - a MODULE library linked against the controller contract (torquelab::controller: the
#     headers, Eigen, the robot model), C++20;
#   - -fno-gnu-unique (GCC): without it, a plugin's inline/template statics are STB_GNU_UNIQUE,
#     dlclose becomes a no-op and a hot reload silently keeps running the old code;
#   - hidden visibility: only the two symbols of TORQUELAB_CONTROLLER(Class) are exported;
#   - the ABI check: after every build, `torquelab check-plugin` loads the library the way the
#     supervisor does (controller ABI version, factory, declared parameters, configure() on
#     CHECK_ROBOT, one cycle at rest, no STB_GNU_UNIQUE symbol). A failed check fails the build,
#     and is run again by the next one. NO_CHECK skips it (test plugins that are broken on purpose).
#
# Set by the caller (torquelabConfig.cmake, or plugins/CMakeLists.txt in the tree):
#   TORQUELAB_CONTROLLER_LINK  what a plugin links (torquelab::controller)
#   TORQUELAB_CLI              the torquelab program that runs the check ("" = no check)
#   TORQUELAB_CLI_DEPENDS      a target to build first (the in-tree program), or empty
#
# NAME is the controller's file name ([a-z0-9_]+; the controller's info().name should match).
# The target is NAME unless TARGET names it. OUTPUT_DIR defaults to TORQUELAB_CONTROLLER_OUTPUT_DIR,
# else the current binary folder. CHECK_ROBOT defaults to TORQUELAB_CHECK_ROBOT (the shipped iiwa14).
#
# Used by torquelab's own plugins (plugins/*/CMakeLists.txt) and, through find_package(torquelab),
# by controllers built outside the tree (`torquelab new-controller`).
function(torquelab_add_controller name)
  cmake_parse_arguments(P "NO_CHECK" "OUTPUT_DIR;TARGET;CHECK_ROBOT" "SOURCES;LIBS" ${ARGN})
  if(NOT name MATCHES "^[a-z0-9_]+$")
    message(FATAL_ERROR "torquelab_add_controller: name '${name}': expected [a-z0-9_]+ (it is the file "
                        "lib<name>.so and the name `torquelab switch` takes)")
  endif()
  if(P_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "torquelab_add_controller(${name}): unexpected arguments '${P_UNPARSED_ARGUMENTS}' "
                        "(expected SOURCES src... [LIBS lib...] [OUTPUT_DIR dir] [TARGET t] [CHECK_ROBOT f] [NO_CHECK])")
  endif()
  if(NOT P_SOURCES)
    message(FATAL_ERROR "torquelab_add_controller(${name}): no SOURCES")
  endif()
  set(target ${name})
  if(P_TARGET)
    set(target ${P_TARGET})
  endif()
  set(out_dir ${P_OUTPUT_DIR})
  if(NOT out_dir)
    set(out_dir ${TORQUELAB_CONTROLLER_OUTPUT_DIR})
  endif()
  if(NOT out_dir)
    set(out_dir ${CMAKE_CURRENT_BINARY_DIR})
  endif()

  add_library(${target} MODULE ${P_SOURCES})
  target_link_libraries(${target} PRIVATE ${TORQUELAB_CONTROLLER_LINK} ${P_LIBS})
  target_compile_features(${target} PRIVATE cxx_std_20)
  target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${name} PREFIX "lib" POSITION_INDEPENDENT_CODE ON
                        LIBRARY_OUTPUT_DIRECTORY ${out_dir}
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

  if(P_NO_CHECK OR NOT TORQUELAB_CLI)
    return()
  endif()
  set(robot ${P_CHECK_ROBOT})
  if(NOT robot)
    set(robot ${TORQUELAB_CHECK_ROBOT})
  endif()
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/${target}.checked)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${TORQUELAB_CLI} check-plugin $<TARGET_FILE:${target}> --robot ${robot} --quiet
    COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
    DEPENDS ${target} ${TORQUELAB_CLI_DEPENDS}
    COMMENT "torquelab check-plugin lib${name}.so (ABI, symbols, configure and one cycle on ${robot})"
    VERBATIM)
  add_custom_target(${target}_check ALL DEPENDS ${stamp})
endfunction()
