#include "torquelab/doctor_rules.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace torquelab::cli::doctor {
namespace {

Finding ok(std::string check, std::string what) { return {Level::Ok, std::move(check), std::move(what), ""}; }
Finding warn(std::string check, std::string what, std::string advice) {
  return {Level::Warn, std::move(check), std::move(what), std::move(advice)};
}
Finding fail(std::string check, std::string what, std::string advice) {
  return {Level::Fail, std::move(check), std::move(what), std::move(advice)};
}

std::string us(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f us", s * 1e6);
  return b;
}

std::string mib(int64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return b;
}

const char* kLimitsAdvice =
    "allow it in /etc/security/limits.d/99-realtime.conf: `@realtime - rtprio 98` and `@realtime - memlock "
    "unlimited`, add the lab user to that group (`groupadd -f realtime; usermod -aG realtime $USER`), log in again";

}  // namespace

const char* to_string(Level l) {
  switch (l) {
    case Level::Ok: return "ok";
    case Level::Warn: return "warn";
    case Level::Fail: return "fail";
  }
  return "?";
}

int exit_code(const std::vector<Finding>& findings) {
  for (const Finding& f : findings)
    if (f.level == Level::Fail) return 1;
  return 0;
}

Finding judge_rt_scheduling(const RtProbe& p) {
  const std::string check = "real-time scheduling";
  const std::string limit = p.rtprio_limit < 0 ? "unlimited" : std::to_string(p.rtprio_limit);
  if (p.fifo_ok)
    return ok(check, "SCHED_FIFO priority " + std::to_string(p.priority) + " allowed (" +
                         (p.root ? std::string("root") : "RLIMIT_RTPRIO " + limit) + ")");
  std::string what = "SCHED_FIFO priority " + std::to_string(p.priority) + " refused (" + std::strerror(p.fifo_errno) +
                     "; RLIMIT_RTPRIO " + limit + (p.root ? ", as root" : "") + ")";
  if (p.root)  // root refused: the container or cgroup forbids it (no CAP_SYS_NICE, or no RT budget)
    return fail(check, what,
                "root was refused: this runs in a container or cgroup without real-time rights; run the stack on the "
                "host, or give the container CAP_SYS_NICE and a real-time budget (docker: --cap-add SYS_NICE "
                "--ulimit rtprio=99; cgroup v1: cpu.rt_runtime_us)");
  return fail(check, what, kLimitsAdvice);
}

Finding judge_memory_lock(const MemlockProbe& p) {
  const std::string check = "memory locking";
  const std::string limit = p.limit_bytes < 0 ? "unlimited" : mib(p.limit_bytes);
  if (!p.mlockall_ok)
    return fail(check,
                "mlockall(MCL_CURRENT|MCL_FUTURE) refused (" + std::string(std::strerror(p.mlockall_errno)) +
                    "; RLIMIT_MEMLOCK " + limit + "): a page fault can stall a HAL cycle",
                kLimitsAdvice);
  if (p.root || p.limit_bytes < 0 || p.limit_bytes >= kMemlockComfortable)
    return ok(check, "mlockall allowed (RLIMIT_MEMLOCK " + limit + (p.root ? ", root is not bound by it" : "") + ")");
  return warn(check,
              "mlockall allowed, but RLIMIT_MEMLOCK is " + limit +
                  ": once the locked HAL's memory passes it, its allocations fail",
              "raise it to unlimited: `@realtime - memlock unlimited` in /etc/security/limits.d/99-realtime.conf "
              "(user in group realtime), log in again");
}

Finding judge_kernel(const KernelInfo& k) {
  const std::string check = "kernel";
  const std::string desc = k.release + " (" + k.version + ")";
  const bool rt_flag = k.realtime_flag && k.realtime_flag->rfind("1", 0) == 0;
  if (rt_flag || k.version.find("PREEMPT_RT") != std::string::npos) return ok(check, "PREEMPT_RT: " + desc);
  const std::string kind = k.version.find("PREEMPT_DYNAMIC") != std::string::npos ? "PREEMPT_DYNAMIC"
                           : k.version.find("PREEMPT") != std::string::npos       ? "PREEMPT"
                                                                                  : "no preemption (PREEMPT_NONE)";
  return warn(
      check,
      "not PREEMPT_RT: " + kind + ", " + desc + "; /sys/kernel/realtime " +
          (k.realtime_flag ? "is " + *k.realtime_flag : "absent"),
      "on the arm, boot a PREEMPT_RT kernel (Debian: `apt-get install linux-image-rt-amd64`, reboot, check "
      "`cat /sys/kernel/realtime` prints 1); without it other processes' kernel work stalls the HAL (10 ms on the "
      "development VM, docs/programs.md, \"Scheduling\"); 20–30 ms and the drives' master watch stops the arm");
}

