// `torquelab doctor [--can CAN.yaml] [--seconds S] [--lcm-url URL]`: before the arm moves, what
// this PC gives the stack. Each check prints ok / warn / fail and what to do; the exit code is 1
// when any check fails. The rules (value → verdict + advice) are doctor_rules.h; this file only
// reads /sys, /proc and probes (a thread asking for SCHED_FIFO, mlockall then munlockall, one LCM
// message to itself, socket(PF_CAN), `ip -details -json link` for a CAN bitrate, and the HAL's own
// pacer for S seconds at 1 kHz).
#include <linux/can.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "hal/can/master/can_config.h"
#include "hal/timing.h"
#include "robots/description/install_paths.h"
#include "torquelab/args.h"
#include "torquelab/commands.h"
#include "torquelab/doctor_rules.h"

namespace torquelab::cli {
namespace {
namespace fs = std::filesystem;
using namespace doctor;

constexpr int kHalPriority = 80;  // torquelab-hal's SCHED_FIFO priority (hal/timing.h setup_realtime)

std::optional<std::string> read_text(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return std::nullopt;
  std::stringstream s;
  s << in.rdbuf();
  std::string t = s.str();
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t;
}

int64_t limit_of(int resource) {
  rlimit r{};
  if (getrlimit(resource, &r) != 0) return 0;
  return r.rlim_cur == RLIM_INFINITY ? -1 : static_cast<int64_t>(r.rlim_cur);
}

RtProbe probe_rt() {
  RtProbe p;
  p.priority = kHalPriority;
  p.rtprio_limit = limit_of(RLIMIT_RTPRIO);
  p.root = geteuid() == 0;
  std::thread t([&] {  // a thread of its own: the policy goes with it
    sched_param sp{};
    sp.sched_priority = p.priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    p.fifo_ok = e == 0;
    p.fifo_errno = e;
  });
  t.join();
  return p;
}

MemlockProbe probe_memlock() {
  MemlockProbe p;
  p.limit_bytes = limit_of(RLIMIT_MEMLOCK);
  p.root = geteuid() == 0;
  p.mlockall_ok = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  p.mlockall_errno = p.mlockall_ok ? 0 : errno;
  if (p.mlockall_ok) munlockall();
  return p;
}

KernelInfo probe_kernel() {
  KernelInfo k;
  k.realtime_flag = read_text("/sys/kernel/realtime");
  utsname u{};
  if (uname(&u) == 0) k.release = u.release, k.version = u.version;
  return k;
}

std::map<int, std::string> probe_governors() {
  std::map<int, std::string> g;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/sys/devices/system/cpu", ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() < 4 || name.rfind("cpu", 0) != 0 || name.find_first_not_of("0123456789", 3) != std::string::npos)
      continue;
    if (auto v = read_text(e.path() / "cpufreq" / "scaling_governor")) g[std::stoi(name.substr(3))] = *v;
  }
  return g;
}

bool lcm_loopback(const std::string& url, bool& initialised, double wait_s) {
  lcm::LCM lcm(url);
  initialised = lcm.good();
  if (!initialised) return false;
  const std::string channel = "TORQUELAB_DOCTOR_" + std::to_string(getpid());
  struct Catch {
    bool got = false;
    void on(const lcm::ReceiveBuffer*, const std::string&) { got = true; }
  } c;
  lcm.subscribe(channel, &Catch::on, &c);
  const char payload[8] = {'d', 'o', 'c', 't', 'o', 'r', 0, 0};
  const auto t0 = std::chrono::steady_clock::now();
  auto left = [&] { return wait_s - std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  lcm.publish(channel, payload, sizeof payload);
  while (!c.got && left() > 0) lcm.handleTimeout(std::max(1, static_cast<int>(left() * 1000)));
  return c.got;
}

int probe_socketcan() {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return errno;
  ::close(s);
  return 0;
}

CanInterface probe_can_interface(const std::string& name) {
  CanInterface c;
  const fs::path dir = fs::path("/sys/class/net") / name;
  std::error_code ec;
  c.present = fs::exists(dir, ec);
  if (!c.present) return c;
  c.arp_type = std::atoi(read_text(dir / "type").value_or("0").c_str());
  c.up = (std::strtoul(read_text(dir / "flags").value_or("0").c_str(), nullptr, 16) & 0x1) != 0;  // IFF_UP
  c.operstate = read_text(dir / "operstate").value_or("?");
  c.txqueuelen = std::atoll(read_text(dir / "tx_queue_len").value_or("0").c_str());
  // The bitrate is not in sysfs: iproute2 reads it over netlink.
  const std::string cmd = "ip -details -json link show dev '" + name + "' 2>/dev/null";
  std::unique_ptr<FILE, int (*)(FILE*)> p(::popen(cmd.c_str(), "r"), ::pclose);
  if (!p) return c;
  std::string out;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, p.get())) out.append(buf, n);
  const auto j = nlohmann::json::parse(out, nullptr, false);
  if (!j.is_array() || j.empty()) return c;
  const auto& info = j[0].value("linkinfo", nlohmann::json::object());
  c.link_kind = info.value("info_kind", "");
  const auto& data = info.value("info_data", nlohmann::json::object());
  c.can_state = data.value("state", "");
  if (data.contains("bittiming") && data["bittiming"].contains("bitrate"))
    c.bitrate = data["bittiming"]["bitrate"].get<int64_t>();
  return c;
}

