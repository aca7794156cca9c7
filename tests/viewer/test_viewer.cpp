// torquelab-viewer end to end: a real headless browser (Debian's chromium, browser_probe.mjs with
// puppeteer-core) on the page of a running lockstep stack and of its recording, bad input on the
// viewer's channels, and the server's bounded queues under 1 kHz input with clients that never
// read or that disconnect.
//
// Independent expectations: the joint states this test receives itself over LCM (live), its own
// reader of the lcm-logger format (replay), the project's model for the tip position (not
// three.js / urdf-loader's), and a screenshot of the same scene without the arm.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "lcmtypes/channels.h"
#include "model/model.h"
#include "robots/description/robot.h"
#include "support/processes.h"
#include "support/sanitized.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/supervisor_status_t.hpp"

namespace torquelab::test {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;
using torquelab::testing::kill_and_reap;
using torquelab::testing::Reaper;
using torquelab::testing::spawn;

const std::string kBin = TORQUELAB_BINARY_DIR;
const std::string kSrc = TORQUELAB_SOURCE_DIR;
const std::string kRobot = kSrc + "/robots/iiwa14/robot.yaml";
int g_port = 7981;  // main() takes the LCM port from argv[1] (tests/viewer/CMakeLists.txt)
std::string url(int offset = 0) { return "udpm://239.255.76.67:" + std::to_string(g_port + offset) + "?ttl=0"; }
fs::path g_dir;  // this run's scratch folder (the recording, the viewer's output)

fs::path cli_exe() {
  for (const char* p : {"/bin/torquelab", "/tools/torquelab"})
    if (fs::exists(kBin + p)) return kBin + p;
  return kBin + "/tools/torquelab";
}
int cli(const std::string& args, std::string* out = nullptr) {
  return torquelab::testing::run_command(cli_exe().string() + " " + args + " --lcm-url '" + url() + "'", out);
}

/// Starts argv with stdout into `log` (spawn() discards it); killed with the test.
pid_t spawn_logged(std::vector<std::string> argv, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  return pid;
}

/// Starts torquelab-viewer on a free port; returns the port it printed (0 if it did not start).
int start_viewer(pid_t& pid, std::vector<std::string> args, const std::string& name) {
  const fs::path log = g_dir / (name + ".out");
  args.insert(args.begin(), {kBin + "/bin/torquelab-viewer", "--port", "0"});
  pid = spawn_logged(args, log);
  const std::regex addr(R"(http://127\.0\.0\.1:(\d+)/)");
  for (int i = 0; i < 200; ++i) {
    std::ifstream f(log);
    std::stringstream s;
    s << f.rdbuf();
    std::smatch m;
    const std::string text = s.str();
    if (std::regex_search(text, m, addr)) return std::stoi(m[1]);
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  return 0;
}

/// Runs the browser probe; its JSON, or a json with "error".
json probe(int http_port, const std::string& extra) {
  std::string out;
  const std::string cmd =
      "node " + kSrc + "/tests/viewer/browser_probe.mjs http://127.0.0.1:" + std::to_string(http_port) + "/ " + extra;
  const int rc = torquelab::testing::run_command("cd " + kSrc + " && " + cmd, &out);
  // Its result is its last line.
  const auto end = out.find_last_not_of('\n');
  const auto nl = end == std::string::npos ? std::string::npos : out.rfind('\n', end);
  const std::string last = end == std::string::npos ? "" : out.substr(nl == std::string::npos ? 0 : nl + 1);
  json j = rc == 0 ? json::parse(last, nullptr, false) : json();
  if (!j.is_object()) j = json{{"error", "probe exit " + std::to_string(rc) + ": " + out}};
  return j;
}

struct Listener {
  lcm::LCM lcm{url()};
  joint_state_t last{};
  hal_status_t hal{};
  supervisor_status_t sup{};
  int64_t states = 0, hal_count = 0, sup_count = 0;
  Listener() {
    lcm.subscribe(channels::joint_state("ARM"), &Listener::on_js, this);
    lcm.subscribe(channels::hal_status("ARM"), &Listener::on_hal, this);
    lcm.subscribe(channels::supervisor_status("ARM"), &Listener::on_sup, this);
  }
  void on_js(const lcm::ReceiveBuffer*, const std::string&, const joint_state_t* m) { last = *m, ++states; }
  void on_hal(const lcm::ReceiveBuffer*, const std::string&, const hal_status_t* m) { hal = *m, ++hal_count; }
  void on_sup(const lcm::ReceiveBuffer*, const std::string&, const supervisor_status_t* m) { sup = *m, ++sup_count; }
  bool wait(const std::function<bool()>& pred, double timeout_s) {
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
      lcm.handleTimeout(10);
      if (pred()) return true;
    }
    return false;
  }
  void drain(double s) {
    wait([] { return false; }, s);
  }
};

const RobotDescription& iiwa() {
  static const RobotDescription d = load_robot(kRobot);
  return d;
}

void expect_drawn(const json& r) {
  ASSERT_TRUE(r.contains("pixels")) << r.dump();
  const auto& p = r["pixels"];
  const int in_box = p["in_box"], changed = p["changed_in_box"];
  // The arm covers a good part of its own screen box; without it that part is background.
  EXPECT_GT(in_box, 2000) << "arm's screen box implausibly small: " << r["box"].dump();
  EXPECT_GT(changed, in_box / 20) << "the arm is not drawn: only " << changed << " of " << in_box
                                  << " pixels in its box differ from the empty scene";
  EXPECT_EQ(int(p["changed_outside"]), 0) << "hiding the arm changed pixels outside its box";
  EXPECT_TRUE(r["errors"].empty()) << r["errors"].dump();
  EXPECT_TRUE(r["external_requests"].empty()) << "the page asked another host: " << r["external_requests"].dump();
}

/// Compares the angles the page applied with a joint state, and the tip it drew with the model's.
void expect_applied(const json& r, const joint_state_t& js) {
  ASSERT_TRUE(r.contains("applied")) << r.dump();
  const auto& angles = r["applied"]["angles"];
  const auto& joints = iiwa().config.joints;
  ASSERT_EQ(int(angles.size()), int(joints.size())) << angles.dump();
  ASSERT_EQ(js.num_joints, int(joints.size()));
  Eigen::VectorXd q(js.num_joints);
  for (int i = 0; i < js.num_joints; ++i) {
    q[i] = js.position[i];
    ASSERT_TRUE(angles.contains(joints[i].name)) << angles.dump();
    EXPECT_NEAR(double(angles[joints[i].name]), js.position[i], 1e-6) << joints[i].name << " (seq " << js.seq << ")";
  }
  EXPECT_EQ(int64_t(r["applied"]["seq"]), js.seq);
  // The tip as drawn (three.js, float32 matrices) against the project's model at the same q.
  Model model(iiwa());
  const Eigen::Vector3d tip = model.frame_pose(q, iiwa().config.tip_frame).translation();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(double(r["tip_base"][k]), tip[k], 2e-5) << "tip axis " << k;
}

// ---- the live stack, then its recording ----
const fs::path& recording() {
  static const fs::path p = g_dir / "live.lcmlog";
  return p;
}
joint_state_t g_frozen{};  // the last joint state of the frozen stack

TEST(ViewerLive, PageAppliesTheLastJointStateAndDrawsTheArmThenCountsMalformedInput) {
  Listener l;
  pid_t logger = spawn({"/usr/bin/lcm-logger", "--lcm-url=" + url(), "-q", recording().string()});
  pid_t hal = spawn({kBin + "/bin/torquelab-hal", "--backend", "sim", "--robot", kRobot, "--mode", "lockstep",
                     "--lcm-url", url(), "--no-rt", "--watchdog-ms", "200"});
  pid_t sup = spawn({kBin + "/bin/torquelab-supervisor", "--robot", kRobot, "--lcm-url", url(), "--stale-ms", "500"});
  pid_t viewer = 0;
  Reaper reaper{{&logger, &hal, &sup, &viewer}};
  ASSERT_TRUE(l.wait([&] { return l.sup_count > 2 && l.hal_count > 2 && l.sup.cycles > 0; }, 15))
      << "stack did not come up";
  const int http = start_viewer(viewer, {"--lcm-url", url()}, "live");
  ASSERT_GT(http, 0) << "viewer did not print its address";

  // Move the arm away from home with joint PD, then freeze the lockstep plant at its gate.
  std::string out;
  ASSERT_EQ(cli("enable", &out), 0) << out;
  ASSERT_EQ(cli("switch joint_pd --blend-ms 100", &out), 0) << out;
  const double goal[7] = {0.4, 0.6, -0.3, -1.2, 0.5, 0.9, -0.4};
  ASSERT_EQ(cli("goal joint 0.4,0.6,-0.3,-1.2,0.5,0.9,-0.4 --duration 1.5", &out), 0) << out;
  ASSERT_TRUE(l.wait([&] { return l.states > 0 && std::abs(l.last.position[0] - goal[0]) < 0.01; }, 30))
      << "arm did not reach the goal";
  hal_request_t gate{};
  gate.request_id = 777;
  gate.kind = hal_request_t::RUN_TO;
  gate.requester = "test_viewer";
  gate.steps = l.hal.cycles + 50;
  l.lcm.publish(channels::hal_request("ARM"), &gate);
  ASSERT_TRUE(l.wait([&] { return l.hal.request_id == 777 && l.hal.paused; }, 10)) << "HAL did not stop at its gate";
  l.drain(0.3);
  g_frozen = l.last;
  for (int i = 0; i < 7; ++i) ASSERT_NEAR(g_frozen.position[i], goal[i], 0.05) << "joint " << i;

  const json r = probe(http, "--seq " + std::to_string(g_frozen.seq));
  ASSERT_FALSE(r.contains("error")) << r["error"];
  expect_applied(r, g_frozen);
  expect_drawn(r);
  EXPECT_EQ(r["frame"]["hal"]["robot"], "iiwa14");
  EXPECT_EQ(r["frame"]["supervisor"]["active"], "joint_pd");
  EXPECT_NE(std::string(r["panel"]).find("joint_pd"), std::string::npos) << r["panel"];

  // Bad input on two channels the viewer reads: counted per channel, named, and the page goes on
  // drawing the last good state.
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  std::vector<uint8_t> truncated(64, 0);
  {
    joint_state_t js = g_frozen;
    std::vector<uint8_t> full(js.getEncodedSize());
    js.encode(full.data(), 0, full.size());
    truncated.assign(full.begin(), full.begin() + full.size() / 2);  // the right fingerprint, half the fields
  }
  l.lcm.publish(channels::joint_state("ARM"), junk, sizeof junk);
  l.lcm.publish(channels::joint_state("ARM"), truncated.data(), truncated.size());
  l.lcm.publish(channels::ft("ARM"), junk, sizeof junk);
  const json m = probe(http, "--malformed 3 --seq " + std::to_string(g_frozen.seq));
  ASSERT_FALSE(m.contains("error")) << m["error"];
  EXPECT_EQ(int(m["frame"]["input"]["malformed"]["ARM_JOINT_STATE"]), 2) << m["frame"]["input"].dump();
  EXPECT_EQ(int(m["frame"]["input"]["malformed"]["ARM_FT"]), 1) << m["frame"]["input"].dump();
  EXPECT_NE(std::string(m["panel"]).find("3 malformed"), std::string::npos) << m["panel"];
  EXPECT_NE(std::string(m["frame"]["input"]["last_error"]).find("ARM_FT"), std::string::npos);
  EXPECT_GE(int(m["frames_in_1s_after_malformed"]), 10) << "the page stopped drawing";
  expect_applied(m, g_frozen);
  expect_drawn(m);

  // The stack stops and comes back, while one page stays open: it says that no state arrives, then
  // draws the new HAL's states by itself. (HALs in real time here: they publish while disabled.)
  kill_and_reap(logger, SIGINT);
  kill_and_reap(sup, SIGINT);
  kill_and_reap(hal, SIGINT);
  auto realtime_hal = [&] {
    return spawn({kBin + "/bin/torquelab-hal", "--backend", "sim", "--robot", kRobot, "--mode", "realtime", "--lcm-url",
                  url(), "--no-rt"});
  };
  hal = realtime_hal();
  const fs::path ready = g_dir / "probe.ready";
  auto through = std::async(
      std::launch::async, [&] { return probe(http, "--through-restart --timeout 60 --ready-file " + ready.string()); });
  for (int i = 0; i < 600 && !fs::exists(ready); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(ready)) << "the page did not draw the first HAL's states";
  kill_and_reap(hal, SIGINT);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  hal = realtime_hal();
  const json back = through.get();
  ASSERT_FALSE(back.contains("error")) << back["error"];
  EXPECT_NE(std::string(back["gap_banner"]).find("no joint state for"), std::string::npos) << back["gap_banner"];
  EXPECT_FALSE(bool(back["frame"]["no_state"]));
  EXPECT_EQ(std::string(back["banner"]), "");
  EXPECT_EQ(int(back["frame"]["hal"]["restarts"]), int(back["restarts_before"]) + 1) << back["frame"]["hal"].dump();
  EXPECT_EQ(std::string(back["frame"]["hal"]["state"]), "disabled");
  kill_and_reap(hal, SIGINT);
  kill_and_reap(viewer, SIGINT);
}

// An lcm-logger file read here, independently of the viewer (its format: int32 sync 0xEDA1DA01,
// int64 event number, int64 timestamp µs, int32 channel length, int32 data length, then both).
struct LogEvent {
  int64_t ts;
  std::string channel;
  std::vector<uint8_t> data;
};
std::vector<LogEvent> read_log(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::vector<uint8_t> b((std::istreambuf_iterator<char>(f)), {});
  auto be = [&](size_t at, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = v << 8 | b[at + i];
    return v;
  };
  std::vector<LogEvent> ev;
  for (size_t i = 0; i + 28 <= b.size();) {
    if (be(i, 4) != 0xEDA1DA01u) break;
    const int64_t ts = static_cast<int64_t>(be(i + 12, 8));
    const size_t cl = be(i + 20, 4), dl = be(i + 24, 4);
    if (i + 28 + cl + dl > b.size()) break;
    ev.push_back({ts, std::string(b.begin() + i + 28, b.begin() + i + 28 + cl),
                  std::vector<uint8_t>(b.begin() + i + 28 + cl, b.begin() + i + 28 + cl + dl)});
    i += 28 + cl + dl;
  }
  return ev;
}

TEST(ViewerReplay, SliderAtAKnownTimeShowsTheRecordedStateThen) {
  ASSERT_TRUE(fs::exists(recording())) << "ViewerLive made no recording";
  const auto events = read_log(recording());
  // The viewer's time axis (docs/viewer.md): the HAL's clock, joint_state_t.utime since the first
  // joint state (the HAL did not restart in this recording).
  std::vector<joint_state_t> states;
  for (const auto& e : events)
    if (e.channel == "ARM_JOINT_STATE")
      if (auto js = channels::decode<joint_state_t>(e.data.data(), e.data.size())) states.push_back(*js);
  ASSERT_GT(states.size(), 500u) << "recording too short";
  // A time while the arm moves (the goal's first half), on the slider's 1 ms grid, between states.
  const int64_t first = states.front().utime;
  const size_t mid = states.size() * 6 / 10;
  const double t = std::ceil((states[mid].utime - first) * 1e-3 + 0.5) * 1e-3;
  const joint_state_t* expected = nullptr;
  for (const auto& js : states)
    if (js.utime - first <= std::llround(t * 1e6)) expected = &js;
  ASSERT_NE(expected, nullptr);
  ASSERT_GT(std::abs(expected->velocity[0]), 0.01) << "the arm stands still at " << t << " s: a weak check";

  pid_t viewer = 0;
  Reaper reaper{{&viewer}};
  const int http = start_viewer(viewer, {recording().string()}, "replay");
  ASSERT_GT(http, 0) << "viewer did not print its address";
  std::ostringstream ts;
  ts.precision(17);
  ts << t;
  const json r = probe(http, "--seek " + ts.str());
  ASSERT_FALSE(r.contains("error")) << r["error"];
  EXPECT_DOUBLE_EQ(double(r["frame"]["replay"]["t"]), t);
  expect_applied(r, *expected);
  expect_drawn(r);
  // The time axis names the phases: the built-in hold, then joint PD after the switch.
  std::string names;
  for (const auto& p : r["timeline"]["phases"]) names += std::string(p["controller"]) + ";";
  EXPECT_NE(names.find("hold;"), std::string::npos) << names;
  EXPECT_NE(names.find("joint_pd;"), std::string::npos) << names;
  EXPECT_NE(std::string(r["panel"]).find("replay"), std::string::npos);
  EXPECT_NEAR(double(r["timeline"]["duration"]), (states.back().utime - first) * 1e-6, 1e-9);
  kill_and_reap(viewer, SIGINT);

  // Not a recording: refused with the reason.
  const fs::path bogus = g_dir / "not-a-log.lcmlog";
  std::ofstream(bogus) << "hello";
  std::string out;
  EXPECT_EQ(torquelab::testing::run_command(kBin + "/bin/torquelab-viewer --port 0 " + bogus.string(), &out), 2);
  EXPECT_NE(out.find("not an LCM log"), std::string::npos) << out;
}

// ---- bounded queues: raw WebSocket clients on POSIX sockets ----
int tcp_connect(int port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}
/// Sends the WebSocket upgrade (RFC 6455 §4.1) and reads the answer's header; true on 101.
bool ws_handshake(int fd) {
  const std::string req =
      "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
  if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size())) return false;
  std::string head;
  char c;
  while (head.find("\r\n\r\n") == std::string::npos && ::recv(fd, &c, 1, 0) == 1) head += c;
  return head.rfind("HTTP/1.1 101", 0) == 0;
}
std::string http_get(int port, const std::string& path) {
  const int fd = tcp_connect(port);
  if (fd < 0) return "";
  const std::string req = "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string r;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) r.append(buf, n);
  ::close(fd);
  const auto body = r.find("\r\n\r\n");
  return body == std::string::npos ? "" : r.substr(body + 4);
}
long rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

