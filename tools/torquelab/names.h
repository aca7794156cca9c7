// Names of the HAL's states (hal_status_t::STATE_*), as the CLI prints them and the export
// writes them.
#pragma once

#include "torquelab/hal_status_t.hpp"

namespace torquelab::cli {

/// "disabled", "enabled", "hold", "fault", "estop"; `unknown` for any other value.
inline const char* hal_state_name(int s, const char* unknown = "?") {
  switch (s) {
    case hal_status_t::STATE_DISABLED: return "disabled";
    case hal_status_t::STATE_ENABLED: return "enabled";
    case hal_status_t::STATE_HOLD: return "hold";
    case hal_status_t::STATE_FAULT: return "fault";
    case hal_status_t::STATE_ESTOP: return "estop";
  }
  return unknown;
}

}  // namespace torquelab::cli
