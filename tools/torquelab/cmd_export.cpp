// `torquelab export RUN.lcmlog --format csv|hdf5 [--out DIR]`: a recording as one table per
// channel with named columns in SI units, plus the run's metadata, for pandas, MATLAB, Excel.
//
//   csv:  DIR/RUN/<CHANNEL>.csv + DIR/RUN/metadata.json
//   hdf5: DIR/RUN.h5
// DIR defaults to the recording's folder. The tables: export_tables.h; the file layouts:
// export_writers.h. One more table, `smoothness`, holds the torque smoothness per phase as
// `torquelab summarize` prints it (torquelab/smoothness.h); it needs the robot (its torque-rate
// limit, its tool for the contact force): --robot, else the run's metadata, else the shipped
// robot the HAL status names. Metadata the recording does not carry (experiment file, git describe: only
// `torquelab experiment` records them, in RUN.run.json beside the log) reads "not recorded (why)".
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "robots/description/install_paths.h"
#include "robots/description/robot.h"
#include "torquelab/args.h"
#include "torquelab/commands.h"
#include "torquelab/export_tables.h"
#include "torquelab/export_writers.h"
#include "torquelab/summary.h"

namespace torquelab::cli {

namespace {

Column real(const char* name, const char* unit, const char* description, std::vector<double> v) {
  Column c;
  c.name = name, c.unit = unit, c.description = description;
  c.real = std::move(v);
  return c;
}

Column integer(const char* name, const char* description, std::vector<int64_t> v) {
  Column c;
  c.name = name, c.description = description, c.kind = Column::Kind::Integer;
  c.integer = std::move(v);
  return c;
}

/// The `smoothness` table: one row per phase (torquelab/smoothness.h); t relative to the
/// recording's first joint state, as in every other table.
Table smoothness_table(const RunSummary& s) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  const double t0 = s.samples.front().t;
  Table t;
  t.channel = "smoothness";
  t.type = "torquelab summarize (not a channel)";
  Column phase;
  phase.name = "controller", phase.description = "the controller in charge (or being blended in)";
  phase.kind = Column::Kind::Text;
  std::vector<double> start, end, p99, above, limited, blend, impact_max, hf;
  std::vector<int64_t> cycles, cut, impact;
  for (const SmoothnessPhase& p : s.smoothness) {
    phase.text.push_back(p.controller);
    const bool any = p.cycles + p.impact_cycles > 0;  // a phase with no command has no time
    start.push_back(any ? p.t0 - t0 : nan);
    end.push_back(any ? p.t1 - t0 : nan);
    cycles.push_back(p.cycles);
    p99.push_back(p.p99);
    above.push_back(p.above_share());
    limited.push_back(p.limited_share());
    cut.push_back(p.cut);
    blend.push_back(p.blend_max >= 0 ? p.blend_max : nan);
    impact.push_back(p.impact_cycles);
    impact_max.push_back(p.impact_cycles ? p.impact_max : nan);
    hf.push_back(p.hf_rms >= 0 ? p.hf_rms : nan);
  }
  t.rows = phase.text.size();
  t.columns.push_back(std::move(phase));
  t.columns.push_back(real("t", "s", "the phase's first command (HAL time of the state it answers)", start));
  t.columns.push_back(real("t_end", "s", "its last command", end));
  t.columns.push_back(integer("cycles", "steps counted: consecutive commands, the impact windows left out", cycles));
  t.columns.push_back(real("p99_dtau", "N·m", "99th percentile (nearest rank) of the largest joint's |Δτ| per cycle", p99));
  t.columns.push_back(real("above_share", "", "share of the cycles with |Δτ| > 0.5 N·m", above));
  t.columns.push_back(real("rate_limited_share", "", "share of the cycles whose step is the torque-rate limit's", limited));
  t.columns.push_back(integer("sup_rate_limited", "the supervisor's own count of rate-limited cycles in the phase", cut));
  t.columns.push_back(real("blend_max", "N·m", "the largest |Δτ| while a cross-fade into the phase ran (NaN: none)", blend));
  t.columns.push_back(integer("impact_cycles", "cycles within 50 ms after a contact began (left out above)", impact));
  t.columns.push_back(real("impact_max", "N·m", "the largest |Δτ| in them (NaN: none)", impact_max));
  t.columns.push_back(real("hf_rms", "N·m",
                           "RMS of the commanded torque above 100 Hz, of the joint with the most (Welch, 256-cycle "
                           "Hann segments; NaN: no 256 consecutive commands)",
                           hf));
  return t;
}

/// The robot for the smoothness table, or "" with the reason in `why`.
std::string robot_for(const Options& opt, const nlohmann::json& run_info, const nlohmann::ordered_json& md,
                      std::string& why) {
  std::error_code ec;
  if (auto r = opt.get("robot")) return *r;
  if (run_info.is_object() && run_info.contains("robot_file_absolute") && run_info["robot_file_absolute"].is_string()) {
    const std::string f = run_info["robot_file_absolute"].get<std::string>();
    if (std::filesystem::is_regular_file(f, ec)) return f;
  }
  if (md.contains("robot") && md["robot"].is_string()) {
    const std::string name = md["robot"].get<std::string>();
    const auto f = install::data_file("robots/" + name + "/robot.yaml");
    if (name.find('/') == std::string::npos && std::filesystem::is_regular_file(f, ec)) return f.string();
    why = "robot '" + name + "' is no shipped robot and the run's metadata names no robot file: pass --robot";
    return "";
  }
  why = "the recording names no robot: pass --robot";
  return "";
}

/// The prefix of the recording's first joint-state channel (<P>_JOINT_STATE), or "".
std::string prefix_of(const LcmLog& log) {
  const std::string suffix = "_JOINT_STATE";
  for (const auto& ev : log.events)
    if (ev.channel.size() > suffix.size() && ev.channel.compare(ev.channel.size() - suffix.size(), suffix.size(), suffix) == 0)
      return ev.channel.substr(0, ev.channel.size() - suffix.size());
  return "";
}

}  // namespace

