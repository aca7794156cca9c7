# Generate C++ headers (and, with a JDK, a jar for lcm-spy) from the .lcm files.
file(GLOB TORQUELAB_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(TORQUELAB_LCM_FILES ${TORQUELAB_LCM_FILES} PARENT_SCOPE)  # installed (TorquelabInstall.cmake)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(headers)
foreach(f ${TORQUELAB_LCM_FILES})
  get_filename_component(stem ${f} NAME_WE)
  list(APPEND headers ${gen_dir}/torquelab/${stem}.hpp)
endforeach()
# Each generated decoder is then hardened against lengths the buffer cannot hold
# (harden_decoders.cmake says why): a malformed message must be dropped, not allocate gigabytes
# or throw out of an LCM handler.
set(harden)
foreach(h ${headers})
  list(APPEND harden COMMAND ${CMAKE_COMMAND} -Dheader=${h} -P ${CMAKE_CURRENT_SOURCE_DIR}/harden_decoders.cmake)
endforeach()
add_custom_command(OUTPUT ${headers}
  COMMAND ${LCM_GEN} -x --cpp-hpath ${gen_dir} ${TORQUELAB_LCM_FILES}
  ${harden}
  DEPENDS ${TORQUELAB_LCM_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/harden_decoders.cmake
  COMMENT "lcm-gen: C++ headers for torquelab types (decoders hardened)")
add_custom_target(torquelab_lcmtypes_gen DEPENDS ${headers})
add_library(torquelab_lcmtypes INTERFACE)
add_dependencies(torquelab_lcmtypes torquelab_lcmtypes_gen)
target_include_directories(torquelab_lcmtypes INTERFACE $<BUILD_INTERFACE:${gen_dir}> $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:include> $<INSTALL_INTERFACE:include/torquelab>)
target_link_libraries(torquelab_lcmtypes INTERFACE PkgConfig::LCM)

option(TORQUELAB_BUILD_JAR "Build torquelab_lcmtypes.jar for lcm-spy (sanitizer and fuzz builds skip it)" ON)
if(TORQUELAB_BUILD_JAR AND Java_Development_FOUND AND EXISTS /usr/share/java/lcm.jar)
  set(jdir ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(jar ${CMAKE_CURRENT_BINARY_DIR}/torquelab_lcmtypes.jar)
  add_custom_command(OUTPUT ${jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${jdir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${jdir}/src ${jdir}/classes
    COMMAND ${LCM_GEN} -j --jpath ${jdir}/src ${TORQUELAB_LCM_FILES}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp /usr/share/java/lcm.jar -d ${jdir}/classes ${jdir}/src/torquelab/*.java
    COMMAND ${Java_JAR_EXECUTABLE} cf ${jar} -C ${jdir}/classes .
    DEPENDS ${TORQUELAB_LCM_FILES}
    COMMENT "lcm-gen + javac: torquelab_lcmtypes.jar for lcm-spy")
  add_custom_target(torquelab_lcmtypes_jar ALL DEPENDS ${jar})
else()
  message(STATUS "No JDK or /usr/share/java/lcm.jar: lcm-spy jar not built")
endif()
