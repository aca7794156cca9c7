cmake_minimum_required(VERSION 3.22)
project(torquelab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra)
# Plugins are unloaded and reloaded (hot reload): no STB_GNU_UNIQUE symbols anywhere in our
# code, or dlclose becomes a no-op for every plugin that links a project library (DESIGN §5).
add_compile_options(-fno-gnu-unique)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(TorquelabDeps)

enable_testing()

add_subdirectory(lcmtypes)
add_subdirectory(controllers)
add_subdirectory(sim)
add_subdirectory(hal)
add_subdirectory(plugins)
add_subdirectory(tools)
add_subdirectory(bench)
add_subdirectory(tests)
