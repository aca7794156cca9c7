#include "hal/can/master/can_config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "robots/description/install_paths.h"

namespace torquelab::can::master {
namespace {

struct Ctx {
  std::string file;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw CanConfigError(file + ": key '" + key + "' " + what);
  }
};

std::string text_of(const YAML::Node& v) {
  if (v.IsScalar()) return v.Scalar();
  std::ostringstream s;
  s << v;
  return s.str();
}

void only_keys(const Ctx& c, const YAML::Node& node, const std::string& path, std::set<std::string> allowed) {
  if (!node.IsMap()) c.fail(path, "must be a mapping, got '" + text_of(node) + "'");
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) c.fail(path, "has a key that is not a plain name: '" + text_of(kv.first) + "'");
    const std::string k = kv.first.Scalar();
    if (!allowed.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      c.fail(path.empty() ? k : path + "." + k, "is not known (expected one of: " + list + ")");
    }
  }
}

template <class T>
T get(const Ctx& c, const YAML::Node& node, const std::string& path, const char* key, const char* expected) {
  const std::string full = path.empty() ? key : path + "." + key;
  const YAML::Node v = node[key];
  if (!v) c.fail(full, std::string("is missing (expected ") + expected + ")");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    c.fail(full, "= '" + text_of(v) + "': expected " + expected);
  }
}
template <class T>
T get_or(const Ctx& c, const YAML::Node& node, const std::string& path, const char* key, const char* expected,
         T fallback) {
  return node[key] ? get<T>(c, node, path, key, expected) : fallback;
}

template <class T>
void check(const Ctx& c, bool ok, const std::string& path, const char* key, T value, const char* expected) {
  if (ok) return;
  std::ostringstream s;
  s << "= " << value << ": expected " << expected;
  c.fail(path.empty() ? key : path + "." + key, s.str());
}

CanBackendConfig::Joint::Identity read_identity(const Ctx& c, const YAML::Node& node, const std::string& path,
                                                bool vendor_and_product) {
  only_keys(c, node, path, {"vendor", "product", "revision", "serial"});
  CanBackendConfig::Joint::Identity id;
  std::optional<uint32_t>* dst[4] = {&id.vendor, &id.product, &id.revision, &id.serial};
  const char* keys[4] = {"vendor", "product", "revision", "serial"};
  for (int k = 0; k < 4; ++k) {
    if (!node[keys[k]]) {
      if (vendor_and_product && k < 2) c.fail(path + "." + keys[k], "is missing (expected a 32-bit value, 0x1018)");
      continue;
    }
    const int64_t v = get<int64_t>(c, node, path, keys[k], "a 32-bit unsigned value (0x1018)");
    check(c, v >= 0 && v <= 0xFFFFFFFFLL, path, keys[k], v, "0..0xFFFFFFFF");
    *dst[k] = static_cast<uint32_t>(v);
  }
  return id;
}

}  // namespace

