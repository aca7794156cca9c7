// `torquelab doctor`'s rules alone (tools/torquelab/doctor_rules.h): one rule per test, values in,
// verdict and advice out. The expectations come from the rule's contract in the header (and from
// the kernel's documented formats: /proc/net/route, errno values), not from running the code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>

#include "torquelab/doctor_rules.h"

using namespace torquelab::cli::doctor;

namespace {

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// ---- real time ----

TEST(DoctorRt, FifoGrantedIsOk) {
  RtProbe p;
  p.fifo_ok = true;
  p.rtprio_limit = 99;
  EXPECT_EQ(judge_rt_scheduling(p).level, Level::Ok);
}

TEST(DoctorRt, FifoRefusedForAUserFailsAndNamesTheLimitsFile) {
  RtProbe p;
  p.fifo_ok = false;
  p.fifo_errno = EPERM;
  p.rtprio_limit = 0;
  const Finding f = judge_rt_scheduling(p);
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "RLIMIT_RTPRIO 0")) << f.what;
  EXPECT_TRUE(has(f.advice, "/etc/security/limits.d/")) << f.advice;
  EXPECT_TRUE(has(f.advice, "rtprio")) << f.advice;
}

TEST(DoctorRt, FifoRefusedForRootPointsAtTheContainer) {
  RtProbe p;
  p.fifo_ok = false;
  p.fifo_errno = EPERM;
  p.root = true;
  const Finding f = judge_rt_scheduling(p);
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.advice, "CAP_SYS_NICE")) << f.advice;
}

TEST(DoctorMemlock, RefusedFails) {
  MemlockProbe p;
  p.mlockall_ok = false;
  p.mlockall_errno = ENOMEM;
  p.limit_bytes = 8 << 20;
  const Finding f = judge_memory_lock(p);
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "8 MiB")) << f.what;
  EXPECT_TRUE(has(f.advice, "memlock unlimited")) << f.advice;
}

TEST(DoctorMemlock, AllowedUnderASmallLimitWarns) {
  MemlockProbe p;
  p.mlockall_ok = true;
  p.limit_bytes = 64 << 20;  // below kMemlockComfortable
  EXPECT_EQ(judge_memory_lock(p).level, Level::Warn);
}

TEST(DoctorMemlock, UnlimitedOrRootIsOk) {
  MemlockProbe p;
  p.mlockall_ok = true;
  p.limit_bytes = -1;
  EXPECT_EQ(judge_memory_lock(p).level, Level::Ok);
  p.limit_bytes = 8 << 20;
  p.root = true;  // CAP_IPC_LOCK: the limit does not bind
  EXPECT_EQ(judge_memory_lock(p).level, Level::Ok);
}

// ---- kernel, CPU ----

TEST(DoctorKernel, RealtimeFlagIsOk) {
  KernelInfo k;
  k.realtime_flag = "1";
  k.release = "6.1.0-27-rt-amd64";
  k.version = "#1 SMP PREEMPT_RT Debian 6.1.115-1";
  EXPECT_EQ(judge_kernel(k).level, Level::Ok);
}

TEST(DoctorKernel, PreemptDynamicWarnsAndNamesTheDebianRtKernel) {
  KernelInfo k;  // no /sys/kernel/realtime, as on this VM
  k.release = "6.1.0-27-amd64";
  k.version = "#1 SMP PREEMPT_DYNAMIC Debian 6.1.115-1";
  const Finding f = judge_kernel(k);
  EXPECT_EQ(f.level, Level::Warn);
  EXPECT_TRUE(has(f.what, "PREEMPT_DYNAMIC")) << f.what;
  EXPECT_TRUE(has(f.advice, "linux-image-rt-amd64")) << f.advice;
}

TEST(DoctorKernel, NoPreemptionWarns) {
  KernelInfo k;
  k.realtime_flag = "0";
  k.version = "#1 SMP";
  const Finding f = judge_kernel(k);
  EXPECT_EQ(f.level, Level::Warn);
  EXPECT_TRUE(has(f.what, "PREEMPT_NONE")) << f.what;
}

TEST(DoctorGovernor, PerformanceEverywhereIsOk) {
  EXPECT_EQ(judge_cpu_governor({{0, "performance"}, {1, "performance"}}).level, Level::Ok);
}

TEST(DoctorGovernor, PowersaveOnOneCpuWarnsNamingIt) {
  const Finding f = judge_cpu_governor({{0, "performance"}, {1, "powersave"}});
  EXPECT_EQ(f.level, Level::Warn);
  EXPECT_TRUE(has(f.what, "powersave on cpu1")) << f.what;
  EXPECT_TRUE(has(f.advice, "cpupower frequency-set -g performance")) << f.advice;
}

TEST(DoctorGovernor, NoCpufreqIsOk) { EXPECT_EQ(judge_cpu_governor({}).level, Level::Ok); }