Finding judge_cpu_governor(const std::map<int, std::string>& governors) {
  const std::string check = "CPU frequency governor";
  if (governors.empty())
    return ok(check,
              "no frequency scaling exposed (/sys/devices/system/cpu/cpu*/cpufreq absent: fixed frequency, "
              "or a VM whose host decides)");
  std::map<std::string, std::vector<int>> by;
  for (const auto& [cpu, g] : governors) by[g].push_back(cpu);
  std::string list;
  for (const auto& [g, cpus] : by) {
    if (!list.empty()) list += ", ";
    list += g;
    list += " on cpu";
    for (size_t i = 0; i < cpus.size(); ++i) {
      if (i) list += ',';
      list += std::to_string(cpus[i]);
    }
  }
  if (by.size() == 1 && by.begin()->first == "performance") return ok(check, "performance on every CPU");
  return warn(check, list + ": the clock ramps up and down, and a cycle waits for it",
              "set `performance`: `cpupower frequency-set -g performance` (Debian: linux-cpupower), or "
              "`echo performance | tee /sys/devices/system/cpu/cpu*/cpufreq/scaling_governor` (until reboot)");
}

Finding judge_isolated_cores(const std::string& isolated, int cpus) {
  const std::string check = "isolated cores";
  std::string s = isolated;
  s.erase(std::remove_if(s.begin(), s.end(), [](char c) { return c == '\n' || c == ' '; }), s.end());
  if (!s.empty()) return ok(check, "cpu " + s + " isolated (pin the HAL there: `taskset -c " + s + " …`)");
  if (cpus < 2)
    return warn(check, "none, and only " + std::to_string(cpus) + " CPU: the HAL shares it with everything",
                "run the arm on a PC with at least 2 cores, one isolated for the HAL");
  return warn(check,
              "none (/sys/devices/system/cpu/isolated is empty; " + std::to_string(cpus) +
                  " CPUs): the HAL's core also runs every other process",
              "reserve one core: add `isolcpus=" + std::to_string(cpus - 1) + " nohz_full=" + std::to_string(cpus - 1) +
                  " rcu_nocbs=" + std::to_string(cpus - 1) +
                  "` to GRUB_CMDLINE_LINUX in /etc/default/grub, `update-grub`, reboot, and start the stack with "
                  "`taskset -c " +
                  std::to_string(cpus - 1) + " torquelab up …`");
}

LcmUrl parse_lcm_url(const std::string& url_in) {
  LcmUrl u;
  const std::string url = url_in.empty() ? "udpm://239.255.76.67:7667?ttl=0" : url_in;
  const auto sep = url.find("://");
  if (sep == std::string::npos || sep == 0) {
    u.error = "no provider (expected PROVIDER://..., e.g. udpm://239.255.76.67:7667?ttl=0)";
    return u;
  }
  u.provider = url.substr(0, sep);
  if (u.provider != "udpm") return u;
  u.ttl = 0;  // LCM's udpm default
  std::string rest = url.substr(sep + 3), query;
  if (const auto q = rest.find('?'); q != std::string::npos) query = rest.substr(q + 1), rest = rest.substr(0, q);
  const auto colon = rest.find(':');
  u.address = rest.substr(0, colon);
  u.port = 7667;
  if (colon != std::string::npos) {
    const std::string p = rest.substr(colon + 1);
    char* end = nullptr;
    const long v = std::strtol(p.c_str(), &end, 10);
    if (p.empty() || *end || v <= 0 || v > 65535) {
      u.error = "port '" + p + "' is not 1..65535";
      return u;
    }
    u.port = static_cast<int>(v);
  }
  if (!parse_ipv4(u.address)) {
    u.error = "address '" + u.address + "' is not an IPv4 address";
    return u;
  }
  std::stringstream qs(query);
  std::string kv;
  while (std::getline(qs, kv, '&')) {
    if (kv.rfind("ttl=", 0) != 0) continue;
    char* end = nullptr;
    const long v = std::strtol(kv.c_str() + 4, &end, 10);
    if (kv.size() == 4 || *end || v < 0 || v > 255) {
      u.error = "'" + kv + "' is not ttl=0..255";
      return u;
    }
    u.ttl = static_cast<int>(v);
  }
  return u;
}

