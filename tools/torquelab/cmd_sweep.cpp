// `torquelab sweep FILE.yaml --param CONTROLLER.NAME=V1,V2,... [--param ...] [--seeds N] [--jobs N]
// [--out DIR] [--plan | --collect]`: a parameter study. Every combination of the values (the
// cartesian product, the first --param varying slowest; with --seeds N each combination N times,
// seeds 1..N innermost) is one run K = 1..R of
//
//   torquelab experiment FILE --mode lockstep --backend sim --no-rt --in-process
//                        --runs DIR/run-K --plots DIR/run-K/plots --no-plots --param C.N=V ... [--seed S]
//
// in one process each (with --processes: on the stack's own processes, --lcm-url
// udpm://239.255.76.67:P?ttl=0 with P = --port-base + K − 1 in place of --in-process: its own LCM
// port, so runs side by side never hear each other
// (udpm with ttl=0: the traffic stays on this host). Lockstep makes a run a pure function of its
// file, its parameters and its seed. Up to --jobs run at once; each finished run prints one line
// (K/R, parameters, wall time, result). Then DIR/sweep.csv: one row per run — its result (done, or
// the reason it stopped), the parameters, the seed, wall and arm seconds, and the figures of
// `torquelab summarize` per phase (RUN.summary.json of each run) — and DIR/sweep_goal_error.png,
// the goal error of each phase against the first parameter, drawn by tools/plot_csv.py.
//
// Names are checked before anything runs, against the controllers the supervisor would load (the
// plugin folder's libraries and the built-in hold): an unknown controller or parameter stops the
// sweep with what exists. Values are the supervisor's to check, as with `torquelab param`: one out
// of its bounds fails that run (its row names the refusal) and the others go on.
//
// --plan writes DIR/plan.txt (one shell command per run, exactly what the sweep would run) and runs
// nothing; --collect makes the table from the run-K folders such a plan filled.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "controllers/plugin_loader.h"
#include "controllers/supervisor/hold.h"
#include "model/model.h"
#include "model/tool_load.h"
#include "robots/description/install_paths.h"
#include "torquelab/args.h"
#include "torquelab/commands.h"
#include "torquelab/experiment_file.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// The parameters each controller declares, as the supervisor would load them.
std::map<std::string, std::vector<ParamSpec>> declared_params(const RobotDescription& robot,
                                                              const fs::path& plugin_dir) {
  std::map<std::string, std::vector<ParamSpec>> out;
  out["hold"] = supervisor::HoldController().info().params;
  Model model(robot);
  ControllerContext ctx{robot, model};
  ctx.num_joints = model.num_joints();
  ctx.task_dim = model.task_dim();
  ctx.has_ft_sensor = robot.config.has_ft_sensor();
  if (ctx.has_ft_sensor) ctx.tip_to_sensor = ToolLoad::from_robot(robot).tip_to_sensor;
  std::string tmp = (fs::temp_directory_path() / "torquelab-sweep-XXXXXX").string();
  if (!::mkdtemp(tmp.data())) throw std::runtime_error("cannot create a temporary folder in " + tmp);
  PluginLoader loader(tmp);
  std::error_code ec;
  if (!fs::is_directory(plugin_dir, ec)) throw UsageError{"--plugins: '" + plugin_dir.string() + "' is no folder"};
  for (const fs::path& f : plugin_libraries(plugin_dir)) {
    try {
      LoadedController lc = loader.load(f, ctx);
      out[lc.info.name] = lc.info.params;
    } catch (const ConfigureRefused& e) {  // not on this robot: the supervisor lists it unavailable
      out[e.info.name] = e.info.params;
    } catch (const std::exception&) {  // not a controller the supervisor would load
    }
  }
  fs::remove_all(tmp, ec);
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

/// `text` quoted for a POSIX shell when it needs it.
std::string shell_quote(const std::string& text) {
  if (!text.empty() &&
      text.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-+=.,/:@%") ==
          std::string::npos)
    return text;
  std::string q = "'";
  for (char c : text) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string q = "\"";
  for (char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return q + "\"";
}

unsigned whole(const std::string& option, const std::string& text, unsigned lo, unsigned hi) {
  const double v = parse_number(text, option);
  if (v < lo || v > hi || v != std::floor(v))
    throw UsageError{"--" + option + ": '" + text + "' (expected a whole number " + std::to_string(lo) + ".." +
                     std::to_string(hi) + ")"};
  return static_cast<unsigned>(v);
}

struct Run {
  int k = 0;                      // 1-based
  std::vector<double> values;     // one per --param
  int seed = 0;                   // 0: the robot file's
  std::vector<std::string> argv;  // the experiment's command line
  std::string dir;                // DIR/run-K
  double wall_s = -1;             // measured here; < 0: not run by this sweep
  int exit_code = -1;
  std::string shown(const std::vector<ParamValues>& params) const {
    std::string s;
    for (size_t i = 0; i < params.size(); ++i) {
      if (i) s += " ";
      s += params[i].key();
      s += "=";
      s += format_number(values[i]);
    }
    if (seed) s += " seed " + std::to_string(seed);
    return s;
  }
};

/// The run's RUN.summary.json (the experiment writes it), or null.
nlohmann::json read_summary(const Run& r) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(r.dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 13 && name.compare(name.size() - 13, 13, ".summary.json") == 0) {
      std::ifstream in(e.path());
      try {
        return nlohmann::json::parse(in);
      } catch (const nlohmann::json::exception&) {
        return nullptr;
      }
    }
  }
  return nullptr;
}

