// Configuration of the CAN backend, and its YAML form: a `can.yaml` next to a robot's
// robot.yaml. Example (tests/can/master/data/can.yaml):
//
//   cycle_hz: 1000              # SYNC rate; 1 / cycle_hz must be 1..255 × 10^-3..10^-6 s
//   master_node: 1              # the master's node-id (its heartbeat 0x701 is watched by drives)
//   heartbeat_timeout_ms: 60    # optional: a drive silent longer → Fault (default 60)
//   drive_heartbeat_ms: 20      # optional: 0x1017 written to each drive (default 20)
//   master_heartbeat_ms: 10     # optional: the master's heartbeat period (default 10)
//   drive_watch_master_ms: 30   # optional: 0x1016:1 in each drive: the master silent longer →
//                               #   EMCY 0x8130 and the 0x6007 reaction, quick stop (default 30:
//                               #   a dead master's last torque acts at most ≈ 30 ms)
//   tpdo_timeout_ms: 10         # optional: a drive owing its TPDO1 longer → Fault (default 10);
//                               #   a late or missing TPDO1 before that is counted, not a fault
//   sync_window_us: 0           # optional: 0x1007 (0 = not used; see CanMasterConfig)
//   rx_wait_us: 0               # optional: read() waits at most this long for the TPDOs
//   fault_reset_hold_ms: 400    # optional: a fault reset holds controlword bit 7 until the
//                               #   statusword leaves Fault, at most this long (default 400,
//                               #   as python-canopen); still in Fault, a new edge follows
//   velocity_estimate: backward_difference  # optional: | second_order | tracking_observer
//                               #   (cia402_drive.h, read())
//   velocity_observer_hz: 40    # optional: tracking_observer's bandwidth, 0 < f < cycle_hz / 2
//   buses:
//     - name: can0              # SocketCAN interface, or the hub's bus name
//       kind: socketcan         # socketcan | hub
//       bitrate: 1000000        # bit/s (default 1000000)
//   joints:                     # robot.yaml joint order
//     - name: joint_a1
//       bus: can0               # one of buses[].name
//       node: 2                 # CANopen node-id 1..127, unique per bus
//       encoder_counts_per_rev: 65536   # motor encoder (0x608F), > 0
//       gear_ratio: 100         # motor rev per joint rev (0x6091), > 0
//       rated_torque_mNm: 640   # 0x6076, > 0
//       max_torque_permille: 3000       # optional, 0x6072 (default 32767 = no extra limit)
//       efficiency: 1.0         # optional, gearbox η in (0, 1]
//       position_offset_inc: 0  # optional, increments at q = 0
//       velocity_observer_hz: 160  # optional: this joint's tracking_observer bandwidth (default:
//                               #   the top-level one); a joint whose closed loop is fast (a
//                               #   light wrist under joint PD) needs a wider one
//       identity:             # optional: the drive this joint expects (0x1018, CiA 301);
//         vendor: 0x9A        #   bring-up refuses a drive whose value differs (swapped node-ids,
//         product: 0x30924    #   a replaced drive). vendor and product required when given,
//         revision: 0x10002   #   revision and serial optional. Without it nothing is compared.
//         serial: 1234
//       emulate:              # optional, read only by torquelab-arm-emulator (the master
//                             #   ignores it): how this node's emulated drive departs from the
//                             #   ideal one (sim/can/drive_node.h DriveProfile, docs/real-drives.md)
//         u32_replies: true           # SDO uploads of 1-/2-byte objects answered as 4 bytes
//         tpdo2_valid: true           # TPDO2 valid by default (type 254, velocity)
//         optional_objects_absent: true  # 0x1018:2..4, 0x608F, 0x6091, 0x6092, 0x1006, 0x1007
//         feed_constant: [3600, 1]    # 0x6092:1/2 ≠ 1: 0x6064 in user units
//         fault_reset_hold_ms: 20     # bit 7 must be held this long to clear a fault
//         brake_engage_ms: 30         # the brake closes this long after Operation enabled is
//                                     #   left; meanwhile the joint is unpowered and sags
//         identity: {vendor: 1, product: 2, revision: 3, serial: 4}  # its own 0x1018 (default:
//                                     #   joints[].identity, else the emulator's defaults)
//   ft_sensor:                  # optional: ATI Net CAN OEM
//     bus: can3
//     base_id: 0x68             # optional (default 0x68 → IDs 0x680..0x68F)
//     frame: ft_sensor          # optional
//
// Bus budget (docs/canopen.md §13): at 1 kHz and 1 Mbit/s, 3 drives per bus; the F/T sensor
// wants a bus of its own. CanMaster refuses a configuration above 80 % worst-case load.
// Every error names the file, the key (with its path, e.g. joints[2].node) and the value.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hal/can/master/can_master.h"