TEST(DoctorIsolated, NoneWarnsWithTheKernelParameters) {
  const Finding f = judge_isolated_cores("\n", 4);
  EXPECT_EQ(f.level, Level::Warn);
  EXPECT_TRUE(has(f.advice, "isolcpus=3")) << f.advice;  // the last core
}

TEST(DoctorIsolated, SomeIsOk) {
  const Finding f = judge_isolated_cores("2-3\n", 4);
  EXPECT_EQ(f.level, Level::Ok);
  EXPECT_TRUE(has(f.what, "2-3")) << f.what;
}

// ---- LCM ----

TEST(DoctorLcm, ParsesTheDefaultUrl) {
  const LcmUrl u = parse_lcm_url("");
  EXPECT_EQ(u.error, "");
  EXPECT_EQ(u.provider, "udpm");
  EXPECT_EQ(u.address, "239.255.76.67");
  EXPECT_EQ(u.port, 7667);
  EXPECT_EQ(u.ttl, 0);
}

TEST(DoctorLcm, ParsesPortAndTtl) {
  const LcmUrl u = parse_lcm_url("udpm://239.255.76.67:7995?ttl=1");
  EXPECT_EQ(u.error, "");
  EXPECT_EQ(u.port, 7995);
  EXPECT_EQ(u.ttl, 1);
}

TEST(DoctorLcm, TtlZeroIsOkAndSaysHostOnly) {
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  const Finding f = judge_lcm_url(url, parse_lcm_url(url));
  EXPECT_EQ(f.level, Level::Ok);
  EXPECT_TRUE(has(f.what, "host only")) << f.what;
}

TEST(DoctorLcm, TtlAboveOneWarns) {
  const std::string url = "udpm://239.255.76.67:7667?ttl=4";
  EXPECT_EQ(judge_lcm_url(url, parse_lcm_url(url)).level, Level::Warn);
}

TEST(DoctorLcm, ABadUrlFailsNamingThePart) {
  const std::string url = "udpm://239.255.76.67:port?ttl=0";
  const Finding f = judge_lcm_url(url, parse_lcm_url(url));
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "port 'port'")) << f.what;
}

TEST(DoctorLcm, AUnicastAddressFails) {
  const std::string url = "udpm://192.168.1.10:7667?ttl=0";
  EXPECT_EQ(judge_lcm_url(url, parse_lcm_url(url)).level, Level::Fail);
}

// /proc/net/route as the kernel writes it: addresses in network byte order, printed as a
// little-endian 32-bit hex word (192.0.2.0 → 000200C0).
const char* kRoutes =
    "Iface\tDestination\tGateway \tFlags\tRefCnt\tUse\tMetric\tMask\t\tMTU\tWindow\tIRTT\n"
    "eth0\t00000000\t010200C0\t0003\t0\t0\t0\t00000000\t0\t0\t0\n"
    "eth0\t000200C0\t00000000\t0001\t0\t0\t0\t00FFFFFF\t0\t0\t0\n"
    "lo\t000000E0\t00000000\t0001\t0\t0\t0\t000000F0\t0\t0\t0\n";

TEST(DoctorRoute, ParsesProcNetRoute) {
  const auto r = parse_proc_net_route(kRoutes);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[1].iface, "eth0");
  EXPECT_EQ(r[1].destination, (192u << 24) | (0u << 16) | (2u << 8));
  EXPECT_EQ(r[1].mask, 0xFFFFFF00u);
  EXPECT_EQ(r[2].destination, 224u << 24);
  EXPECT_EQ(r[2].mask, 0xF0000000u);
}

TEST(DoctorRoute, TheMulticastRouteWinsOverTheDefault) {
  const Finding f = judge_multicast_route(parse_proc_net_route(kRoutes), "239.255.76.67");
  EXPECT_EQ(f.level, Level::Ok);
  EXPECT_TRUE(has(f.what, "lo (route 224.0.0.0/4")) << f.what;
}

TEST(DoctorRoute, TheDefaultRouteCarriesItWhenThereIsNoOther) {
  std::string text = kRoutes;
  text = text.substr(0, text.rfind("lo\t"));
  const Finding f = judge_multicast_route(parse_proc_net_route(text), "239.255.76.67");
  EXPECT_EQ(f.level, Level::Ok);
  EXPECT_TRUE(has(f.what, "eth0")) << f.what;
  EXPECT_TRUE(has(f.what, "default route")) << f.what;
}