CanBackendConfig load_can_config(const std::filesystem::path& given) {
  // A relative path not in the working directory: the installed share/torquelab, the source tree.
  const std::filesystem::path file = install::data_file(given);
  if (!std::filesystem::exists(file))
    throw CanConfigError(given.string() + ": no such file" + install::searched(given));
  const Ctx c{file.string()};
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw CanConfigError(file.string() + ": cannot read as YAML: " + e.what());
  }
  only_keys(c, root, "",
            {"cycle_hz", "master_node", "heartbeat_timeout_ms", "drive_heartbeat_ms", "master_heartbeat_ms",
             "drive_watch_master_ms", "tpdo_timeout_ms", "sync_window_us", "rx_wait_us", "fault_reset_hold_ms",
             "velocity_estimate", "velocity_observer_hz", "buses", "joints", "ft_sensor"});
  CanBackendConfig cfg;
  cfg.cycle_hz = get<double>(c, root, "", "cycle_hz", "a rate in Hz");
  check(c, cfg.cycle_hz > 0 && std::isfinite(cfg.cycle_hz), "", "cycle_hz", cfg.cycle_hz, "> 0");
  cfg.master_node = get_or<int>(c, root, "", "master_node", "a node-id 1..127", 1);
  check(c, cfg.master_node >= 1 && cfg.master_node <= 127, "", "master_node", cfg.master_node, "1..127");
  const int hb = get_or<int>(c, root, "", "heartbeat_timeout_ms", "milliseconds", 60);
  check(c, hb > 0 && hb <= 65535, "", "heartbeat_timeout_ms", hb, "1..65535 ms");
  cfg.heartbeat_timeout_ms = static_cast<uint16_t>(hb);
  const int dhb = get_or<int>(c, root, "", "drive_heartbeat_ms", "milliseconds", 20);
  check(c, dhb > 0 && dhb < hb, "", "drive_heartbeat_ms", dhb, "1 ms .. below heartbeat_timeout_ms");
  cfg.drive_heartbeat_ms = static_cast<uint16_t>(dhb);
  const int mhb = get_or<int>(c, root, "", "master_heartbeat_ms", "milliseconds", 10);
  check(c, mhb > 0 && mhb <= 65535, "", "master_heartbeat_ms", mhb, "1..65535 ms");
  cfg.master_heartbeat_ms = static_cast<uint16_t>(mhb);
  const int watch = get_or<int>(c, root, "", "drive_watch_master_ms", "milliseconds", 30);
  const std::string watch_range = "above master_heartbeat_ms (" + std::to_string(mhb) + ") .. 65535 ms";
  check(c, watch > mhb && watch <= 65535, "", "drive_watch_master_ms", watch, watch_range.c_str());
  cfg.drive_watch_master_ms = static_cast<uint16_t>(watch);
  cfg.tpdo_timeout_ms = get_or<int64_t>(c, root, "", "tpdo_timeout_ms", "milliseconds", 10);
  check(c, cfg.tpdo_timeout_ms >= 2 && cfg.tpdo_timeout_ms <= 1000, "", "tpdo_timeout_ms", cfg.tpdo_timeout_ms,
        "2..1000 ms");
  const int64_t window = get_or<int64_t>(c, root, "", "sync_window_us", "microseconds", 0);
  check(c, window >= 0 && window <= 0xFFFFFFFFLL, "", "sync_window_us", window, "0..4294967295 us");
  cfg.sync_window_us = static_cast<uint32_t>(window);
  cfg.rx_wait_us = get_or<int64_t>(c, root, "", "rx_wait_us", "microseconds", 0);
  check(c, cfg.rx_wait_us >= 0, "", "rx_wait_us", cfg.rx_wait_us, ">= 0");
  cfg.fault_reset_hold_ms = get_or<int64_t>(c, root, "", "fault_reset_hold_ms", "milliseconds", 400);
  check(c, cfg.fault_reset_hold_ms >= 1 && cfg.fault_reset_hold_ms <= 10'000, "", "fault_reset_hold_ms",
        cfg.fault_reset_hold_ms, "1..10000 ms");
  cfg.velocity_estimate =
      get_or<std::string>(c, root, "", "velocity_estimate", "backward_difference | second_order | tracking_observer",
                          "backward_difference");
  check(c,
        cfg.velocity_estimate == "backward_difference" || cfg.velocity_estimate == "second_order" ||
            cfg.velocity_estimate == "tracking_observer",
        "", "velocity_estimate", cfg.velocity_estimate, "backward_difference | second_order | tracking_observer");
  cfg.velocity_observer_hz = get_or<double>(c, root, "", "velocity_observer_hz", "hertz", 40.0);
  check(c,
        std::isfinite(cfg.velocity_observer_hz) && cfg.velocity_observer_hz > 0 &&
            cfg.velocity_observer_hz < cfg.cycle_hz / 2,
        "", "velocity_observer_hz", cfg.velocity_observer_hz, "> 0 and below half of cycle_hz");

  const YAML::Node buses = root["buses"];
  if (!buses || !buses.IsSequence() || buses.size() == 0) c.fail("buses", "must be a non-empty list of buses");
  std::set<std::string> bus_names;
  for (size_t i = 0; i < buses.size(); ++i) {
    const std::string p = "buses[" + std::to_string(i) + "]";
    only_keys(c, buses[i], p, {"name", "kind", "bitrate"});
    CanBackendConfig::Bus b;
    b.name = get<std::string>(c, buses[i], p, "name", "an interface or hub bus name");
    b.kind = get_or<std::string>(c, buses[i], p, "kind", "socketcan | hub", "socketcan");
    check(c, b.kind == "socketcan" || b.kind == "hub", p, "kind", b.kind, "socketcan | hub");
    b.bitrate_bps = get_or<int64_t>(c, buses[i], p, "bitrate", "bit/s", 1'000'000);
    check(c, b.bitrate_bps > 0 && b.bitrate_bps <= 1'000'000, p, "bitrate", b.bitrate_bps, "1..1000000 bit/s");
    check(c, bus_names.insert(b.name).second, p, "name", b.name, "a name not used by another bus");
    cfg.buses.push_back(b);
  }
  const YAML::Node joints = root["joints"];
  if (!joints || !joints.IsSequence() || joints.size() == 0) c.fail("joints", "must be a non-empty list of joints");
  for (size_t i = 0; i < joints.size(); ++i) {
    const std::string p = "joints[" + std::to_string(i) + "]";
    only_keys(c, joints[i], p,
              {"name", "bus", "node", "encoder_counts_per_rev", "gear_ratio", "rated_torque_mNm", "max_torque_permille",
               "efficiency", "position_offset_inc", "velocity_observer_hz", "identity", "emulate"});
    CanBackendConfig::Joint j;
    j.name = get<std::string>(c, joints[i], p, "name", "the robot.yaml joint name");
    j.bus = get<std::string>(c, joints[i], p, "bus", "one of buses[].name");
    check(c, bus_names.count(j.bus) > 0, p, "bus", j.bus, "one of buses[].name");
    j.node = get<int>(c, joints[i], p, "node", "a node-id 1..127");
    check(c, j.node >= 1 && j.node <= 127, p, "node", j.node, "1..127");
    j.encoder_counts_per_rev = get<double>(c, joints[i], p, "encoder_counts_per_rev", "increments per motor rev");
    check(c, j.encoder_counts_per_rev > 0, p, "encoder_counts_per_rev", j.encoder_counts_per_rev, "> 0");
    j.gear_ratio = get_or<double>(c, joints[i], p, "gear_ratio", "motor rev per joint rev", 1.0);
    check(c, j.gear_ratio > 0, p, "gear_ratio", j.gear_ratio, "> 0");
    j.rated_torque_mNm = get<double>(c, joints[i], p, "rated_torque_mNm", "mNm (0x6076)");
    check(c, j.rated_torque_mNm > 0, p, "rated_torque_mNm", j.rated_torque_mNm, "> 0");
    const int mt = get_or<int>(c, joints[i], p, "max_torque_permille", "per mille of rated torque", 32767);
    check(c, mt > 0 && mt <= 32767, p, "max_torque_permille", mt, "1..32767");
    j.max_torque_permille = static_cast<uint16_t>(mt);
    j.efficiency = get_or<double>(c, joints[i], p, "efficiency", "a gearbox efficiency", 1.0);
    check(c, j.efficiency > 0 && j.efficiency <= 1, p, "efficiency", j.efficiency, "in (0, 1]");
    j.position_offset_inc = get_or<int64_t>(c, joints[i], p, "position_offset_inc", "increments", 0);
    j.velocity_observer_hz = get_or<double>(c, joints[i], p, "velocity_observer_hz", "hertz", 0.0);
    check(c,
          j.velocity_observer_hz == 0 || (std::isfinite(j.velocity_observer_hz) && j.velocity_observer_hz > 0 &&
                                          j.velocity_observer_hz < cfg.cycle_hz / 2),
          p, "velocity_observer_hz", j.velocity_observer_hz, "> 0 and below half of cycle_hz");
    if (const YAML::Node id = joints[i]["identity"]) j.identity = read_identity(c, id, p + ".identity", true);
    if (const YAML::Node em = joints[i]["emulate"]) {
      const std::string q = p + ".emulate";
      only_keys(c, em, q,
                {"u32_replies", "tpdo2_valid", "optional_objects_absent", "feed_constant", "fault_reset_hold_ms",
                 "brake_engage_ms", "identity"});
      auto& e = j.emulate;
      e.u32_replies = get_or<bool>(c, em, q, "u32_replies", "true | false", false);
      e.tpdo2_valid = get_or<bool>(c, em, q, "tpdo2_valid", "true | false", false);
      e.optional_objects_absent = get_or<bool>(c, em, q, "optional_objects_absent", "true | false", false);
      if (em["feed_constant"]) {
        const auto fc = get<std::vector<int64_t>>(c, em, q, "feed_constant", "[feed, shaft revolutions]");
        check(c, fc.size() == 2 && fc[0] >= 1 && fc[1] >= 1 && fc[0] <= 0xFFFFFFFFLL && fc[1] <= 0xFFFFFFFFLL, q,
              "feed_constant", text_of(em["feed_constant"]), "[feed, shaft revolutions], both 1..4294967295");
        e.feed_num = static_cast<uint32_t>(fc[0]);
        e.feed_den = static_cast<uint32_t>(fc[1]);
      }
      e.fault_reset_hold_ms = get_or<int64_t>(c, em, q, "fault_reset_hold_ms", "milliseconds", 0);
      check(c, e.fault_reset_hold_ms >= 0 && e.fault_reset_hold_ms <= 10'000, q, "fault_reset_hold_ms",
            e.fault_reset_hold_ms, "0..10000 ms");
      e.brake_engage_ms = get_or<int64_t>(c, em, q, "brake_engage_ms", "milliseconds", 0);
      check(c, e.brake_engage_ms >= 0 && e.brake_engage_ms <= 10'000, q, "brake_engage_ms", e.brake_engage_ms,
            "0..10000 ms");
      if (const YAML::Node id = em["identity"]) e.identity = read_identity(c, id, q + ".identity", false);
    }
    cfg.joints.push_back(j);
  }
  if (const YAML::Node ft = root["ft_sensor"]) {
    only_keys(c, ft, "ft_sensor", {"bus", "base_id", "frame"});
    CanBackendConfig::Ft f;
    f.bus = get<std::string>(c, ft, "ft_sensor", "bus", "one of buses[].name");
    check(c, bus_names.count(f.bus) > 0, "ft_sensor", "bus", f.bus, "one of buses[].name");
    const int base = get_or<int>(c, ft, "ft_sensor", "base_id", "0x00..0x7F", 0x68);
    check(c, base >= 0 && base <= 0x7F, "ft_sensor", "base_id", base, "0x00..0x7F");
    f.base_id = static_cast<uint8_t>(base);
    f.frame = get_or<std::string>(c, ft, "ft_sensor", "frame", "a frame name", "ft_sensor");
    cfg.ft = f;
  }
  return cfg;
}