Finding judge_lcm_url(const std::string& url, const LcmUrl& u) {
  const std::string check = "LCM URL and TTL";
  const std::string shown = url.empty() ? "LCM's default udpm://239.255.76.67:7667?ttl=0" : url;
  if (!u.error.empty())
    return fail(check, shown + ": " + u.error, "fix --lcm-url / LCM_DEFAULT_URL, e.g. udpm://239.255.76.67:7667?ttl=0");
  if (u.provider != "udpm")
    return warn(check, shown + ": provider " + u.provider + ", not udpm: only this process (memq) or a file hears it",
                "the stack's processes talk over udpm://…; use udpm://239.255.76.67:7667?ttl=0");
  const auto a = parse_ipv4(u.address);
  if ((*a >> 28) != 0xE)
    return fail(check, shown + ": " + u.address + " is not a multicast address (expected 224.0.0.0/4)",
                "use LCM's group 239.255.76.67");
  if (u.ttl == 0)
    return ok(check, shown +
                         ": ttl=0, host only (loopback): the stack, the tools and lcm-logger on this PC; set "
                         "ttl=1 to let another PC on the LAN watch");
  if (u.ttl == 1)
    return ok(check, shown +
                         ": ttl=1, the local network hears (and can command) the arm; the lease guards the "
                         "commands");
  return warn(check, shown + ": ttl=" + std::to_string(u.ttl) + ": the arm's channels cross routers",
              "use ttl=0 (this PC) or ttl=1 (the lab's LAN)");
}

std::optional<uint32_t> parse_ipv4(const std::string& s) {
  unsigned a, b, c, d;
  char tail;
  if (std::sscanf(s.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) != 4 || a > 255 || b > 255 || c > 255 || d > 255)
    return std::nullopt;
  return (a << 24) | (b << 16) | (c << 8) | d;
}

std::vector<Route> parse_proc_net_route(const std::string& text) {
  std::vector<Route> out;
  std::stringstream in(text);
  std::string line;
  std::getline(in, line);                                       // header
  auto swap = [](uint32_t v) { return __builtin_bswap32(v); };  // /proc/net/route: network order read as LE
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string iface, dest, gw, flags, refcnt, use, metric, mask;
    if (!(ls >> iface >> dest >> gw >> flags >> refcnt >> use >> metric >> mask)) continue;
    const unsigned long f = std::strtoul(flags.c_str(), nullptr, 16);
    if (!(f & 0x1)) continue;  // RTF_UP
    out.push_back({iface, swap(static_cast<uint32_t>(std::strtoul(dest.c_str(), nullptr, 16))),
                   swap(static_cast<uint32_t>(std::strtoul(mask.c_str(), nullptr, 16)))});
  }
  return out;
}

Finding judge_multicast_route(const std::vector<Route>& routes, const std::string& group) {
  const std::string check = "LCM multicast route";
  const auto g = parse_ipv4(group);
  if (!g) return fail(check, "'" + group + "' is not an IPv4 address", "fix the LCM URL");
  const Route* best = nullptr;
  for (const Route& r : routes)
    if ((*g & r.mask) == (r.destination & r.mask) && (!best || r.mask > best->mask)) best = &r;
  if (!best)
    return fail(check, "no route covers " + group + ": LCM's send fails with \"Network is unreachable\"",
                "add one (host only): `ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo`; for a lab "
                "network, `ip route add 224.0.0.0/4 dev <the lab interface>`");
  int bits = 0;
  for (uint32_t m = best->mask; m; m <<= 1) ++bits;
  char dest[20];
  std::snprintf(dest, sizeof dest, "%u.%u.%u.%u", best->destination >> 24, (best->destination >> 16) & 255,
                (best->destination >> 8) & 255, best->destination & 255);
  return ok(check, group + " leaves on " + best->iface + " (route " + dest + "/" + std::to_string(bits) +
                       (bits == 0 ? ", the default route" : "") + ")");
}

Finding judge_lcm_loopback(const std::string& url, bool initialised, bool received, double wait_s) {
  const std::string check = "LCM loop-back";
  const std::string shown = url.empty() ? "LCM's default URL" : url;
  if (!initialised)
    return fail(check, "LCM could not open " + shown,
                "check the URL, the multicast route above, and that no firewall drops UDP to 239.255.76.67");
  if (!received)
    return fail(check,
                "a message published on " + shown + " did not come back within " +
                    std::to_string(static_cast<int>(wait_s * 1000)) + " ms",
                "multicast loop-back is off or filtered: check `ip route get 239.255.76.67`, the firewall "
                "(nft list ruleset), and that the route's interface has MULTICAST (`ip link show`)");
  return ok(check, "a message published on " + shown + " came back to this process");
}