/// done / the reason it stopped, from the summary (or what is known without one).
std::pair<bool, std::string> outcome(const Run& r, const nlohmann::json& s) {
  if (s.is_object() && s.contains("result")) {
    const bool ok = s["result"] == "done";
    return {ok, ok ? std::string() : s.value("reason", std::string("stopped early"))};
  }
  if (r.wall_s < 0 && r.exit_code < 0) return {false, "not run (no " + r.dir + "/*.summary.json)"};
  return {false,
          "no summary (experiment exit code " + std::to_string(r.exit_code) + "; see " + r.dir + "/experiment.log)"};
}

/// The figures of a phase that go into the table, in column order.
const std::vector<std::string>& figure_names() {
  static const std::vector<std::string> names = {"goal_error_mm", "max_dtau_Nm",        "switch_dtau_Nm",
                                                 "fz_mean_N",     "force_error_N",      "p99_dtau_Nm",
                                                 "above_share",   "rate_limited_share", "blend_max_Nm"};
  return names;
}

/// A controller's name as part of a column name: "(not commanding)" → "not_commanding".
std::string column_name(const std::string& controller) {
  std::string s;
  for (char c : controller)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_')
      s += c;
    else if (!s.empty() && s.back() != '_')
      s += '_';
  while (!s.empty() && s.back() == '_') s.pop_back();
  return s.empty() ? "phase" : s;
}

std::string number_text(const nlohmann::json& v) {
  if (!v.is_number()) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
  return buf;
}

