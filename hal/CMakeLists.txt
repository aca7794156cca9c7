# hal: the backend-agnostic HAL loop (safety shell, timing, LCM side) and torquelab-hal.
add_library(torquelab_hal STATIC safety.cpp timing.cpp hal_lcm.cpp loop.cpp)
target_include_directories(torquelab_hal PUBLIC ${PROJECT_SOURCE_DIR})
# The HAL links the model (controllers/model, private) for g(q): the torque the drives engage
# from, and hold's gravity compensation. The robot description comes from robots/description.
target_link_libraries(torquelab_hal PUBLIC torquelab_lcmtypes torquelab_robot PRIVATE torquelab_model)

# The CAN backend's layers (hal/can/).
add_subdirectory(can)

# The simulated backend lives in sim/ (library torquelab_sim, sim/sim_backend.h).
if(TARGET torquelab_sim AND EXISTS ${PROJECT_SOURCE_DIR}/sim/sim_backend.h)
  set(TORQUELAB_HAL_HAVE_SIM ON CACHE INTERNAL "")
else()
  set(TORQUELAB_HAL_HAVE_SIM OFF CACHE INTERNAL "")
  message(STATUS "hal: sim backend not available yet (no torquelab_sim / sim/sim_backend.h)")
endif()

add_executable(torquelab-hal main.cpp)
set_target_properties(torquelab-hal PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(torquelab-hal PRIVATE torquelab_hal torquelab_can_master torquelab_cli11)
if(TORQUELAB_HAL_HAVE_SIM)
  target_link_libraries(torquelab-hal PRIVATE torquelab_sim)
  target_compile_definitions(torquelab-hal PRIVATE TORQUELAB_HAL_HAVE_SIM=1)
endif()