/// A reading client: counts the server's text frames (unmasked, RFC 6455 §5.2) until `stop`.
struct Reader {
  int fd = -1;
  std::atomic<int64_t> frames{0};
  std::atomic<bool> stop{false};
  std::thread th;
  explicit Reader(int port) : fd(tcp_connect(port)) {
    if (fd < 0 || !ws_handshake(fd)) return;
    th = std::thread([this] {
      std::vector<uint8_t> buf;
      uint8_t chunk[65536];
      timeval tv{0, 100000};
      ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      while (!stop) {
        const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
        if (n == 0) break;
        if (n < 0) continue;
        buf.insert(buf.end(), chunk, chunk + n);
        for (;;) {
          if (buf.size() < 2) break;
          uint64_t len = buf[1] & 0x7f;
          size_t hdr = 2;
          if (len == 126) {
            if (buf.size() < 4) break;
            len = (buf[2] << 8) | buf[3], hdr = 4;
          } else if (len == 127) {
            if (buf.size() < 10) break;
            len = 0;
            for (int i = 0; i < 8; ++i) len = len << 8 | buf[2 + i];
            hdr = 10;
          }
          if (buf.size() < hdr + len) break;
          if ((buf[0] & 0x0f) == 1) ++frames;
          buf.erase(buf.begin(), buf.begin() + hdr + len);
        }
      }
    });
  }
  ~Reader() {
    stop = true;
    if (th.joinable()) th.join();
    if (fd >= 0) ::close(fd);
  }
};