void write_table(const std::string& dir, const std::vector<Run>& runs, const std::vector<ParamValues>& params,
                 bool seeds) {
  // Columns: the phases' figures, named p<i>_<controller>_<figure>, in order of first appearance; a
  // column only when some run has a value in it.
  std::vector<std::string> columns;
  std::set<std::string> have;
  std::vector<std::map<std::string, std::string>> rows;
  int done = 0;
  double arm = 0, wall = 0;
  for (const Run& r : runs) {
    const nlohmann::json s = read_summary(r);
    const auto [ok, reason] = outcome(r, s);
    std::map<std::string, std::string> row;
    row["result"] = ok ? "done" : "failed";
    row["reason"] = reason;
    row["wall_s"] = r.wall_s >= 0 ? number_text(r.wall_s) : "";
    if (s.is_object() && s.contains("duration_s")) {
      row["arm_s"] = number_text(s["duration_s"]);
      arm += s["duration_s"].get<double>();
    }
    if (s.is_object() && s.contains("states_lost")) row["states_lost"] = number_text(s["states_lost"]);
    if (r.wall_s >= 0) wall += r.wall_s;
    done += ok;
    if (s.is_object() && s.contains("phases"))
      for (size_t i = 0; i < s["phases"].size(); ++i) {
        const nlohmann::json& p = s["phases"][i];
        for (const std::string& f : figure_names()) {
          const std::string col =
              "p" + std::to_string(i + 1) + "_" + column_name(p.value("controller", std::string("?"))) + "_" + f;
          const std::string v = p.contains(f) ? number_text(p[f]) : "";
          if (v.empty()) continue;
          if (have.insert(col).second) columns.push_back(col);
          row[col] = v;
        }
      }
    rows.push_back(row);
  }
  // Keep the phases in order: p1 before p2 … (first appearance per phase, figures in figure order).
  std::stable_sort(columns.begin(), columns.end(), [](const std::string& a, const std::string& b) {
    return std::stoi(a.substr(1)) < std::stoi(b.substr(1));
  });
  const std::string csv = dir + "/sweep.csv";
  std::ofstream f(csv);
  f << "run,result,reason";
  for (const ParamValues& p : params) f << "," << p.key();
  if (seeds) f << ",seed";
  f << ",wall_s,arm_s,states_lost";
  for (const std::string& c : columns) f << "," << c;
  f << "\n";
  for (size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    std::map<std::string, std::string>& row = rows[i];
    f << r.k << "," << row["result"] << "," << csv_field(row["reason"]);
    for (double v : r.values) f << "," << format_number(v);
    if (seeds) f << "," << r.seed;
    f << "," << row["wall_s"] << "," << row["arm_s"] << "," << row["states_lost"];
    for (const std::string& c : columns) f << "," << row[c];
    f << "\n";
  }
  f.close();
  std::printf("table: %s (%zu runs: %d done, %zu failed)\n", csv.c_str(), runs.size(), done, runs.size() - done);
  if (wall > 0) std::printf("arm time %.1f s in %.1f s of run wall time (the runs' own, summed)\n", arm, wall);

  // The plot: each phase's goal error against the first parameter (against the run number when the
  // sweep has more than one parameter or seed), over the runs that have every series.
  std::vector<std::string> series;
  for (const std::string& c : columns)
    if (c.size() > 14 && c.compare(c.size() - 14, 14, "_goal_error_mm") == 0) series.push_back(c);
  const bool by_param = params.size() == 1 && !seeds;
  std::vector<std::pair<double, std::vector<std::string>>> points;
  for (size_t i = 0; i < runs.size(); ++i) {
    std::vector<std::string> ys;
    for (const std::string& c : series)
      if (!rows[i][c].empty()) ys.push_back(rows[i][c]);
    if (rows[i]["result"] == "done" && ys.size() == series.size())
      points.push_back({by_param ? runs[i].values[0] : runs[i].k, ys});
  }
  if (series.empty() || points.size() < 2) {
    std::printf("plot: none (fewer than two completed runs with goal errors)\n");
    return;
  }
  std::sort(points.begin(), points.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const std::string plot_csv = dir + "/sweep_goal_error.csv";
  std::ofstream p(plot_csv);
  p << (by_param ? params[0].key() : std::string("run"));
  for (const std::string& c : series) p << "," << c.substr(0, c.size() - 14);
  p << "\n";
  for (const auto& [x, ys] : points) {
    p << format_number(x);
    for (const std::string& y : ys) p << "," << y;
    p << "\n";
  }
  p.close();
  const std::string script = install::shipped_file("tools/plot_csv.py").string();
  const std::string cmd = "/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(plot_csv) +
                          " --title 'goal error at the end of each phase' --ylabel mm > /dev/null";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "torquelab sweep: plotting %s failed\n", plot_csv.c_str());
  else
    std::printf("plot: %s/sweep_goal_error.png\n", dir.c_str());
}

volatile std::sig_atomic_t g_stop = 0;
void on_stop(int) { g_stop = 1; }

pid_t start(const Run& r) {
  std::vector<char*> c;
  for (const auto& a : r.argv) c.push_back(const_cast<char*>(a.c_str()));
  c.push_back(nullptr);
  const std::string log = r.dir + "/experiment.log";
  std::fflush(stdout);  // or the child would print what this process had not yet written
  std::fflush(stderr);
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) ::_exit(126);
    ::execv(c[0], c.data());
    std::fprintf(stderr, "torquelab sweep: cannot run %s: %s\n", c[0], std::strerror(errno));
    ::_exit(127);
  }
  return pid;
}

std::string stamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&t));
  return buf;
}

}  // namespace