Finding judge_socketcan(int socket_errno) {
  const std::string check = "SocketCAN";
  if (socket_errno == 0) return ok(check, "the kernel opens CAN_RAW sockets");
  if (socket_errno == EAFNOSUPPORT)
    return fail(check,
                "this kernel has no SocketCAN: socket(PF_CAN, SOCK_RAW, CAN_RAW) fails with EAFNOSUPPORT (" +
                    std::string(std::strerror(socket_errno)) + ")",
                "load it (`modprobe can_raw`) or boot a kernel built with CONFIG_CAN and CONFIG_CAN_RAW (Debian's "
                "are); without it only the emulated arm runs: `torquelab up --backend can --emulate`");
  return fail(check, "socket(PF_CAN, SOCK_RAW, CAN_RAW) fails: " + std::string(std::strerror(socket_errno)),
              "check the kernel's CAN modules (`modprobe can_raw`) and the process's rights");
}

namespace {
// The transmit queue of a CAN interface (txqueuelen, frames). The master sends at most 5 frames
// per bus and cycle (3 RPDO1s at the 1 kHz budget, SYNC, the heartbeat or the F/T request), and
// its port drops a frame the kernel refuses (ENOBUFS) rather than queue it: a stale torque
// command must not go out late. 10..32 holds a couple of stalled cycles; a longer queue holds
// stale RPDOs behind a bus error — 1000 frames ≈ 240 ms of old torques at 1 Mbit/s (≈ 240 µs
// per worst-case 8-byte frame incl. an error frame and retransmission).
constexpr int64_t kTxQueueLow = 10, kTxQueueHigh = 32, kTxQueueAdvised = 16;
}  // namespace

std::vector<Finding> judge_can_bus(const std::string& name, const std::string& kind, int64_t bitrate,
                                   const CanInterface& s) {
  const std::string check = "CAN bus " + name;
  const std::string setup = "`ip link set " + name + " type can bitrate " + std::to_string(bitrate) +
                            " && ip link set " + name + " txqueuelen " + std::to_string(kTxQueueAdvised) +
                            " && ip link set " + name + " up`";
  if (kind == "hub")
    return {ok(check,
               "kind hub in can.yaml: the userspace stand-in bus of torquelab-arm-emulator / "
               "torquelab-can-hub, no interface to check (the arm is not on it)")};
  if (!s.present)
    return {fail(check, "no network interface " + name + " (/sys/class/net/" + name + " is absent)",
                 "connect the CAN adapter and load its driver (e.g. `modprobe peak_usb` or `modprobe gs_usb`; `ip "
                 "-details link` lists what the kernel sees), then " +
                     setup + "; or rename the bus in can.yaml to the interface the adapter got")};
  if (s.arp_type != 280)
    return {fail(check,
                 name + " is no CAN interface (/sys/class/net/" + name + "/type is " + std::to_string(s.arp_type) +
                     ", CAN is 280)",
                 "name the CAN adapter's interface in can.yaml (`ip -details link` lists them)")};
  std::vector<Finding> out;
  if (!s.up) out.push_back(fail(check, name + " is down (operstate " + s.operstate + ")", "bring it up: " + setup));
  if (s.link_kind == "vcan") {
    out.push_back(warn(check, name + " is a virtual CAN bus (vcan): no drive answers on it",
                       "for the arm, name the adapter's interface in can.yaml"));
  } else if (!s.bitrate) {
    out.push_back(warn(check, name + ": the bitrate could not be read (`ip -details link show " + name + "`)",
                       "check it is " + std::to_string(bitrate) + " bit/s, as can.yaml says"));
  } else if (*s.bitrate != bitrate) {
    out.push_back(fail(
        check, name + " runs at " + std::to_string(*s.bitrate) + " bit/s, can.yaml says " + std::to_string(bitrate),
        "set it: `ip link set " + name + " down && ip link set " + name + " type can bitrate " +
            std::to_string(bitrate) + " && ip link set " + name + " up`"));
  }
  if (s.can_state == "BUS-OFF")
    out.push_back(fail(check, name + " is bus-off",
                       "check wiring and termination (120 Ω at both ends) and that every node runs at the same "
                       "bitrate; restart it: `ip link set " +
                           name + " down && ip link set " + name +
                           " up` (or "
                           "`restart-ms 100` in its type can settings)"));
  else if (s.can_state == "ERROR-PASSIVE" || s.can_state == "ERROR-WARNING")
    out.push_back(warn(check, name + " is " + s.can_state + ": frames are failing on the bus",
                       "check wiring, termination (120 Ω at both ends) and the bitrate of every node"));
  if (s.txqueuelen < kTxQueueLow)
    out.push_back(warn(check,
                       name + ": txqueuelen " + std::to_string(s.txqueuelen) +
                           ": below one cycle's burst of up to 5 frames and a stalled cycle's, the queue overflows "
                           "(ENOBUFS, the master then counts a lost SYNC or RPDO)",
                       "`ip link set " + name + " txqueuelen " + std::to_string(kTxQueueAdvised) +
                           "` (10..32: a couple of cycles of at most 5 frames each)"));
  else if (s.txqueuelen > kTxQueueHigh)
    out.push_back(warn(check,
                       name + ": txqueuelen " + std::to_string(s.txqueuelen) +
                           ": a long queue keeps stale torque commands (RPDOs) behind a bus error and sends them "
                           "late — " +
                           std::to_string(s.txqueuelen) + " frames ≈ " + std::to_string(s.txqueuelen * 240 / 1000) +
                           " ms at 1 Mbit/s; the master drops a refused frame rather than queue it",
                       "`ip link set " + name + " txqueuelen " + std::to_string(kTxQueueAdvised) +
                           "` (10..32: a couple of cycles of at most 5 frames each)"));
  if (out.empty() || std::none_of(out.begin(), out.end(), [](const Finding& f) { return f.level != Level::Ok; }))
    out.push_back(ok(check, name + " up" + (s.bitrate ? ", " + std::to_string(*s.bitrate) + " bit/s" : "") +
                                ", txqueuelen " + std::to_string(s.txqueuelen) +
                                (s.can_state.empty() ? "" : ", " + s.can_state)));
  return out;
}

