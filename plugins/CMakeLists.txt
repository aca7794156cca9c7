# Controller plugins: one folder per plugin, each with a CMakeLists.txt calling
# torquelab_plugin(). Every subfolder with a CMakeLists.txt is added automatically.
#
# torquelab_plugin(name src... [LIBS lib...] [OUTPUT_DIR dir] [TARGET target])
#   builds lib<name>.so as a MODULE library into build/plugins/ (or OUTPUT_DIR), with
#   -fno-gnu-unique (DESIGN §5: otherwise dlclose is a no-op and a reload runs old code) and
#   hidden visibility (only the two BOOST_DLL_ALIAS symbols are exported). The target is
#   torquelab_plugin_<name> unless TARGET names it.
function(torquelab_plugin name)
  cmake_parse_arguments(P "" "OUTPUT_DIR;TARGET" "LIBS" ${ARGN})
  if(NOT P_OUTPUT_DIR)
    set(P_OUTPUT_DIR ${PROJECT_BINARY_DIR}/plugins)
  endif()
  set(target torquelab_plugin_${name})
  if(P_TARGET)
    set(target ${P_TARGET})
  endif()
  add_library(${target} MODULE ${P_UNPARSED_ARGUMENTS})
  # torquelab_model: the model's free functions (rpy/quaternion maps, ...) linked in statically.
  target_link_libraries(${target} PRIVATE torquelab_controller torquelab_model ${P_LIBS})
  target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)
  set_target_properties(${target} PROPERTIES OUTPUT_NAME ${name} PREFIX "lib"
                        LIBRARY_OUTPUT_DIRECTORY ${P_OUTPUT_DIR}
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()

file(GLOB children LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(child ${children})
  if(IS_DIRECTORY ${child} AND EXISTS ${child}/CMakeLists.txt)
    add_subdirectory(${child})
  endif()
endforeach()