TEST(DoctorRoute, NoRouteFailsWithTheCommandToAddOne) {
  const std::string text =
      "Iface\tDestination\tGateway \tFlags\tRefCnt\tUse\tMetric\tMask\t\tMTU\tWindow\tIRTT\n"
      "eth0\t000200C0\t00000000\t0001\t0\t0\t0\t00FFFFFF\t0\t0\t0\n";
  const Finding f = judge_multicast_route(parse_proc_net_route(text), "239.255.76.67");
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "Network is unreachable")) << f.what;
  EXPECT_TRUE(has(f.advice, "ip route add 224.0.0.0/4 dev lo")) << f.advice;
}

TEST(DoctorRoute, ARouteThatIsDownDoesNotCount) {
  const std::string text =
      "Iface\tDestination\tGateway \tFlags\tRefCnt\tUse\tMetric\tMask\t\tMTU\tWindow\tIRTT\n"
      "lo\t000000E0\t00000000\t0000\t0\t0\t0\t000000F0\t0\t0\t0\n";  // no RTF_UP
  EXPECT_EQ(judge_multicast_route(parse_proc_net_route(text), "239.255.76.67").level, Level::Fail);
}

TEST(DoctorLcm, ALoopbackThatNeverArrivesFails) {
  EXPECT_EQ(judge_lcm_loopback("udpm://239.255.76.67:7995?ttl=0", true, false, 0.5).level, Level::Fail);
  EXPECT_EQ(judge_lcm_loopback("udpm://239.255.76.67:7995?ttl=0", false, false, 0.5).level, Level::Fail);
  EXPECT_EQ(judge_lcm_loopback("udpm://239.255.76.67:7995?ttl=0", true, true, 0.5).level, Level::Ok);
}

// ---- CAN ----

TEST(DoctorCan, NoKernelCanFailsSayingSo) {
  const Finding f = judge_socketcan(EAFNOSUPPORT);
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "no SocketCAN")) << f.what;
  EXPECT_TRUE(has(f.what, "EAFNOSUPPORT")) << f.what;
  EXPECT_TRUE(has(f.advice, "--emulate")) << f.advice;
}

TEST(DoctorCan, AnAbsentInterfaceFailsNamingItAndWhatToDo) {
  const auto f = judge_can_bus("can2", "socketcan", 1000000, CanInterface{});
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Fail);
  EXPECT_TRUE(has(f[0].check, "can2")) << f[0].check;
  EXPECT_TRUE(has(f[0].what, "/sys/class/net/can2")) << f[0].what;
  EXPECT_TRUE(has(f[0].advice, "ip link set can2 type can bitrate 1000000")) << f[0].advice;
}

CanInterface healthy() {
  CanInterface c;
  c.present = true;
  c.arp_type = 280;
  c.up = true;
  c.operstate = "up";
  c.link_kind = "can";
  c.bitrate = 1000000;
  c.can_state = "ERROR-ACTIVE";
  c.txqueuelen = 16;
  return c;
}

TEST(DoctorCan, AHealthyBusIsOk) {
  const auto f = judge_can_bus("can0", "socketcan", 1000000, healthy());
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Ok);
}

TEST(DoctorCan, ADownInterfaceFails) {
  CanInterface c = healthy();
  c.up = false;
  c.operstate = "down";
  const auto f = judge_can_bus("can0", "socketcan", 1000000, c);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Fail);
  EXPECT_TRUE(has(f[0].advice, "ip link set can0")) << f[0].advice;
}

TEST(DoctorCan, AnotherBitrateThanCanYamlFails) {
  CanInterface c = healthy();
  c.bitrate = 500000;
  const auto f = judge_can_bus("can0", "socketcan", 1000000, c);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Fail);
  EXPECT_TRUE(has(f[0].what, "500000")) << f[0].what;
  EXPECT_TRUE(has(f[0].what, "1000000")) << f[0].what;
}

// txqueuelen 10..32 (issue 25 item 14): the master's port drops a frame the kernel refuses
// (ENOBUFS) instead of queueing it, and sends at most 5 frames per bus and cycle. 10 (the
// kernel's default for CAN interfaces) and 32 are fine; 5 overflows on one burst plus a
// stalled cycle; 1000 keeps ≈ 240 ms of stale RPDOs at 1 Mbit/s behind a bus error.
TEST(DoctorCan, TxQueueOutside10To32WarnsWithTheReason) {
  for (int64_t ok_len : {10, 32}) {
    CanInterface c = healthy();
    c.txqueuelen = ok_len;
    const auto f = judge_can_bus("can0", "socketcan", 1000000, c);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(f[0].level, Level::Ok) << ok_len << ": " << f[0].what;
  }
  CanInterface small = healthy();
  small.txqueuelen = 5;
  auto f = judge_can_bus("can0", "socketcan", 1000000, small);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Warn);
  EXPECT_TRUE(has(f[0].advice, "txqueuelen 16")) << f[0].advice;
  EXPECT_TRUE(has(f[0].what, "5 frames")) << f[0].what;
  CanInterface big = healthy();
  big.txqueuelen = 1000;
  f = judge_can_bus("can0", "socketcan", 1000000, big);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Warn);
  EXPECT_TRUE(has(f[0].what, "stale")) << f[0].what;
  EXPECT_TRUE(has(f[0].what, "240 ms")) << f[0].what;
  EXPECT_TRUE(has(f[0].advice, "txqueuelen 16")) << f[0].advice;
  EXPECT_FALSE(has(f[0].advice, "txqueuelen 1000")) << f[0].advice;
}

