# Third-party dependencies, all from Debian packages (scripts/setup installs them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Simbody REQUIRED)
find_package(urdfdom REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(Java COMPONENTS Development)

# Second implementation of the rigid-body model, used only by tests and benchmarks.
find_path(KDL_INCLUDE_DIR kdl/chaindynparam.hpp)
find_library(KDL_LIBRARY orocos-kdl)
find_library(KDL_PARSER_LIBRARY kdl_parser)
if(KDL_INCLUDE_DIR AND KDL_LIBRARY AND KDL_PARSER_LIBRARY)
  add_library(torquelab_kdl INTERFACE)
  target_include_directories(torquelab_kdl INTERFACE ${KDL_INCLUDE_DIR})
  target_link_libraries(torquelab_kdl INTERFACE ${KDL_PARSER_LIBRARY} ${KDL_LIBRARY} urdfdom::urdfdom_model)
  set(TORQUELAB_HAVE_KDL ON)
else()
  message(FATAL_ERROR "orocos KDL + kdl_parser not found (liborocos-kdl-dev, libkdl-parser-dev): run scripts/setup")
endif()

# Every translation unit that includes a Simbody header must see NDEBUG undefined
# (Debian's Simbody is built with asserts; its class layouts depend on NDEBUG), and is
# compiled as C++17: C++20's reversed operator== candidates make SimTK's index comparisons
# ambiguous. Call this on every target with Simbody-including sources.
function(torquelab_simbody_target target)
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17)
  target_compile_options(${target} PRIVATE -UNDEBUG)
  target_include_directories(${target} SYSTEM PRIVATE ${Simbody_INCLUDE_DIR})
  target_link_libraries(${target} PRIVATE ${Simbody_LIBRARIES})
endfunction()
