# Controller plugins: one folder per plugin, each with a CMakeLists.txt calling
# torquelab_add_controller() (tools/cmake/TorquelabController.cmake), the same function a
# controller outside the tree gets from find_package(torquelab). Every subfolder with a
# CMakeLists.txt is added automatically. The plugins go to build/plugins/ (the supervisor's
# default folder in a build tree) and are installed into PREFIX/lib/torquelab/plugins.
# (The TORQUELAB_CONTROLLER_* settings are made in the top CMakeLists.txt, for tests/ too.)

# torquelab_plugin(name src... [LIBS lib...] [OUTPUT_DIR dir] [TARGET target]): a test plugin
# (tests/supervisor: broken on purpose, versions for hot reload), not checked and not installed.
# The target is torquelab_plugin_<name> unless TARGET names it.
function(torquelab_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIR;TARGET" "LIBS" ${ARGN})
  set(target torquelab_plugin_${name})
  if(P_TARGET)
    set(target ${P_TARGET})
  endif()
  torquelab_add_controller(${name} SOURCES ${P_UNPARSED_ARGUMENTS} LIBS ${P_LIBS} OUTPUT_DIR ${P_OUTPUT_DIR}
                           TARGET ${target} NO_CHECK)
endfunction()

file(GLOB children LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(child ${children})
  if(IS_DIRECTORY ${child} AND EXISTS ${child}/CMakeLists.txt)
    add_subdirectory(${child})
    get_filename_component(plugin ${child} NAME)
    install(TARGETS torquelab_plugin_${plugin} LIBRARY DESTINATION lib/torquelab/plugins)
  endif()
endforeach()
