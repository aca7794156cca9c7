// torquelab-viewer: a live 3D view of the arm in the browser, of a running stack (LCM) or of a
// recording (an lcm-logger file). docs/viewer.md says what it shows and how it is built.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "lcmtypes/channels.h"
#include "robots/description/install_paths.h"
#include "robots/description/robot.h"
#include "recording.h"
#include "server.h"
#include "view_state.h"

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace torquelab::viewer {
namespace {

int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// The robot the page draws: robot.yaml and its URDF, as the page needs them.
struct RobotView {
  std::string name, error;  // error: why the robot could not be loaded ("" = fine)
  fs::path urdf;
  json description;
  int version = 0;
};

void load_robot_view(RobotView& r, const std::string& spec) {
  r.name = spec;
  r.error.clear();
  r.description = nullptr;
  ++r.version;
  // A path to a robot.yaml, or a robot's name (robots/NAME/robot.yaml).
  fs::path yaml = spec;
  if (yaml.extension() != ".yaml") yaml = fs::path("robots") / spec / "robot.yaml";
  const fs::path found = install::data_file(yaml);
  try {
    const RobotDescription d = load_robot(found);
    const RobotConfig& c = d.config;
    json joints = json::array(), locked = json::object();
    for (const auto& j : c.joints) joints.push_back(j.name);
    for (const auto& [n, v] : c.locked_joints) locked[n] = v;
    r.urdf = c.urdf_file;
    r.description = {{"name", c.name},
                     {"urdf", "/robot.urdf?v=" + std::to_string(r.version)},
                     {"joints", joints},
                     {"locked_joints", locked},
                     {"base_frame", c.base_frame},
                     {"tip_frame", c.tip_frame},
                     {"sensor_frame", c.sensor_frame},
                     {"tool_frame", c.tool_frame},
                     {"gravity", c.gravity},
                     {"tip_radius", c.sim.tip_radius},
                     {"table", {{"enabled", c.sim.table.enabled}, {"height", c.sim.table.height}}},
                     {"version", r.version}};
  } catch (const std::exception& e) {
    r.error = "robot '" + spec + "': " + e.what() + install::searched(yaml);
  }
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The live source: LCM on its own thread, folded under a mutex; the display tick takes a frame.
class Live {
 public:
  Live(const std::string& url, const std::string& prefix) : lcm_(url) {
    if (!lcm_.good())
      throw std::runtime_error("LCM '" + (url.empty() ? std::string("(default)") : url) +
                               "': cannot open it (no multicast route? see docs/viewer.md)");
    state_.prefix = prefix;
    for (const auto& c : {channels::joint_state(prefix), channels::ft(prefix), channels::hal_status(prefix),
                          channels::supervisor_status(prefix), channels::setpoint(prefix)})
      lcm_.subscribe(c, &Live::on_message, this);
    thread_ = std::thread([this] {
      while (!stop_) lcm_.handleTimeout(100);
    });
  }
  ~Live() {
    stop_ = true;
    thread_.join();
  }
  json frame(int64_t stale_us) {
    std::lock_guard<std::mutex> lock(mutex_);
    return to_frame(state_, wall_us(), stale_us);
  }
  std::string robot() {
    std::lock_guard<std::mutex> lock(mutex_);
    return state_.hal ? state_.hal->robot : "";
  }
  int64_t joint_states() {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = state_.received.find(channels::joint_state(state_.prefix));
    return it == state_.received.end() ? 0 : it->second;
  }

 private:
  void on_message(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    const int64_t now = wall_us();
    std::lock_guard<std::mutex> lock(mutex_);
    fold(state_, channel, rb->data, rb->data_size, now);
  }
  lcm::LCM lcm_;
  std::mutex mutex_;
  ViewState state_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// The replay source: a recording and the one play head every browser shares.
struct Replay {
  explicit Replay(const fs::path& file, const std::string& prefix) : rec(file, prefix) {}
  Recording rec;
  double t = 0, speed = 1;
  bool playing = true;
  Clock::time_point last = Clock::now();

  void advance() {
    const auto now = Clock::now();
    if (playing) {
      t += std::chrono::duration<double>(now - last).count() * speed;
      if (t >= rec.duration_s()) t = rec.duration_s(), playing = false;
    }
    last = now;
  }
  void command(const std::string& text) {
    const json c = json::parse(text, nullptr, false);
    if (!c.is_object() || !c.contains("cmd") || !c["cmd"].is_string()) return;
    const std::string cmd = c["cmd"];
    const auto num = [&](const char* k, double dflt) {
      return c.contains(k) && c[k].is_number() ? c[k].get<double>() : dflt;
    };
    if (cmd == "play") {
      if (t >= rec.duration_s()) t = 0;
      playing = true;
    } else if (cmd == "pause") {
      playing = false;
    } else if (cmd == "speed") {
      speed = std::clamp(num("value", 1), 0.01, 100.0);
    } else if (cmd == "seek") {
      t = std::clamp(num("t", t), 0.0, rec.duration_s());
      if (c.contains("pause") && c["pause"].is_boolean() && c["pause"].get<bool>()) playing = false;
    }
    last = Clock::now();
  }
  json timeline() const {
    json phases = json::array();
    for (const auto& p : rec.phases()) phases.push_back({{"t0", p.t0}, {"t1", p.t1}, {"controller", p.controller}});
    return {{"type", "timeline"}, {"duration", rec.duration_s()}, {"phases", phases}};
  }
};

}  // namespace
}  // namespace torquelab::viewer

int main(int argc, char** argv) {
  using namespace torquelab::viewer;
  namespace install = torquelab::install;
  CLI::App app{
      "torquelab-viewer: the arm in 3D in a browser, live from a running stack or from a recording (RUN.lcmlog).\n"
      "Open the address it prints. docs/viewer.md says what the page shows and what --bind exposes."};
  std::string url, prefix = "ARM", bind = "127.0.0.1", robot, log;
  int port = 8080;
  double rate = 30, stale_s = 1.0;
  int max_clients = 16;
  app.add_option("--lcm-url", url, "LCM URL (default: LCM_DEFAULT_URL, else LCM's own default)");
  app.add_option("--prefix", prefix, "channel prefix of the arm (ARM_JOINT_STATE, ...)")->capture_default_str();
  app.add_option("--port", port, "HTTP port (0: any free port, printed)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", bind,
                 "address to listen on; 127.0.0.1 = this machine only, 0.0.0.0 = every network "
                 "(anyone who reaches it sees the arm and steers the replay: docs/viewer.md)")
      ->capture_default_str();
  app.add_option("--robot", robot,
                 "robot name or robot.yaml (default: the robot the HAL status or the recording names)");
  app.add_option("--rate", rate, "frames per second sent to each browser (decimated from the 1 kHz input)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 120.0));
  app.add_option("--stale", stale_s, "s without a joint state before the page says no state arrives")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 60.0));
  app.add_option("--max-clients", max_clients, "WebSockets open at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("recording", log, "an lcm-logger recording (RUN.lcmlog) to replay instead of the live stack");
  CLI11_PARSE(app, argc, argv);

  // The page and the npm packages: the installed copy, or the source tree's (scripts/setup: npm ci).
  const fs::path web = install::shipped_file("tools/viewer/web");
  // Installed: share/torquelab/node_modules; in a build tree: the source tree's tools/npm.
  auto npm_package = [](const std::string& name) {
    std::error_code ec;
    const fs::path installed = install::shipped_file("node_modules/" + name);
    return fs::is_directory(installed, ec) ? installed : install::shipped_file("tools/npm/node_modules/" + name);
  };
  const fs::path three = npm_package("three");
  const fs::path urdf_loader = npm_package("urdf-loader");
  for (const auto& [p, what] : {std::pair{web / "index.html", "the page"},
                                std::pair{three / "build/three.module.js", "three.js (npm package three)"},
                                std::pair{urdf_loader / "src/URDFLoader.js", "urdf-loader (npm package)"}})
    if (!fs::exists(p)) {
      std::fprintf(stderr, "torquelab-viewer: %s not found at %s (run scripts/setup, which runs `npm ci`)\n", what,
                   p.c_str());
      return 2;
    }

  std::optional<Replay> replay;
  std::unique_ptr<Live> live;
  try {
    if (!log.empty()) {
      replay.emplace(log, prefix);
    } else {
      live = std::make_unique<Live>(url, prefix);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-viewer: %s\n", e.what());
    return 2;
  }

  RobotView rv;
  auto choose_robot = [&](const std::string& name) {
    if (name.empty() || name == rv.name) return;
    load_robot_view(rv, name);
    if (!rv.error.empty()) std::fprintf(stderr, "torquelab-viewer: %s\n", rv.error.c_str());
  };
  if (!robot.empty()) {
    choose_robot(robot);
    if (!rv.error.empty()) return 2;
  } else if (replay) {
    choose_robot(replay->rec.robot());
  }

  boost::asio::io_context io{1};
  std::optional<Server> server;
  std::string last_frame = "{}";
  auto robot_msg = [&] { return json{{"type", "robot"}, {"robot", rv.description}, {"error", rv.error}}.dump(); };
  try {
    ServerOptions opt;
    opt.bind = bind;
    opt.port = static_cast<unsigned short>(port);
    opt.max_clients = max_clients;
    opt.roots = {{"/", web}, {"/vendor/three/", three}, {"/vendor/urdf-loader/", urdf_loader}};
    server.emplace(
        io, opt,
        [&](const std::string& target, std::string& type, std::string& body) {
          const std::string path = target.substr(0, target.find('?'));
          if (path == "/robot.json") {
            type = "application/json";
            body = robot_msg();
            return true;
          }
          if (path == "/robot.urdf" && !rv.urdf.empty()) {
            type = "application/xml";
            body = read_file(rv.urdf);
            return true;
          }
          if (path == "/frame.json") {
            type = "application/json";
            body = last_frame;
            return true;
          }
          return false;
        },
        [&](const std::string& text) {
          if (replay) replay->command(text);
        },
        [&] {
          std::vector<std::string> g{robot_msg()};
          if (replay) g.push_back(replay->timeline().dump());
          return g;
        });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "torquelab-viewer: %s\n", e.what());
    return 2;
  }

  const std::string host = bind == "0.0.0.0" ? "127.0.0.1" : bind;
  std::printf("torquelab-viewer: %s on http://%s:%u/  (%s, prefix %s)\n", replay ? "replay" : "live", host.c_str(),
              server->port(), replay ? log.c_str() : (url.empty() ? "LCM default URL" : url.c_str()), prefix.c_str());
  if (bind != "127.0.0.1" && bind != "::1" && bind != "localhost")
    std::printf(
        "torquelab-viewer: listening on %s: every machine that reaches this address sees the arm's state "
        "(and steers the replay); there is no login\n",
        bind.c_str());
  std::fflush(stdout);

  // The display tick: one frame for everyone, decimated from whatever rate the input has.
  boost::asio::steady_timer timer(io);
  const auto period = std::chrono::microseconds(static_cast<int64_t>(1e6 / rate));
  const int64_t stale_us = static_cast<int64_t>(stale_s * 1e6);
  int64_t ticks = 0, last_js = 0;
  double input_hz = 0;
  auto last_rate = Clock::now();
  std::function<void()> tick = [&] {
    json f;
    if (replay) {
      replay->advance();
      f = to_frame(replay->rec.seek(replay->t), replay->rec.now_us(), stale_us);
      f["replay"] = {{"t", replay->t},
                     {"duration", replay->rec.duration_s()},
                     {"playing", replay->playing},
                     {"speed", replay->speed}};
      f["mode"] = "replay";
    } else {
      f = live->frame(stale_us);
      f["mode"] = "live";
      if (robot.empty()) {
        const std::string r = live->robot();
        if (!r.empty() && r != rv.name) {
          choose_robot(r);
          server->broadcast(robot_msg(), false);
        }
      }
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - last_rate).count();
      if (dt >= 1.0) {
        const int64_t js = live->joint_states();
        input_hz = (js - last_js) / dt;
        last_js = js;
        last_rate = now;
      }
    }
    const ServerStats st = server->stats();
    f["robot_version"] = rv.version;
    f["robot_error"] = rv.error;
    f["server"] = {{"clients", st.clients},
                   {"frames_sent", st.frames_sent},
                   {"frames_dropped", st.frames_dropped},
                   {"closed_stuck", st.clients_closed_stuck},
                   {"queued_bytes", st.queued_bytes},
                   {"rate_hz", rate},
                   {"input_hz", input_hz},
                   {"tick", ++ticks}};
    last_frame = f.dump();
    server->broadcast(last_frame);
    timer.expires_at(timer.expiry() + period);
    timer.async_wait([&](boost::system::error_code ec) {
      if (!ec) tick();
    });
  };
  timer.expires_after(std::chrono::milliseconds(0));
  timer.async_wait([&](boost::system::error_code ec) {
    if (!ec) tick();
  });

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](boost::system::error_code, int) { io.stop(); });
  ::signal(SIGPIPE, SIG_IGN);
  io.run();
  return 0;
}
