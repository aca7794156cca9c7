// `torquelab doctor`'s judging rules: what was read from the PC (values in, no I/O here) →
// ok / warn / fail with what to do. cmd_doctor.cpp reads /sys, /proc and probes the system
// around them; tests/tools/test_doctor_rules.cpp checks one rule per test.
//
// Levels: fail = the arm should not move on this PC as it is (exit code 1); warn = it will run,
// with a risk the advice removes; ok = nothing to do. The thresholds, and why:
//  - real-time scheduling: the HAL runs its loop at SCHED_FIFO 80 and the supervisor may use
//    70; without it any ordinary process delays a cycle → fail.
//  - memory locking: the HAL calls mlockall(MCL_CURRENT|MCL_FUTURE); refused → a page fault can
//    stall a cycle → fail; allowed but under a finite RLIMIT_MEMLOCK → later allocations of the
//    locked process fail when they pass the limit → warn below kMemlockComfortable.
//  - kernel: not PREEMPT_RT → warn (docs/programs.md, "Scheduling": stalls of 10 ms were measured on
//    PREEMPT_NONE, above 20 ms the drives' master watch stops the arm: safe, not usable).
//  - CPU governor other than performance → warn (frequency ramps add latency).
//  - no isolated core → warn (the HAL shares its core).
//  - LCM: an unparsable URL or a provider other than udpm → fail/warn; ttl=0 is host-only (ok),
//    ttl=1 reaches the LAN (ok, said), ttl>1 crosses routers (warn); no route that covers the
//    multicast group → fail (LCM's send fails with "Network is unreachable").
//  - CAN: no kernel SocketCAN, an absent or down interface, a bitrate other than can.yaml's, a
//    bus-off controller → fail; a txqueuelen outside 10-32 (a stale command should be dropped, not
//    queued; the per-cycle burst is at most 5 frames a bus) or error-passive → warn.
//  - 1 kHz wake-up lateness (clock_nanosleep TIMER_ABSTIME, the HAL's own pacer): max beyond one
//    period = a cycle missed in the measurement → fail; max beyond half a period or p99 beyond a
//    tenth → warn.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace torquelab::cli::doctor {

enum class Level { Ok, Warn, Fail };
const char* to_string(Level l);  // "ok", "warn", "fail"

struct Finding {
  Level level = Level::Ok;
  std::string check;   // e.g. "real-time scheduling"
  std::string what;    // what was found, with the values
  std::string advice;  // what to do; "" when ok
};

/// 1 when any finding fails, else 0.
int exit_code(const std::vector<Finding>& findings);

// ---- real time ----
struct RtProbe {
  bool fifo_ok = false;      // a thread got SCHED_FIFO at `priority`
  int fifo_errno = 0;        // why not
  int priority = 80;         // the HAL's
  int64_t rtprio_limit = 0;  // RLIMIT_RTPRIO soft limit, -1 = unlimited
  bool root = false;         // effective uid 0
};
Finding judge_rt_scheduling(const RtProbe& p);

/// RLIMIT_MEMLOCK above which a locked HAL has room to spare (its resident size is ~100 MiB).
constexpr int64_t kMemlockComfortable = int64_t(1) << 30;
struct MemlockProbe {
  bool mlockall_ok = false;  // mlockall(MCL_CURRENT|MCL_FUTURE) succeeded (then undone)
  int mlockall_errno = 0;
  int64_t limit_bytes = 0;  // RLIMIT_MEMLOCK soft limit, -1 = unlimited
  bool root = false;        // root (CAP_IPC_LOCK) is not bound by the limit
};
Finding judge_memory_lock(const MemlockProbe& p);

struct KernelInfo {
  std::optional<std::string> realtime_flag;  // /sys/kernel/realtime ("1" on PREEMPT_RT), nullopt if absent
  std::string release;                       // uname -r
  std::string version;                       // uname -v (names PREEMPT_RT / PREEMPT_DYNAMIC / PREEMPT)
};
Finding judge_kernel(const KernelInfo& k);