TEST(DoctorCan, BusOffFails) {
  CanInterface c = healthy();
  c.can_state = "BUS-OFF";
  const auto f = judge_can_bus("can0", "socketcan", 1000000, c);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Fail);
}

TEST(DoctorCan, NotACanInterfaceFails) {
  CanInterface c = healthy();
  c.arp_type = 1;  // ARPHRD_ETHER
  const auto f = judge_can_bus("eth0", "socketcan", 1000000, c);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Fail);
  EXPECT_TRUE(has(f[0].what, "280")) << f[0].what;
}

TEST(DoctorCan, AHubBusHasNothingToCheck) {
  const auto f = judge_can_bus("can0", "hub", 1000000, CanInterface{});
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0].level, Level::Ok);
}

// ---- pacing ----

TEST(DoctorLateness, PercentilesAreNearestRank) {
  std::vector<double> v;
  for (int i = 1; i <= 1000; ++i) v.push_back(i * 1e-6);  // 1..1000 µs, shuffled order does not matter
  std::reverse(v.begin(), v.end());
  const Lateness l = lateness_stats(v);
  EXPECT_EQ(l.samples, 1000);
  EXPECT_DOUBLE_EQ(l.p50, 500e-6);  // rank ceil(0.5·1000) = 500
  EXPECT_DOUBLE_EQ(l.p99, 990e-6);  // rank 990
  EXPECT_DOUBLE_EQ(l.max, 1000e-6);
}

TEST(DoctorLateness, SmallLatenessIsOk) {
  EXPECT_EQ(judge_wakeup_lateness({10000, 40e-6, 90e-6, 300e-6}, 1e-3, true, 10).level, Level::Ok);
}

TEST(DoctorLateness, AWakeUpLaterThanACycleFails) {
  const Finding f = judge_wakeup_lateness({10000, 40e-6, 90e-6, 1.5e-3}, 1e-3, true, 10);
  EXPECT_EQ(f.level, Level::Fail);
  EXPECT_TRUE(has(f.what, "max 1500 us")) << f.what;
}

TEST(DoctorLateness, MoreThanHalfACycleWarns) {
  EXPECT_EQ(judge_wakeup_lateness({10000, 40e-6, 90e-6, 0.7e-3}, 1e-3, true, 10).level, Level::Warn);
}

// The margin to the drives' TPDO silence limit (issue: a first real-time CAN start beside another
// stack faulted on "no TPDO1 for 10.6 ms (limit 10.0 ms)" with nothing to say the PC was the cause).
TEST(DoctorCanMargin, TheWorstLatenessAgainstTheTpdoSilenceLimit) {
  EXPECT_EQ(judge_can_margin({10000, 40e-6, 90e-6, 3e-3}, 10e-3, false).level, Level::Ok);
  const Finding warn = judge_can_margin({10000, 40e-6, 90e-6, 6e-3}, 10e-3, true);
  EXPECT_EQ(warn.level, Level::Warn);
  EXPECT_TRUE(has(warn.what, "(60 %)")) << warn.what;
  EXPECT_TRUE(has(warn.advice, "emulated arm")) << warn.advice;
  const Finding fail = judge_can_margin({10000, 40e-6, 90e-6, 10.6e-3}, 10e-3, true);
  EXPECT_EQ(fail.level, Level::Fail);
  EXPECT_TRUE(has(fail.what, "10600 us")) << fail.what;
}

TEST(DoctorLateness, AHighP99Warns) {
  EXPECT_EQ(judge_wakeup_lateness({10000, 40e-6, 150e-6, 0.3e-3}, 1e-3, true, 10).level, Level::Warn);
}

TEST(DoctorLateness, WithoutFifoTheAdviceSaysToAllowIt) {
  const Finding f = judge_wakeup_lateness({10000, 40e-6, 150e-6, 0.3e-3}, 1e-3, false, 10);
  EXPECT_TRUE(has(f.advice, "allow SCHED_FIFO")) << f.advice;
}

TEST(DoctorExit, AnyFailMakesItOne) {
  EXPECT_EQ(exit_code({{Level::Ok, "a", "", ""}, {Level::Warn, "b", "", ""}}), 0);
  EXPECT_EQ(exit_code({{Level::Ok, "a", "", ""}, {Level::Fail, "b", "", ""}}), 1);
}

}  // namespace
