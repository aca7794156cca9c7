// `torquelab export RUN.lcmlog --format csv|hdf5 [--out DIR]`: a recording as one table per
// channel with named columns in SI units, plus the run's metadata, for pandas, MATLAB, Excel.
//
//   csv:  DIR/RUN/<CHANNEL>.csv + DIR/RUN/metadata.json
//   hdf5: DIR/RUN.h5
// DIR defaults to the recording's folder. The tables: export_tables.h; the file layouts:
// export_writers.h. Metadata the recording does not carry (experiment file, git describe: only
// `torquelab experiment` records them, in RUN.run.json beside the log) reads "not recorded (why)".
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "torquelab/args.h"
#include "torquelab/commands.h"
#include "torquelab/export_tables.h"
#include "torquelab/export_writers.h"

namespace torquelab::cli {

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