int cmd_export(const Args& args) {
  namespace fs = std::filesystem;
  const Options opt("export", args);
  if (opt.positional().size() != 1) throw UsageError{"expected one recording RUN.lcmlog"};
  const std::string file = opt.positional()[0];
  const std::string format = opt.require("format");
  if (format != "csv" && format != "hdf5") throw UsageError{"--format: '" + format + "' (expected csv or hdf5)"};
  if (format == "hdf5" && !have_hdf5())
    throw UsageError{
        "--format hdf5: this build has no HDF5 (install libhdf5-dev, e.g. scripts/setup, and configure "
        "the build again); --format csv works without it"};
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw UsageError{"'" + file + "': no such file (expected an lcm-logger recording)"};

  LcmLog log;
  try {
    log = read_lcm_log(file);
  } catch (const LcmLogError& e) {
    throw UsageError{e.what()};
  }
  const fs::path stem = fs::path(file).stem();
  const fs::path sidecar = fs::path(file).replace_extension(".run.json");
  nlohmann::json run_info;  // null: none
  if (fs::exists(sidecar, ec)) {
    std::ifstream in(sidecar);
    run_info = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (run_info.is_discarded() || !run_info.is_object())
      throw UsageError{"'" + sidecar.string() +
                       "' (the run's metadata beside the recording) is not a JSON object: "
                       "repair it, or move it away to export without it"};
  }
  Export e;
  try {
    e = build_export(log, run_info);
  } catch (const LcmLogError& err) {
    throw UsageError{err.what()};
  }
  for (const std::string& p : log.problems) std::fprintf(stderr, "torquelab export: %s: %s\n", file.c_str(), p.c_str());
  for (const Table& t : e.tables) {
    if (t.malformed)
      std::fprintf(stderr, "torquelab export: %s: %lld messages did not decode as %s (skipped): %s\n",
                   t.channel.c_str(), static_cast<long long>(t.malformed), t.type.c_str(), t.malformed_note.c_str());
    if (t.skipped) std::fprintf(stderr, "torquelab export: %s: %s\n", t.channel.c_str(), t.note.c_str());
  }
  if (e.metadata.contains("channels_not_exported"))
    for (const auto& [name, count] : e.metadata["channels_not_exported"].items())
      std::fprintf(stderr, "torquelab export: channel %s (%lld events) is no torquelab channel: not exported\n",
                   name.c_str(), static_cast<long long>(count.get<int64_t>()));

  {
    std::string why;
    const std::string robot_file = robot_for(opt, run_info, e.metadata, why);
    const std::string prefix = prefix_of(log);
    if (!robot_file.empty() && !prefix.empty()) {
      try {
        const RobotDescription robot = load_robot(robot_file);
        e.tables.push_back(smoothness_table(summarize_recording(file, robot, prefix)));
        e.metadata["smoothness"] = {{"robot_file", robot_file}, {"prefix", prefix}};
      } catch (const UsageError& err) {  // e.g. no joint state of this build's type
        why = err.message;
      } catch (const std::exception& err) {  // a robot file that does not load
        why = err.what();
      }
    } else if (why.empty()) {
      why = "no joint states in the recording";
    }
    if (!why.empty()) {
      e.metadata["smoothness"] = "not computed (" + why + ")";
      std::fprintf(stderr, "torquelab export: no smoothness table: %s\n", why.c_str());
    }
  }

  const fs::path out = opt.get("out") ? fs::path(*opt.get("out")) : fs::path(file).parent_path();
  const auto& md = e.metadata;
  std::printf("%s: %zu events over %.1f s (wall clock), %.1f s of HAL time; robot %s, backend %s\n", file.c_str(),
              log.events.size(), md.value("duration_s", 0.0), md.value("hal_time_s", 0.0), md["robot"].dump().c_str(),
              md["backend"].dump().c_str());
  if (format == "csv") {
    std::printf("%s", write_csv(e, (out / stem).string()).c_str());
  } else {
    fs::create_directories(out.empty() ? fs::path(".") : out, ec);
    if (ec) throw UsageError{"--out: cannot create '" + out.string() + "': " + ec.message()};
    const std::string h5 = (out / stem).string() + ".h5";
    write_hdf5(e, h5);
    for (const Table& t : e.tables)
      std::printf("  /%s  (%zu rows, %zu columns)\n", t.channel.c_str(), t.rows, t.columns.size());
    std::printf("%s\n", h5.c_str());
  }
  for (const char* key : {"experiment_file", "git_describe"})
    if (md[key].is_string() && md[key].get<std::string>().rfind("not recorded", 0) == 0)
      std::printf("metadata %s: %s\n", key, md[key].get<std::string>().c_str());
  return 0;
}

}  // namespace torquelab::cli