int cmd_sweep(const Args& args) {
  const Options opt("sweep", args);
  if (opt.positional().size() != 1) throw UsageError{"expected one experiment FILE.yaml"};
  const std::string experiment_file = fs::absolute(install::data_file(opt.positional()[0])).string();
  const Experiment x = load_experiment(experiment_file);

  std::vector<ParamValues> params;
  for (const std::string& text : opt.all("param")) {
    ParamValues p = parse_param_values(text, "param", true);
    for (const ParamValues& q : params)
      if (q.key() == p.key()) throw UsageError{"--param " + p.key() + ": given twice (list its values in one --param)"};
    params.push_back(std::move(p));
  }
  if (params.empty()) throw UsageError{"at least one --param CONTROLLER.NAME=V1,V2,... (what the sweep varies)"};
  const unsigned seeds = opt.get("seeds") ? whole("seeds", *opt.get("seeds"), 1, 10000) : 0;
  const unsigned jobs = opt.get("jobs") ? whole("jobs", *opt.get("jobs"), 1, 64) : 1;
  const unsigned port_base = opt.get("port-base") ? whole("port-base", *opt.get("port-base"), 1024, 65535) : 7771;
  // Each run in one process (torquelab experiment --in-process) unless --processes: no network, several
  // times faster; --processes runs the stack's own processes, each run on its own LCM port.
  const bool processes = opt.flag("processes");
  if (opt.get("port-base") && !processes)
    throw UsageError{"--port-base: only with --processes (a run in one process uses no LCM port)"};
  if (opt.flag("plan") && opt.flag("collect")) throw UsageError{"--plan and --collect: one of them"};

  // The names, against what the supervisor would load (before anything starts).
  const fs::path plugin_dir = opt.get("plugins") ? fs::path(*opt.get("plugins")) : install::plugin_dir();
  const RobotDescription robot = load_robot(x.robot);
  const auto declared = declared_params(robot, plugin_dir);
  for (const ParamValues& p : params) {
    const auto c = declared.find(p.controller);
    if (c == declared.end()) {
      std::vector<std::string> names;
      for (const auto& [name, specs] : declared) names.push_back(name);
      throw UsageError{"--param " + p.key() + ": no controller '" + p.controller + "' (controllers: " + joined(names) +
                       ")"};
    }
    const ParamSpec* spec = nullptr;
    std::vector<std::string> names;
    for (const ParamSpec& s : c->second) {
      names.push_back(s.name);
      if (s.name == p.name) spec = &s;
    }
    if (!spec)
      throw UsageError{"--param " + p.key() + ": " + p.controller + " has no parameter '" + p.name +
                       "' (parameters: " + joined(names) + ")"};
    for (double v : p.values)
      if (v < spec->min_value || v > spec->max_value)
        std::printf("note: %s=%s is outside its bounds [%s, %s]: the supervisor will refuse it, and that run fails\n",
                    p.key().c_str(), format_number(v).c_str(), format_number(spec->min_value).c_str(),
                    format_number(spec->max_value).c_str());
  }

  // The runs: the cartesian product, the first parameter slowest, seeds innermost.
  size_t combos = 1;
  for (const ParamValues& p : params) combos *= p.values.size();
  const size_t total = combos * std::max(1u, seeds);
  if (total > 100000) throw UsageError{"--param: " + std::to_string(total) + " runs (at most 100000)"};
  if (port_base + total - 1 > 65535)
    throw UsageError{"--port-base: " + std::to_string(port_base) + " + " + std::to_string(total) +
                     " runs passes port 65535 (expected a lower base)"};
  const std::string out = opt.get("out").value_or("sweeps/" + x.name + "-" + stamp());
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw UsageError{"--out: cannot create '" + out + "': " + ec.message()};
  std::error_code self_ec;
  const std::string self = fs::read_symlink("/proc/self/exe", self_ec).string();
  if (self_ec) throw std::runtime_error("cannot find the torquelab executable (/proc/self/exe)");

  std::vector<Run> runs;
  for (size_t c = 0; c < combos; ++c) {
    std::vector<double> values(params.size());
    size_t rest = c;
    for (size_t i = params.size(); i-- > 0;) {
      values[i] = params[i].values[rest % params[i].values.size()];
      rest /= params[i].values.size();
    }
    for (unsigned s = seeds ? 1 : 0; s <= seeds; ++s) {
      Run r;
      r.k = static_cast<int>(runs.size()) + 1;
      r.values = values;
      r.seed = static_cast<int>(s);
      r.dir = out + "/run-" + std::to_string(r.k);
      r.argv = {self, "experiment", experiment_file, "--mode", "lockstep", "--backend", "sim", "--no-rt"};
      if (processes) {
        const std::string url = "udpm://239.255.76.67:" + std::to_string(port_base + r.k - 1) + "?ttl=0";
        r.argv.insert(r.argv.end(), {"--lcm-url", url});
      } else {
        r.argv.push_back("--in-process");
      }
      r.argv.insert(r.argv.end(), {"--runs", r.dir, "--plots", r.dir + "/plots"});
      if (!opt.flag("plots")) r.argv.push_back("--no-plots");
      for (size_t i = 0; i < params.size(); ++i)
        r.argv.insert(r.argv.end(), {"--param", params[i].key() + "=" + format_number(values[i])});
      if (s) r.argv.insert(r.argv.end(), {"--seed", std::to_string(s)});
      if (auto v = opt.get("plugins")) r.argv.insert(r.argv.end(), {"--plugins", fs::absolute(*v).string()});
      runs.push_back(std::move(r));
    }
  }
  const std::string where = processes ? "on the stack's processes, LCM ports " + std::to_string(port_base) + ".." +
                                            std::to_string(port_base + runs.size() - 1)
                                      : std::string("each in one process (--in-process)");
  std::printf("sweep %s: %zu runs (%zu combinations%s), %u at a time, %s, into %s\n", x.name.c_str(), runs.size(),
              combos, seeds ? (" x " + std::to_string(seeds) + " seeds").c_str() : "", jobs, where.c_str(),
              out.c_str());

  if (opt.flag("plan")) {
    const std::string plan = out + "/plan.txt";
    std::ofstream f(plan);
    for (const Run& r : runs) {
      std::string line;
      for (size_t i = 0; i < r.argv.size(); ++i) {
        if (i) line += " ";
        line += shell_quote(r.argv[i]);
      }
      f << line << "\n";
    }
    if (!f) throw UsageError{"--out: cannot write '" + plan + "'"};
    std::printf(
        "plan: %s (%zu lines; nothing was run). Run it, e.g.\n  parallel --jobs %u :::: %s\nthen the "
        "table: the same sweep command with --collect instead of --plan\n",
        plan.c_str(), runs.size(), jobs, plan.c_str());
    return 0;
  }
  if (!opt.flag("collect")) {
    for (const Run& r : runs)
      if (fs::exists(r.dir, ec)) throw UsageError{"--out: '" + r.dir + "' exists already (expected a fresh folder)"};
    struct sigaction sa {};
    sa.sa_handler = on_stop;
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
    const auto t0 = Clock::now();
    std::map<pid_t, std::pair<size_t, Clock::time_point>> running;
    size_t next = 0, finished = 0;
    while ((next < runs.size() && !g_stop) || !running.empty()) {
      while (!g_stop && next < runs.size() && running.size() < jobs) {
        fs::create_directories(runs[next].dir, ec);
        running[start(runs[next])] = {next, Clock::now()};
        ++next;
      }
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, 0);
      if (pid < 0) {
        if (errno == EINTR) continue;
        break;
      }
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      Run& r = runs[it->second.first];
      r.wall_s = std::chrono::duration<double>(Clock::now() - it->second.second).count();
      r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      running.erase(it);
      ++finished;
      const auto [ok, reason] = outcome(r, read_summary(r));
      std::printf("[%zu/%zu] run %d  %s  %.1f s  %s\n", finished, runs.size(), r.k, r.shown(params).c_str(), r.wall_s,
                  ok ? "done" : ("FAILED: " + reason).c_str());
      std::fflush(stdout);
    }
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    double arm = 0;
    for (const Run& r : runs) {
      const nlohmann::json s = read_summary(r);
      if (s.is_object() && s.contains("duration_s")) arm += s["duration_s"].get<double>();
    }
    std::printf("%zu runs in %.1f s wall: %.1f s of arm time, %.2fx real time%s\n", finished, wall, arm,
                wall > 0 ? arm / wall : 0.0,
                g_stop ? " (interrupted: the runs not started are listed as not run)" : "");
  }
  write_table(out, runs, params, seeds > 0);
  for (const Run& r : runs)
    if (!outcome(r, read_summary(r)).first) return 1;
  return 0;
}

}  // namespace torquelab::cli
