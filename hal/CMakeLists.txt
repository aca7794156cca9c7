# hal: the backend-agnostic HAL loop (safety shell, timing, LCM side) and torquelab-hal.
add_library(torquelab_hal STATIC safety.cpp timing.cpp hal_lcm.cpp loop.cpp)
target_include_directories(torquelab_hal PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/controllers)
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
target_link_libraries(torquelab-hal PRIVATE torquelab_hal torquelab_can_master)
if(TORQUELAB_HAL_HAVE_SIM)
  target_link_libraries(torquelab-hal PRIVATE torquelab_sim)
  target_compile_definitions(torquelab-hal PRIVATE TORQUELAB_HAL_HAVE_SIM=1)
endif()