Lateness lateness_stats(std::vector<double>& v) {
  Lateness l;
  l.samples = static_cast<int64_t>(v.size());
  if (v.empty()) return l;
  auto rank = [&](double p) {  // nearest rank
    const size_t k = static_cast<size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    const size_t i = std::min(k, v.size() - 1);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
    return v[i];
  };
  l.p50 = rank(0.5);
  l.p99 = rank(0.99);
  l.max = *std::max_element(v.begin(), v.end());
  return l;
}

Finding judge_can_margin(const Lateness& l, double tpdo_timeout_s, bool emulated) {
  const std::string check = "CAN silence margin";
  char what[200];
  std::snprintf(what, sizeof what, "worst wake-up lateness %s against the drives' TPDO silence limit %s (%.0f %%)",
                us(l.max).c_str(), us(tpdo_timeout_s).c_str(), 100 * l.max / tpdo_timeout_s);
  const std::string who = emulated ? "on the emulated arm the emulator is a process of this PC: a stall here faults "
                                     "a drive that is not there (\"no TPDO1 for … ms\")"
                                   : "a master this late sees the drives' answers late and faults them";
  const std::string advice =
      "free the PC (stop builds and other heavy work), or raise tpdo_timeout_ms in can.yaml "
      "only as far as the arm may run on a stale command; " +
      who;
  if (l.samples == 0) return warn(check, "no wake-up measured", "run again with --seconds 10");
  if (l.max >= tpdo_timeout_s) return fail(check, what, advice);
  if (l.max > tpdo_timeout_s / 2) return warn(check, what, advice);
  return ok(check, what);
}

Finding judge_wakeup_lateness(const Lateness& l, double period_s, bool fifo, double seconds) {
  const std::string check = "1 kHz wake-up lateness";
  char head[160];
  std::snprintf(head, sizeof head, "%.0f s, %lld wake-ups%s: p50 %s, p99 %s, max %s (cycle %s)", seconds,
                static_cast<long long>(l.samples), fifo ? " at SCHED_FIFO 80" : " (ordinary scheduling)",
                us(l.p50).c_str(), us(l.p99).c_str(), us(l.max).c_str(), us(period_s).c_str());
  const std::string what = head;
  const std::string advice =
      std::string(fifo ? "" : "allow SCHED_FIFO (above) and measure again; ") +
      "a PREEMPT_RT kernel, the performance governor and an isolated core (above) remove most lateness; stop "
      "builds and other heavy work on this PC while the arm moves";
  if (l.samples == 0) return fail(check, "no wake-up measured", "run again with --seconds 10");
  if (l.max > period_s) return fail(check, what + ": a wake-up later than one whole cycle (a missed cycle)", advice);
  if (l.max > period_s / 2 || l.p99 > period_s / 10)
    return warn(check, what + ": within the cycle, but with little margin for the cycle's work", advice);
  return ok(check, what);
}

}  // namespace torquelab::cli::doctor