namespace torquelab::can::master {

struct CanBackendConfig {
  struct Bus {
    std::string name;
    std::string kind = "socketcan";  // "socketcan" | "hub"
    int64_t bitrate_bps = 1'000'000;
    // hub: the namespace of the hub bus (torquelab-hal --hub-namespace, torquelab up --emulate: one
    // per stack, so two emulated arms on one machine do not share buses); "" = the bare name.
    std::string hub_namespace;
    /// The hub bus this bus is served on: "<namespace>.<name>", or the name.
    std::string hub_name() const { return hub_namespace.empty() ? name : hub_namespace + "." + name; }
  };
  struct Joint {
    std::string name;
    std::string bus;
    int node = 0;
    double encoder_counts_per_rev = 0;
    double gear_ratio = 1;
    double rated_torque_mNm = 0;
    uint16_t max_torque_permille = 32767;
    double efficiency = 1;
    int64_t position_offset_inc = 0;
    double velocity_observer_hz = 0;  // Hz; 0 = the top-level velocity_observer_hz
    struct Identity {
      std::optional<uint32_t> vendor, product, revision, serial;
    };
    std::optional<Identity> identity;  // expected 0x1018 (vendor and product set when present)
    // The emulated drive of this joint (torquelab-arm-emulator only; see the example above).
    struct Emulate {
      bool u32_replies = false;
      bool tpdo2_valid = false;
      bool optional_objects_absent = false;
      uint32_t feed_num = 1, feed_den = 1;
      int64_t fault_reset_hold_ms = 0;
      int64_t brake_engage_ms = 0;
      std::optional<Identity> identity;
    };
    Emulate emulate;
  };
  struct Ft {
    std::string bus;
    uint8_t base_id = 0x68;
    std::string frame = "ft_sensor";
  };

  double cycle_hz = 1000;
  int master_node = 1;
  uint16_t heartbeat_timeout_ms = 60;
  uint16_t drive_heartbeat_ms = 20;
  uint16_t master_heartbeat_ms = 10;
  uint16_t drive_watch_master_ms = 30;
  int64_t tpdo_timeout_ms = 10;
  uint32_t sync_window_us = 0;
  int64_t rx_wait_us = 0;
  int64_t fault_reset_hold_ms = 400;
  std::string velocity_estimate = "backward_difference";  // | "second_order" | "tracking_observer"
  double velocity_observer_hz = 40;                       // Hz, tracking_observer's bandwidth
  std::vector<Bus> buses;
  std::vector<Joint> joints;
  std::optional<Ft> ft;
  // Not from the file: the HAL's timing mode (torquelab-hal --mode lockstep) and the wall-clock
  // guard of a lockstep read.
  bool lockstep = false;
  int64_t lockstep_guard_ms = 5000;
};

class CanConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads can.yaml. Throws CanConfigError naming the file, key and value.
CanBackendConfig load_can_config(const std::filesystem::path& file);

/// The master's configuration: bus names resolved, 1 / cycle_hz in ns. Throws
/// std::invalid_argument naming the joint and the unknown bus or bad rate.
CanMasterConfig to_master_config(const CanBackendConfig& c);

}  // namespace torquelab::can::master