TEST(ViewerQueues, ClientsThatNeverReadOrDisconnectCostTheServerNothing) {
  constexpr double kRate = 100;  // frames per second to each browser (--rate)
  pid_t viewer = 0;
  Reaper reaper{{&viewer}};
  const int http = start_viewer(viewer, {"--lcm-url", url(), "--robot", kRobot, "--rate", "100"}, "queues");
  ASSERT_GT(http, 0);

  // 1 kHz input, as a HAL publishes it (this test is the HAL).
  std::atomic<bool> publishing{true};
  std::thread hal([&] {
    lcm::LCM lcm(url());
    joint_state_t js{};
    js.num_joints = 7;
    js.position.assign(7, 0.1), js.velocity.assign(7, 0), js.torque_measured.assign(7, 0),
        js.torque_applied.assign(7, 0);
    auto next = Clock::now();
    while (publishing) {
      ++js.seq;
      js.utime = js.seq * 1000;
      js.position[0] = 0.001 * (js.seq % 1000);
      lcm.publish(channels::joint_state("ARM"), &js);
      next += std::chrono::microseconds(1000);
      std::this_thread::sleep_until(next);
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));

  // A client that never reads (a tiny receive buffer), one that reads, and a stream that connect
  // and vanish (reset) mid-stream.
  const int stuck = tcp_connect(http, 2048);
  ASSERT_GE(stuck, 0);
  ASSERT_TRUE(ws_handshake(stuck));
  Reader reader(http);
  ASSERT_GE(reader.fd, 0);
  const long rss0 = rss_kib(viewer);
  const auto t0 = Clock::now();
  const int64_t f0 = reader.frames;
  int vanished = 0;
  while (Clock::now() - t0 < std::chrono::seconds(9)) {
    const int fd = tcp_connect(http);
    if (fd >= 0 && ws_handshake(fd)) ++vanished;
    linger lg{1, 0};  // close with RST, as a killed browser's tab
    if (fd >= 0) ::setsockopt(fd, SOL_SOCKET, SO_LINGER, &lg, sizeof lg), ::close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const double window = std::chrono::duration<double>(Clock::now() - t0).count();
  const int64_t got = reader.frames - f0;
  const json st = json::parse(http_get(http, "/frame.json"), nullptr, false);
  const long rss1 = rss_kib(viewer);
  publishing = false;
  hal.join();
  ::close(stuck);

  ASSERT_TRUE(st.is_object());
  EXPECT_GT(vanished, 30);
  using torquelab::testing::kSanitized;
  using torquelab::testing::kThroughputShare;
  EXPECT_GT(double(st["server"]["input_hz"]), 900.0 * kThroughputShare)
      << "input not at 1 kHz: " << st["server"].dump();
  // The reading client is unaffected: it gets the display rate all along.
  EXPECT_GT(got, 0.85 * kThroughputShare * kRate * window) << got << " frames in " << window << " s";
  // The one that never reads was cut off after its write stalled; its frames were dropped, not queued.
  EXPECT_GE(int(st["server"]["closed_stuck"]), 1) << st["server"].dump();
  EXPECT_GT(int(st["server"]["frames_dropped"]), 0) << st["server"].dump();
  EXPECT_LE(int(st["server"]["queued_bytes"]), 64 * 1024) << st["server"].dump();
  EXPECT_LE(int(st["server"]["clients"]), 2) << st["server"].dump();
  // Memory flat: what grew in 9 s of this is well under one MiB (AddressSanitizer keeps freed
  // blocks in its quarantine, up to 256 MiB: there the bound only catches a queue that grows).
  EXPECT_LT(rss1 - rss0, kSanitized ? 96 * 1024 : 1024) << "RSS " << rss0 << " → " << rss1 << " KiB";
  std::printf("viewer RSS %ld → %ld KiB; reader got %lld frames in %.1f s; %s\n", rss0, rss1,
              static_cast<long long>(got), window, st["server"].dump().c_str());
  kill_and_reap(viewer, SIGINT);
}

}  // namespace
}  // namespace torquelab::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (argc > 1) torquelab::test::g_port = std::atoi(argv[1]);
  char tmpl[] = "/tmp/torquelab-viewer-test-XXXXXX";
  torquelab::test::g_dir = ::mkdtemp(tmpl);
  const int rc = RUN_ALL_TESTS();
  std::error_code ec;
  if (rc == 0) std::filesystem::remove_all(torquelab::test::g_dir, ec);
  return rc;
}
