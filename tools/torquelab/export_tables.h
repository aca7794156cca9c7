// `torquelab export`: a recording turned into one table per channel, with named columns in SI
// units, and the run's metadata. No file is written here (export_writers.h does that); the
// tables are plain columns any writer (CSV, HDF5) can lay out.
//
// Tables (one per recorded channel <P>_<NAME> of a torquelab type, named after the channel;
// n = joints, from the first joint state). Every table has
//   t         s    HAL time (joint_state_t.utime) relative to the recording's first joint state:
//                  JOINT_STATE, FT: the message's own utime; JOINT_COMMAND: the time of the
//                  joint state it answers (state_seq; NaN if that state is not in the recording);
//                  every other channel: the time of the last joint state logged before it (NaN
//                  before the first one)
//   log_time  s    lcm-logger's receive time, relative to the recording's first event
// and then, per channel:
//   JOINT_STATE       utime seq q1..qn qd1..qdn tau_measured1..n tau_applied1..n hal_state hal_state_name
//   FT                utime seq fx fy fz tx ty tz status status_name   (frame: in the metadata)
//   JOINT_COMMAND     utime state_seq lease tau_cmd1..n
//   SETPOINT          utime request_id kind kind_name duration num_values value1..valueK force_mask
//                     (K = the most values of any set-point; the unused ones NaN; units by kind)
//   SUPERVISOR_STATUS utime commanding active blending_to blend_progress fallback_reason state_stale …
//                     (every scalar field; the plugin list goes to the metadata)
//   HAL_STATUS        utime state state_name state_reason … drive_state1..n drive_fault1..n …
//   SUPERVISOR_REQUEST, HAL_REQUEST: every field, kind_name
// Field names are the .lcm field names; µs fields are converted to s and lose their `_us`.
// Integers (and booleans, 0/1) stay integers; strings stay strings.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "torquelab/lcm_log.h"

namespace torquelab::cli {

struct Column {
  enum class Kind { Real, Integer, Text };
  std::string name, unit, description;  // unit "" = dimensionless or not a quantity
  Kind kind = Kind::Real;
  std::vector<double> real;
  std::vector<int64_t> integer;
  std::vector<std::string> text;
  size_t size() const {
    return kind == Kind::Real ? real.size() : kind == Kind::Integer ? integer.size() : text.size();
  }
};

struct Table {
  std::string channel;  // e.g. ARM_JOINT_STATE
  std::string type;     // e.g. torquelab.joint_state_t
  std::vector<Column> columns;
  size_t rows = 0;
  int64_t malformed = 0;       // messages that did not decode as `type`
  std::string malformed_note;  // why (the last such message's reason)
  int64_t skipped = 0;         // decoded, but with another joint count than the table's (see `note`)
  std::string note;
};

struct Export {
  std::vector<Table> tables;  // in the order of the channel kinds above
  nlohmann::ordered_json metadata;
};

/// Builds the tables and metadata of `log`. `run_info` is the run's sidecar (RUN.run.json,
/// written by `torquelab experiment`), or null when there is none. Throws LcmLogError when the
/// recording holds no message of a torquelab channel.
Export build_export(const LcmLog& log, const nlohmann::json& run_info);

}  // namespace torquelab::cli
