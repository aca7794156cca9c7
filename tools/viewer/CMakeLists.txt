# torquelab-viewer (docs/viewer.md): the arm in 3D in a browser, live over LCM or from a recording.
# HTTP + WebSocket: Boost.Beast (header-only, in Debian's libboost-dev); arguments: CLI11
# (libcli11-dev); the page's three.js and urdf-loader come from npm (tools/npm/package.json, `npm ci`).
find_package(CLI11 REQUIRED)

# The fold of messages into what the page draws, and the recording reader (tests link them).
add_library(torquelab_viewer_core STATIC view_state.cpp recording.cpp)
target_include_directories(torquelab_viewer_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR})
target_link_libraries(torquelab_viewer_core PUBLIC torquelab_lcmtypes nlohmann_json::nlohmann_json PkgConfig::LCM)

add_executable(torquelab-viewer main.cpp server.cpp)
target_include_directories(torquelab-viewer PRIVATE ${PROJECT_SOURCE_DIR}/controllers)
target_link_libraries(torquelab-viewer PRIVATE torquelab_viewer_core torquelab_robot CLI11::CLI11 Boost::headers
                      Threads::Threads)
set_target_properties(torquelab-viewer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# Installed beside the other programs; the page and the two npm packages' browser files under
# P/share/torquelab, where install::shipped_file() finds them relative to the executable.
install(TARGETS torquelab-viewer RUNTIME DESTINATION bin)
install(DIRECTORY web DESTINATION share/torquelab/tools/viewer)
set(node_modules ${PROJECT_SOURCE_DIR}/tools/npm/node_modules)  # tools/npm/package.json, scripts/setup: npm ci
if(EXISTS ${node_modules}/three/build/three.module.js AND EXISTS ${node_modules}/urdf-loader/src/URDFLoader.js)
  install(FILES ${node_modules}/three/build/three.module.js ${node_modules}/three/build/three.core.js
          DESTINATION share/torquelab/node_modules/three/build)
  install(FILES ${node_modules}/three/LICENSE ${node_modules}/three/package.json DESTINATION share/torquelab/node_modules/three)
  install(DIRECTORY ${node_modules}/three/examples/jsm/loaders ${node_modules}/three/examples/jsm/controls
          DESTINATION share/torquelab/node_modules/three/examples/jsm)
  install(DIRECTORY ${node_modules}/urdf-loader/src DESTINATION share/torquelab/node_modules/urdf-loader)
  install(FILES ${node_modules}/urdf-loader/README.md ${node_modules}/urdf-loader/package.json
          DESTINATION share/torquelab/node_modules/urdf-loader)
else()
  message(STATUS "torquelab: node_modules/three or urdf-loader missing (run scripts/setup: npm ci): "
                 "the installed torquelab-viewer will say so when it starts")
endif()
