# `cmake --install build --prefix P` and `cpack -G DEB` (scripts/package), one layout:
#   P/bin/                         torquelab, torquelab-hal, torquelab-supervisor, the emulators, the hub
#   P/lib/torquelab/plugins/       the shipped controller plugins (the supervisor's default folder)
#   P/lib/libtorquelab_*.a         the model, the robot description, the supervisor core (static, PIC)
#   P/lib/cmake/torquelab/         find_package(torquelab): imported targets torquelab::controller,
#                                  torquelab::model, torquelab::supervisor, torquelab::lcmtypes and
#                                  torquelab_add_controller()
#   P/include/torquelab/           the controller contract (controllers/, model/), lcmtypes/ and the
#                                  generated LCM headers (torquelab/*.hpp under P/include)
#   P/share/torquelab/             robots/, experiments/, lcmtypes/ (.lcm and the lcm-spy jar),
#                                  tools/ (plot script, new-controller templates)
#   P/share/doc/torquelab/         README.md, docs/
# Programs find their plugins and data relative to their own executable (robots/description/install_paths.h).
include(CMakePackageConfigHelpers)

foreach(program torquelab torquelab-hal torquelab-supervisor torquelab-arm-emulator torquelab-drive-emulator
                torquelab-can-hub)
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION bin)
  endif()
endforeach()

# The SDK of a controller built outside the tree.
set_target_properties(torquelab_controller PROPERTIES EXPORT_NAME controller)
set_target_properties(torquelab_model PROPERTIES EXPORT_NAME model)
set_target_properties(torquelab_model_engine PROPERTIES EXPORT_NAME model_engine)
set_target_properties(torquelab_simbody_arm PROPERTIES EXPORT_NAME simbody_arm)
set_target_properties(torquelab_robot PROPERTIES EXPORT_NAME robot)
set_target_properties(torquelab_supervisor_core PROPERTIES EXPORT_NAME supervisor)
set_target_properties(torquelab_lcmtypes PROPERTIES EXPORT_NAME lcmtypes)
install(TARGETS torquelab_controller torquelab_model torquelab_model_engine torquelab_simbody_arm torquelab_robot
                torquelab_supervisor_core torquelab_lcmtypes
        EXPORT torquelabTargets ARCHIVE DESTINATION lib)
install(EXPORT torquelabTargets NAMESPACE torquelab:: DESTINATION lib/cmake/torquelab)
install(FILES controllers/controller.h controllers/trajectory.h controllers/task_space.h controllers/build_flavour.h
              controllers/so3.h controllers/task_reference.h controllers/workspace.h controllers/pose_goal.h
              controllers/task_params.h controllers/task_guard.h controllers/task_torque.h controllers/rate_shaper.h
              controllers/friction.h controllers/damping_probe.h
              controllers/plugin_loader.h
        DESTINATION include/torquelab/controllers)
install(FILES controllers/supervisor/supervisor.h controllers/supervisor/hold.h controllers/supervisor/latest_value.h
              controllers/supervisor/stats.h
        DESTINATION include/torquelab/controllers/supervisor)
install(FILES controllers/model/model.h controllers/model/model_engine.h controllers/model/tool_load.h
        DESTINATION include/torquelab/model)
install(FILES robots/description/robot.h robots/description/install_paths.h
        DESTINATION include/torquelab/robots/description)
install(FILES lcmtypes/channels.h lcmtypes/owner.h DESTINATION include/torquelab/lcmtypes)
install(DIRECTORY ${PROJECT_BINARY_DIR}/lcmtypes/cpp/torquelab DESTINATION include FILES_MATCHING PATTERN "*.hpp")

# The controller ABI version the installed headers define (controllers/controller.h).
file(STRINGS controllers/controller.h abi_line REGEX "kControllerAbiVersion = [0-9]+")
# (The line ends in ';': "inline constexpr int kControllerAbiVersion = 1;".)
if(NOT abi_line MATCHES "kControllerAbiVersion = ([0-9]+)")
  message(FATAL_ERROR "controllers/controller.h: no kControllerAbiVersion = N found")
endif()
set(TORQUELAB_CONTROLLER_ABI ${CMAKE_MATCH_1})
set(TORQUELAB_SHARE share/torquelab)
set(TORQUELAB_LIB lib)
set(TORQUELAB_BIN bin)
configure_package_config_file(tools/cmake/torquelabConfig.cmake.in ${PROJECT_BINARY_DIR}/torquelabConfig.cmake
                              INSTALL_DESTINATION lib/cmake/torquelab
                              PATH_VARS TORQUELAB_SHARE TORQUELAB_LIB TORQUELAB_BIN)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/torquelabConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/torquelabConfig.cmake ${PROJECT_BINARY_DIR}/torquelabConfigVersion.cmake
              tools/cmake/TorquelabController.cmake
        DESTINATION lib/cmake/torquelab)

# robots/description/ is the description library's source, not robot data.
install(DIRECTORY robots experiments DESTINATION share/torquelab PATTERN description EXCLUDE)
install(FILES ${TORQUELAB_LCM_FILES} DESTINATION share/torquelab/lcmtypes)
if(TARGET torquelab_lcmtypes_jar)
  install(FILES ${PROJECT_BINARY_DIR}/lcmtypes/torquelab_lcmtypes.jar DESTINATION share/torquelab/lcmtypes)
endif()
install(PROGRAMS tools/plot_csv.py DESTINATION share/torquelab/tools)
install(DIRECTORY tools/templates DESTINATION share/torquelab/tools)
install(FILES README.md DESTINATION share/doc/torquelab)
install(DIRECTORY docs/ DESTINATION share/doc/torquelab/docs)

# cpack -G DEB (scripts/package): one package with the stack, the plugins, the data and the SDK.
# Run-time libraries come from dpkg-shlibdeps; the SDK's find_package(torquelab) needs the -dev
# packages its imported targets name.
set(CPACK_PACKAGE_NAME torquelab)
set(CPACK_PACKAGE_VENDOR "torquelab")
set(CPACK_PACKAGE_CONTACT "torquelab maintainers <torquelab@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "control stack of a torque-controlled robot arm (LCM, CANopen, Simbody, plugins)")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "liblcm-bin, liblcm-dev, libeigen3-dev, libboost-dev, libboost-filesystem-dev, libyaml-cpp-dev, liburdfdom-dev, libsimbody-dev, pkg-config, cmake, g++")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "liblcm-java, default-jre-headless, libjchart2d-java, python3-matplotlib, python3-h5py, python3-pandas, libgtest-dev")
set(CPACK_GENERATOR DEB)
include(CPack)