CanMasterConfig to_master_config(const CanBackendConfig& c) {
  CanMasterConfig m;
  if (!(c.cycle_hz > 0))
    throw std::invalid_argument("CAN backend: cycle_hz " + std::to_string(c.cycle_hz) + " must be > 0");
  m.cycle_ns = std::llround(1e9 / c.cycle_hz);
  m.master_node = c.master_node;
  m.heartbeat_timeout_ms = c.heartbeat_timeout_ms;
  m.drive_heartbeat_ms = c.drive_heartbeat_ms;
  m.master_heartbeat_ms = c.master_heartbeat_ms;
  m.drive_watch_master_ms = c.drive_watch_master_ms;
  m.tpdo_timeout_ns = c.tpdo_timeout_ms * 1'000'000;
  m.sync_window_us = c.sync_window_us;
  m.rx_wait_ns = c.rx_wait_us * 1000;
  m.fault_reset_hold_ns = c.fault_reset_hold_ms * 1'000'000;
  m.lockstep = c.lockstep;
  m.lockstep_guard_ns = c.lockstep_guard_ms * 1'000'000;
  auto bus_index = [&](const std::string& name, const std::string& who) {
    for (size_t i = 0; i < c.buses.size(); ++i)
      if (c.buses[i].name == name) return static_cast<int>(i);
    throw std::invalid_argument("CAN backend: " + who + " is on bus '" + name + "', which is not configured");
  };
  for (const auto& b : c.buses) m.buses.push_back({b.name, b.bitrate_bps});
  m.emulated =
      !c.buses.empty() && std::all_of(c.buses.begin(), c.buses.end(), [](const auto& b) { return b.kind == "hub"; });
  for (const auto& j : c.joints) {
    CanMasterConfig::DriveEntry e;
    e.bus = bus_index(j.bus, "joint '" + j.name + "'");
    e.drive.name = j.name;
    e.drive.node = j.node;
    e.drive.inc_per_rev = j.encoder_counts_per_rev;
    e.drive.gear_ratio = j.gear_ratio;
    e.drive.rated_torque_mNm = j.rated_torque_mNm;
    e.drive.max_torque_permille = j.max_torque_permille;
    e.drive.efficiency = j.efficiency;
    e.drive.position_offset_inc = j.position_offset_inc;
    if (j.identity) {
      e.identity_vendor = j.identity->vendor;
      e.identity_product = j.identity->product;
      e.identity_revision = j.identity->revision;
      e.identity_serial = j.identity->serial;
    }
    e.drive.velocity = c.velocity_estimate == "second_order"        ? Cia402DriveConfig::Velocity::SecondOrder
                       : c.velocity_estimate == "tracking_observer" ? Cia402DriveConfig::Velocity::TrackingObserver
                                                                    : Cia402DriveConfig::Velocity::BackwardDifference;
    e.drive.observer_hz = j.velocity_observer_hz > 0 ? j.velocity_observer_hz : c.velocity_observer_hz;
    m.drives.push_back(e);
  }
  if (c.ft) {
    CanMasterConfig::FtEntry f;
    f.bus = bus_index(c.ft->bus, "the F/T sensor");
    f.sensor.base_id = c.ft->base_id;
    f.sensor.frame = c.ft->frame;
    m.ft = f;
  }
  return m;
}

}  // namespace torquelab::can::master
