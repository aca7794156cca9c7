// Writes the seed corpora of the fuzz targets: `fuzz_seeds DIR` fills DIR/<target>/ (the
// committed seeds are tests/fuzz/corpus/, made with this program). Seeds are real inputs: the
// LCM messages the stack sends in the demo tour (iiwa14 at home, its goals, requests and
// statuses, encoded by the lcm-gen'd types), golden CAN frames of the codec tests (
// docs/canopen.md), and the shipped robot.yaml, can.yaml and experiment files, copied.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <span>
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "robots/description/robot.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace {
namespace fs = std::filesystem;
using torquelab::fuzz::Output;

fs::path g_dir;

void write(const std::string& target, std::string name, const std::vector<uint8_t>& bytes) {
  for (char& c : name)
    if (c == '#') c = '_';
  const fs::path d = g_dir / target;
  fs::create_directories(d);
  std::ofstream(d / name, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

template <class T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> b(m.getEncodedSize());
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

/// One record of the LCM targets: [kind][flags][u16 size][bytes].
template <class T>
Output& lcm_record(Output& o, uint8_t kind, uint8_t flags, const T& m) {
  const auto b = encode(m);
  return o.u8(kind).u8(flags).u16(static_cast<uint16_t>(b.size())).raw(b);
}

/// can-utils text "ID#DATA" (11-bit IDs) as a frame.
can_frame frame(const std::string& text) {
  can_frame f{};
  const size_t hash = text.find('#');
  f.can_id = static_cast<canid_t>(std::stoul(text.substr(0, hash), nullptr, 16));
  const std::string data = text.substr(hash + 1);
  f.len = static_cast<uint8_t>(data.size() / 2);
  for (size_t i = 0; i < f.len; ++i) f.data[i] = static_cast<uint8_t>(std::stoul(data.substr(2 * i, 2), nullptr, 16));
  return f;
}

void copy_files(const std::string& target, const std::vector<std::string>& files) {
  const fs::path d = g_dir / target;
  fs::create_directories(d);
  for (const std::string& f : files) {
    const fs::path src = fs::path(TORQUELAB_SOURCE_DIR) / f;
    std::string name = f;
    for (char& c : name)
      if (c == '/') c = '_';
    fs::copy_file(src, d / name, fs::copy_options::overwrite_existing);
  }
}

void canopen_seeds() {
  // Selector byte = the codec (fuzz_canopen.cpp), then its parameters and frames.
  const char* heartbeats[] = {"705#7F", "705#05", "705#00", "705#85", "77F#04"};
  for (const char* h : heartbeats)
    write("fuzz_canopen", std::string("heartbeat_") + h, Output().u8(0).frame(frame(h)).bytes());
  write("fuzz_canopen", "nmt_start_5", Output().u8(1).u8(0).u8(5).u32(0x585).bytes());
  struct Sdo {
    int node;
    uint16_t index;
    uint8_t sub, mode;
    uint32_t bits;
    const char* reply;
  };
  // mode bit 0: upload; upload: (mode >> 1) = expected size; download: (mode >> 1) % 4 + 1 = size.
  const Sdo sdos[] = {
      {2, 0x1018, 1, 1, 0, "582#4318100104000000"},          {2, 0x1017, 0, 2, 4000, "582#6017100000000000"},
      {5, 0x6041, 0, 5, 0, "585#4B41600037020000"},          {5, 0x6061, 0, 3, 0, "585#4F6160000A000000"},
      {5, 0x6076, 0, 9, 0, "585#4376600080020000"},          {5, 0x6060, 0, 0, 10, "585#8060600011000906"},
      {5, 0x1A00, 1, 6, 0x60410010, "585#80001A0122000008"}, {5, 0x6064, 0, 9, 0, "585#4164600004000000"}};
  int k = 0;
  for (const Sdo& s : sdos) {
    Output o;
    o.u8(2).u8(static_cast<uint8_t>(s.node - 1)).u16(s.index).u8(s.sub).u8(s.mode).u32(s.bits).frame(frame(s.reply));
    o.u32(0x05040000).u32(300'000'000).u8(0).frame(frame(s.reply));
    write("fuzz_canopen", "sdo_" + std::to_string(k++), o.bytes());
  }
  // TPDO1 of the CST drive: statusword u16, position i32, torque i16 (tests/can/canopen/test_pdo.cpp).
  {
    Output o;
    o.u8(3)
        .u8(3)
        .u32(0x60410010)
        .u8(0)
        .u32(0x60640020)
        .u8(1)
        .u32(0x60770010)
        .u8(1)
        .frame(frame("185#3702C01DFEFFD6FF"));
    write("fuzz_canopen", "pdo_tpdo1", o.bytes());
    Output r;
    r.u8(3).u8(2).u32(0x60400010).u8(0).u32(0x60710010).u8(1).frame(frame("205#0F00F401"));
    write("fuzz_canopen", "pdo_rpdo1", r.bytes());
  }
  const char* emcys[] = {"085#1023010000000000", "085#3081110000000000", "085#0000000000000000", "085#103201"};
  k = 0;
  for (const char* e : emcys)
    write("fuzz_canopen", "emcy_" + std::to_string(k++), Output().u8(4).frame(frame(e)).u16(0x8130).u8(0x11).bytes());
  // CiA 402: statusword, transition, options, then a walk to operation enabled and a fault.
  {
    Output o;
    o.u8(5).u16(0x0250).u8(2).u8(2).u8(0);
    for (int i = 0; i < 6; ++i) o.u8(30);  // next_controlword toward OperationEnabled (30 % 3 == 0)
    o.u8(3).u16(0x4210).u8(0);
    for (int i = 0; i < 6; ++i) o.u8(30);
    write("fuzz_canopen", "cia402_walk", o.bytes());
  }
  // ATI Net CAN OEM replies (tests/can/canopen/test_ati_ft.cpp), base 0x68.
  {
    Output o;
    o.u8(6)
        .u8(0x68)
        .frame(frame("680#00000123FFFE03E8"))
        .frame(frame("682#3F800000BF800000"))
        .frame(frame("683#3F0000003E800000"));
    for (int i = 0; i < 36; ++i) o.u16(i % 7 == 0 ? 256 : 0);
    o.u16(32).u16(1000).u8(1).u8(0).frame(frame("680#00000123FFFE03E8")).u8(0).frame(frame("681#FB2E00007FFF"));
    write("fuzz_canopen", "ati_sample", o.bytes());
    write("fuzz_canopen", "ati_counts", Output().u8(6).u8(0x68).frame(frame("687#000F4240000F4240")).bytes());
    write("fuzz_canopen", "ati_units", Output().u8(6).u8(0x68).frame(frame("688#0203")).bytes());
  }
  // CST units: 1 N·m at 640 mNm rated; position 2^16 increments per rev, gear 100; rpm unit.
  write("fuzz_canopen", "units",
        Output()
            .u8(7)
            .f64(640)
            .f64(1.0)
            .u16(3000)
            .u32(100)
            .u32(65535)
            .u16(1584)
            .u32(123456)
            .u32(1000)
            .u32(0)
            .u32(0x00B44700)
            .bytes());
  // Bus budget: 1 Mbit/s, 1 ms, 3 CST drives (RPDO 2+2+... bytes) and the F/T sensor.
  {
    Output o;
    o.u8(8).u64(1'000'000).u64(1'000'000).u8(0).u8(1).u8(80).u8(3);
    for (int i = 0; i < 3; ++i) o.u8(1).u8(4).u8(1).u8(8);
    write("fuzz_canopen", "budget_3_drives", o.bytes());
  }
  write("fuzz_canopen", "to_string", Output().u8(9).frame(frame("605#2F6060000A000000")).bytes());
}

void hub_seeds() {
  // Filters: one {0, 0} (all data frames), mode any, error mask 0, no recv-own; then records.
  Output o;
  o.u8(1).u32(0).u32(0).u8(0).u32(0).u8(0).u8(4);
  const can_frame sync = frame("080#"), tpdo = frame("185#3702C01DFEFFD6FF");
  o.u8(0).u8(CAN_MTU).raw(std::span(reinterpret_cast<const uint8_t*>(&sync), sizeof sync));  // a raw record
  o.u8(1).frame(tpdo);                                                                       // through HubPort
  o.u8(0).u8(8).u64(0);  // an 8-byte record: malformed
  o.u8(1).frame(frame("701#05"));
  o.u8(5).raw(std::vector<uint8_t>{'c', 'a', 'n', '0', '1'});
  write("fuzz_can_hub", "mixed", o.bytes());
  Output f;  // a filter on 0x180 + node, SFF only
  f.u8(1).u32(0x185).u32(0x7FF | CAN_EFF_FLAG | CAN_RTR_FLAG).u8(0).u32(CAN_ERR_MASK).u8(1).u8(2);
  f.u8(1).frame(tpdo).u8(1).frame(frame("285#0000"));
  f.u8(4).raw(std::vector<uint8_t>{'b', 'u', 's', '!'});
  write("fuzz_can_hub", "filtered", f.bytes());
}

void lcm_seeds(const torquelab::RobotConfig& robot) {
  const int n = robot.num_joints();
  const std::vector<double> home = robot.home;
  // HAL: commands under the lease, requests, cycles at home.
  {
    torquelab::joint_command_t c;
    c.utime = 1'000'000;
    c.state_seq = 1;
    c.lease = 0;
    c.num_joints = n;
    c.torque.assign(n, 0.0);
    c.torque[1] = 20.0;
    torquelab::hal_request_t hold;
    hold.utime = 1'000'000;
    hold.request_id = 7;
    hold.kind = torquelab::hal_request_t::HOLD;
    hold.requester = "torquelab-supervisor";
    hold.lease = 0;
    hold.steps = 0;
    const auto cb = encode(c), hb = encode(hold);
    Output o;
    o.u8(2);
    for (int i = 0; i < n; ++i) o.f64(home[i]).f64(0).f64(0);
    o.u8(9);
    o.u8(0).u8(1).u16(static_cast<uint16_t>(cb.size())).raw(cb);
    o.u8(2);
    for (int i = 0; i < n; ++i) o.f64(home[i]).f64(0.01).f64(1);
    o.u8(9);
    o.u8(1).u8(1).u16(static_cast<uint16_t>(hb.size())).raw(hb);
    write("fuzz_hal_messages", "command_cycle_hold", o.bytes());
    hold.kind = torquelab::hal_request_t::ENABLE;
    const auto eb = encode(hold);
    write("fuzz_hal_messages", "enable", Output().u8(1).u8(1).u16(static_cast<uint16_t>(eb.size())).raw(eb).bytes());
  }
  // Supervisor: a state at home with its torques, a wrench, then every service message.
  torquelab::joint_state_t s;
  s.utime = 2'000'000;
  s.seq = 1000;
  s.num_joints = n;
  s.position = home;
  s.velocity.assign(n, 0.0);
  s.torque_measured.assign(n, 1.0);
  s.torque_applied.assign(n, 1.0);
  s.hal_state = torquelab::hal_status_t::STATE_ENABLED;
  torquelab::wrench_t w;
  w.utime = 2'000'000;
  w.seq = 1000;
  w.frame = robot.sensor_frame;
  w.force[0] = 0.1, w.force[1] = -0.2, w.force[2] = -4.9;
  w.torque[0] = w.torque[1] = w.torque[2] = 0;
  w.status = 0;
  torquelab::setpoint_t joint;
  joint.utime = 2'000'000;
  joint.request_id = 3;
  joint.kind = torquelab::setpoint_t::JOINT;
  joint.duration = 1.5;
  joint.values = {0, 0.7853981633974483, 0, -1.5707963267948966, 0, 0.7853981633974483, 0};
  joint.num_values = static_cast<int32_t>(joint.values.size());
  joint.force_mask = 0;
  torquelab::supervisor_request_t sw;
  sw.utime = 2'000'000;
  sw.request_id = 4;
  sw.kind = torquelab::supervisor_request_t::SWITCH;
  sw.controller = "joint_pd";
  sw.path = "";
  sw.blend_time = 0.2;
  sw.param_name = "";
  sw.param_value = 0;
  torquelab::hal_status_t hs;
  hs.utime = 2'000'000;
  hs.backend = "sim";
  hs.robot = robot.name;
  hs.state = torquelab::hal_status_t::STATE_ENABLED;
  hs.state_reason = "enabled by torquelab-supervisor";
  hs.lease = 12345;
  hs.lease_holder = "torquelab-supervisor";
  hs.num_joints = n;
  hs.drive_state.assign(n, int8_t{torquelab::hal_status_t::DRIVE_ENABLED});  // a copy (no storage for the constant)
  hs.drive_fault.assign(n, 0);
  hs.ft_status = 0;
  hs.cycles = hs.commands_accepted = 1000;
  hs.rejected_foreign_lease = hs.rejected_joint_count = hs.rejected_non_finite = hs.rejected_stale = 0;
  hs.rejected_not_enabled = hs.malformed_messages = hs.watchdog_trips = hs.limit_trips = 0;
  hs.torque_saturations = hs.rate_limited = hs.contact_trips = hs.overruns = 0;
  hs.period_p50_us = hs.period_p99_us = hs.period_max_us = 1000;
  hs.jitter_p99_us = 20;
  hs.cmd_latency_p50_us = hs.cmd_latency_p99_us = hs.cmd_latency_max_us = 150;
  hs.limit_joint = hs.last_error = "";
  hs.request_id = 9;
  hs.request_ok = true;
  hs.request_message = "enabled";
  hs.run_to = -1;
  hs.paused = false;
  {
    Output o;
    lcm_record(o, 1, 0, w);
    lcm_record(o, 0, 1, s);
    s.seq += 1, s.utime += 1000;
    lcm_record(o, 0, 1, s);
    lcm_record(o, 2, 0, joint);
    lcm_record(o, 3, 0, sw);
    lcm_record(o, 4, 0, hs);
    write("fuzz_supervisor_messages", "demo_messages", o.bytes());
    Output contact;  // a 41 N push on the tool: the reflex's business once a controller is in charge
    w.force[2] = -46;
    lcm_record(contact, 1, 0, w);
    lcm_record(contact, 0, 3, s);
    write("fuzz_supervisor_messages", "contact", contact.bytes());
  }
  // Goals of the demo tour, to the plugin that takes them (0 joint_pd, 1 computed_torque,
  // 2 nullspace, 3 hybrid_force_position; fuzz_goals.cpp), each followed by a few cycles.
  {
    auto goal = [](int8_t kind, std::vector<double> v, double duration, int8_t mask = 0) {
      torquelab::setpoint_t g;
      g.utime = 0;
      g.request_id = 1;
      g.kind = kind;
      g.duration = duration;
      g.values = std::move(v);
      g.num_values = static_cast<int32_t>(g.values.size());
      g.force_mask = mask;
      return g;
    };
    Output o;
    lcm_record(o, 0, 10, joint);
    lcm_record(o, 1, 10, goal(torquelab::setpoint_t::POSE, {0.55, 0.15, 0.30, 0, 0, 1, 0}, 1.5));
    lcm_record(o, 1, 10, goal(torquelab::setpoint_t::POSE_RPY, {0.58, 0, 0.148, 0, 3.141592653589793, 0}, 1.5));
    lcm_record(o, 3, 10, goal(torquelab::setpoint_t::WRENCH, {0, 0, -10, 0, 0, 0}, 0, 0x04));
    lcm_record(o, 3, 10, goal(torquelab::setpoint_t::POSE, {0.58, 0.2, 0.11, 0, 0, 1, 0}, 4));
    lcm_record(o, 2, 10, goal(torquelab::setpoint_t::POSTURE, {0, 0.7, 0.5, -1.5, 0, 0.9, 0}, 2.5));
    write("fuzz_goals", "demo_goals", o.bytes());
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_seeds DIR   (writes DIR/<target>/ seed files)\n";
    return 2;
  }
  g_dir = argv[1];
  const torquelab::RobotDescription iiwa =
      torquelab::load_robot(fs::path(TORQUELAB_SOURCE_DIR) / "robots/iiwa14/robot.yaml");
  canopen_seeds();
  hub_seeds();
  lcm_seeds(iiwa.config);
  copy_files("fuzz_robot_yaml", {"robots/iiwa14/robot.yaml", "robots/iiwa14_6dof/robot.yaml",
                                 "robots/planar2/robot.yaml", "robots/planar3/robot.yaml"});
  copy_files("fuzz_can_yaml", {"robots/iiwa14/can.yaml", "tests/can/master/data/can.yaml"});
  copy_files("fuzz_experiment", {"experiments/demo.yaml", "experiments/planar3.yaml"});
  std::cout << "fuzz_seeds: wrote " << g_dir.string() << "/<target>/\n";
  return 0;
}