/// cpu index → scaling_governor; empty when /sys/devices/system/cpu/cpu*/cpufreq is absent.
Finding judge_cpu_governor(const std::map<int, std::string>& governors);

/// `isolated`: /sys/devices/system/cpu/isolated ("" or a list like "2-3"); `cpus`: online CPUs.
Finding judge_isolated_cores(const std::string& isolated, int cpus);

// ---- LCM ----
struct LcmUrl {
  std::string provider;  // "udpm", "memq", "file", ...
  std::string address;   // udpm: the multicast group, e.g. 239.255.76.67
  int port = 0;
  int ttl = 0;        // udpm: LCM's default is 0
  std::string error;  // "" when the URL parsed
};
/// Parses an LCM URL ("udpm://239.255.76.67:7667?ttl=0"; "" = LCM's default, that URL).
LcmUrl parse_lcm_url(const std::string& url);
Finding judge_lcm_url(const std::string& url, const LcmUrl& u);

struct Route {
  std::string iface;
  uint32_t destination = 0, mask = 0;  // host byte order
};
/// The routes of /proc/net/route's text (up routes only; its addresses are little-endian hex).
std::vector<Route> parse_proc_net_route(const std::string& text);
/// Host byte order address of "a.b.c.d", nullopt if not one.
std::optional<uint32_t> parse_ipv4(const std::string& dotted);
/// Whether a route covers `group` (longest prefix: the interface it leaves on).
Finding judge_multicast_route(const std::vector<Route>& routes, const std::string& group);
/// The loop-back self-test: a message published on the URL came back to this process.
Finding judge_lcm_loopback(const std::string& url, bool initialised, bool received, double wait_s);

// ---- CAN ----
/// socket(PF_CAN, SOCK_RAW, CAN_RAW): 0 = it worked, else its errno (EAFNOSUPPORT: no kernel CAN).
Finding judge_socketcan(int socket_errno);

struct CanInterface {
  bool present = false;  // /sys/class/net/<name> exists
  int arp_type = 0;      // /sys/class/net/<name>/type: 280 = ARPHRD_CAN
  bool up = false;       // IFF_UP in flags
  std::string operstate;
  std::string link_kind;           // "can", "vcan", ... (ip -details: linkinfo.info_kind), "" unknown
  std::optional<int64_t> bitrate;  // bit/s (ip -details: bittiming.bitrate); nullopt = not readable
  std::string can_state;           // "ERROR-ACTIVE", "ERROR-PASSIVE", "BUS-OFF", ... "" unknown
  int64_t txqueuelen = 0;          // /sys/class/net/<name>/tx_queue_len
};
/// One bus of can.yaml (`kind` socketcan or hub, `bitrate` bit/s) against what the PC shows.
std::vector<Finding> judge_can_bus(const std::string& name, const std::string& kind, int64_t bitrate,
                                   const CanInterface& seen);

// ---- pacing ----
struct Lateness {
  int64_t samples = 0;
  double p50 = 0, p99 = 0, max = 0;  // s, wake-up − deadline
};
/// Percentiles (nearest rank) of `lateness_s`; reorders it.
Lateness lateness_stats(std::vector<double>& lateness_s);
/// `fifo`: whether the measuring thread ran at SCHED_FIFO (as the HAL would).
Finding judge_wakeup_lateness(const Lateness& l, double period_s, bool fifo, double seconds);
/// With a can.yaml: the margin between the worst wake-up lateness and the drives' TPDO silence
/// limit (can.yaml tpdo_timeout_ms), beyond which the master faults the drive. `emulated`: the
/// buses are the emulator's hubs, where the late party is this PC, not a drive. Warn above half
/// the limit, fail at the limit.
Finding judge_can_margin(const Lateness& l, double tpdo_timeout_s, bool emulated);

}  // namespace torquelab::cli::doctor