Finding measure_lateness(double seconds, Lateness* out) {
  const double period_s = 1e-3;
  std::vector<double> lateness;
  lateness.reserve(static_cast<size_t>(seconds / period_s) + 1);
  bool fifo = false;
  std::thread t([&] {  // as the HAL: mlockall, SCHED_FIFO 80, timer slack 1 ns, absolute deadlines
    const hal::RealtimeSetup rt = hal::setup_realtime(kHalPriority);
    fifo = rt.sched_fifo;
    hal::Pacer pacer(static_cast<int64_t>(period_s * 1e9));
    pacer.start();
    const int64_t cycles = static_cast<int64_t>(seconds / period_s);
    for (int64_t k = 0; k < cycles; ++k) {
      const hal::Pacer::Wake w = pacer.wait();
      lateness.push_back(static_cast<double>(w.wake_ns - w.deadline_ns) * 1e-9);
    }
  });
  t.join();
  munlockall();
  const Lateness l = lateness_stats(lateness);
  if (out) *out = l;
  return judge_wakeup_lateness(l, period_s, fifo, seconds);
}

void print(const Finding& f) {
  std::printf("  %-4s  %s: %s\n", to_string(f.level), f.check.c_str(), f.what.c_str());
  if (!f.advice.empty()) std::printf("        what to do: %s\n", f.advice.c_str());
  std::fflush(stdout);
}

}  // namespace

int cmd_doctor(const Args& args) {
  const Options opt("doctor", args);
  if (!opt.positional().empty()) throw UsageError{"unexpected argument '" + opt.positional()[0] + "'"};
  const double seconds = opt.get("seconds") ? parse_number(*opt.get("seconds"), "seconds") : 10.0;
  if (seconds < 0 || seconds > 3600) throw UsageError{"--seconds: " + *opt.get("seconds") + " (expected 0..3600)"};
  std::optional<can::master::CanBackendConfig> can;
  std::string can_file;
  if (auto f = opt.get("can")) {                 // a bad file is bad input, refused before any check runs
    can_file = install::data_file(*f).string();  // found as every command finds robot files
    std::error_code ec;
    if (!fs::is_regular_file(can_file, ec))
      throw UsageError{"--can: '" + *f + "': no such file" + install::searched(*f) +
                       " (expected a robot's can.yaml, e.g. robots/iiwa14/can.yaml)"};
    try {
      can = can::master::load_can_config(can_file);
    } catch (const std::exception& e) {
      throw UsageError{std::string("--can: ") + e.what()};
    }
  }
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  const std::string url = opt.get("lcm-url").value_or(env_url ? env_url : "");

  std::vector<Finding> all;
  auto add = [&](Finding f) {
    print(f);
    all.push_back(std::move(f));
  };
  std::printf("torquelab doctor: is this PC ready for the arm?\n");
  add(judge_rt_scheduling(probe_rt()));
  add(judge_memory_lock(probe_memlock()));
  add(judge_kernel(probe_kernel()));
  add(judge_cpu_governor(probe_governors()));
  add(judge_isolated_cores(read_text("/sys/devices/system/cpu/isolated").value_or(""),
                           static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN))));
  const LcmUrl u = parse_lcm_url(url);
  add(judge_lcm_url(url, u));
  if (u.error.empty() && u.provider == "udpm") {
    add(judge_multicast_route(parse_proc_net_route(read_text("/proc/net/route").value_or("")), u.address));
    bool initialised = false;
    const double wait_s = 0.5;
    const bool received = lcm_loopback(url, initialised, wait_s);
    add(judge_lcm_loopback(url, initialised, received, wait_s));
  }
  if (can) {
    std::printf("  CAN buses of %s:\n", can_file.c_str());
    bool socketcan = false;
    for (const auto& b : can->buses) socketcan = socketcan || b.kind == "socketcan";
    if (socketcan) add(judge_socketcan(probe_socketcan()));
    for (const auto& b : can->buses)
      for (Finding& f :
           judge_can_bus(b.name, b.kind, b.bitrate_bps, b.kind == "hub" ? CanInterface{} : probe_can_interface(b.name)))
        add(std::move(f));
  }
  if (seconds > 0) {
    std::printf("  measuring a 1 kHz loop's wake-up lateness for %.0f s …\n", seconds);
    std::fflush(stdout);
    Lateness l;
    add(measure_lateness(seconds, &l));
    if (can) {
      bool hubs = !can->buses.empty();
      for (const auto& b : can->buses) hubs = hubs && b.kind == "hub";
      add(judge_can_margin(l, can->tpdo_timeout_ms * 1e-3, hubs));
    }
  } else {
    std::printf("  (1 kHz wake-up lateness not measured: --seconds 0)\n");
  }
  int counts[3] = {0, 0, 0};
  for (const Finding& f : all) ++counts[static_cast<int>(f.level)];
  const int rc = exit_code(all);
  std::printf("%d ok, %d warn, %d fail: %s\n", counts[0], counts[1], counts[2],
              rc          ? "not ready: fix the fails above before the arm moves"
              : counts[1] ? "ready, with the warnings above"
                          : "ready");
  return rc;
}

}  // namespace torquelab::cli
