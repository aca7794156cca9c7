// Test support: a fake CiA 402 CST drive node, written for these tests from docs/canopen.md
// and the canopen codecs (not from the emulator): a small object dictionary behind an
// expedited SDO server, NMT, heartbeat, EMCY, PDOs mapped from whatever the master wrote into
// 0x1600/0x1A00, and a 1-DOF rigid joint (inertia I, no friction) driven by the CST target.
//
// Timing of one SYNC (docs/canopen.md §5): the node latches the RPDO received since the last
// SYNC (controlword into the Cia402Slave, target torque), sends TPDO1 sampled now (t_k), then
// integrates the joint exactly over [t_k, t_k + T] under the latched torque.
#pragma once

#include <linux/can.h>
#include <poll.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>
#include <vector>

#include "hal/can/canopen/cia402_slave.h"
#include "hal/can/canopen/emcy.h"
#include "hal/can/canopen/frame.h"
#include "hal/can/canopen/pdo.h"
#include "hal/can/port/hub_port.h"

namespace torquelab::can::test {

struct FakeJoint {
  double inertia = 0.5;  // kg·m², joint side
  double rated_torque_mNm = 640;
  double inc_per_rev = 65536;  // motor encoder
  double gear_ratio = 100;     // motor rev per joint rev
  double cycle_s = 0.001;      // SYNC period the node integrates over
};

class FakeCstNode {
 public:
  using Joint = FakeJoint;

  explicit FakeCstNode(int node, Joint joint = {}) : node_(node), joint_(joint) {
    od_[{0x1000, 0}] = {0x00020192, 4};
    od_[{0x1018, 1}] = {0x0000ABCD, 4};
    od_[{0x1018, 2}] = {0x00001234, 4};
    od_[{0x1018, 3}] = {0x00010002, 4};
    od_[{0x1018, 4}] = {0x00C0FFEE, 4};
    od_[{0x6502, 0}] = {(1u << 9) | (1u << 7) | (1u << 8), 4};
    od_[{0x6076, 0}] = {static_cast<uint32_t>(joint.rated_torque_mNm), 4};
    od_[{0x608F, 1}] = {static_cast<uint32_t>(joint.inc_per_rev), 4};
    od_[{0x608F, 2}] = {1, 4};
    od_[{0x6091, 1}] = {static_cast<uint32_t>(joint.gear_ratio), 4};
    od_[{0x6091, 2}] = {1, 4};
    od_[{0x6072, 0}] = {3000, 2};
    od_[{0x6060, 0}] = {0, 1};
    od_[{0x1800, 1}] = {0x180u + node, 4};  // predefined set, bit 30 clear
    od_[{0x1400, 1}] = {0x200u + node, 4};
    od_[{0x1A00, 0}] = {0, 1};
    od_[{0x1600, 0}] = {0, 1};
    od_[{0x1017, 0}] = {0, 2};
  }

  // Test knobs.
  void abort_on(uint16_t index, uint8_t sub, uint32_t code) { aborts_[{index, sub}] = code; }
  void silent_on(uint16_t index, uint8_t sub) { silent_.insert({index, sub}); }
  void set_od(uint16_t index, uint8_t sub, uint32_t value, uint8_t size) { od_[{index, sub}] = {value, size}; }

  /// Everything the node sends in reply to `f`.
  std::vector<can_frame> on_frame(const can_frame& f) {
    std::vector<can_frame> out;
    const auto id = canopen::standard_id(f);
    if (!id) return out;
    if (*id == 0x000 && f.len == 2 && (f.data[1] == 0 || f.data[1] == node_)) {
      if (f.data[0] == 0x82 || f.data[0] == 0x81) {
        nmt_ = 0x7F;
        booted_ = true;
        out.push_back(canopen::make_frame(static_cast<uint16_t>(0x700 + node_), {0x00}));
      } else if (f.data[0] == 0x01) {
        nmt_ = 0x05;
      } else if (f.data[0] == 0x80) {
        nmt_ = 0x7F;
      } else if (f.data[0] == 0x02) {
        nmt_ = 0x04;
      }
    } else if (*id == 0x600 + node_ && f.len == 8 && booted_ && nmt_ != 0x04) {
      if (auto r = sdo(f)) out.push_back(*r);
    } else if (*id == 0x080 && nmt_ == 0x05) {
      if (auto t = sync()) out.push_back(*t);
    } else if (*id == 0x200 + node_ && nmt_ == 0x05) {
      rpdo_ = f;
    }
    return out;
  }

  /// Heartbeat due at `now_s` (producer period from 0x1017, once booted).
  std::optional<can_frame> heartbeat(double now_s) {
    const uint32_t period_ms = od_[{0x1017, 0}].first;
    if (!booted_ || period_ms == 0 || !heartbeat_on_) return std::nullopt;
    if (now_s - last_heartbeat_s_ < period_ms / 1000.0) return std::nullopt;
    last_heartbeat_s_ = now_s;
    return canopen::make_frame(static_cast<uint16_t>(0x700 + node_), {nmt_});
  }
  void set_heartbeat(bool on) { heartbeat_on_ = on; }
  /// Stop / resume answering SYNC with TPDO1 (the joint still moves).
  void set_tpdo(bool on) { tpdo_on_ = on; }

  /// A drive fault: 402 state machine to fault reaction, and the EMCY frame to send.
  can_frame inject_fault(uint16_t code, uint8_t error_register) {
    slave_.inject_fault(code);
    canopen::Emcy e;
    e.node = node_;
    e.error_code = code;
    e.error_register = error_register;
    return canopen::encode_emcy(e);
  }

  double position_rad() const { return q_; }
  canopen::DriveState state() const { return slave_.state(); }
  uint8_t nmt_state() const { return nmt_; }
  int syncs() const { return syncs_; }
  /// The TPDO1 / RPDO1 mapping the master wrote (entry values, in order).
  std::vector<uint32_t> mapping(uint16_t index) const {
    std::vector<uint32_t> m;
    auto count = od_.find({index, 0});
    for (uint8_t k = 1; count != od_.end() && k <= count->second.first; ++k) m.push_back(od_.at({index, k}).first);
    return m;
  }
  uint32_t od_value(uint16_t index, uint8_t sub) const { return od_.at({index, sub}).first; }

 private:
  using Key = std::pair<uint16_t, uint8_t>;

  static can_frame sdo_frame(int node, uint8_t cs, uint16_t index, uint8_t sub, uint32_t data) {
    can_frame r{};
    r.can_id = 0x580u + node;
    r.len = 8;
    r.data[0] = cs;
    canopen::put_le16(r.data + 1, index);
    r.data[3] = sub;
    canopen::put_le32(r.data + 4, data);
    return r;
  }

  std::optional<can_frame> sdo(const can_frame& f) {
    const uint8_t cs = f.data[0];
    const uint16_t index = canopen::get_le16(f.data + 1);
    const uint8_t sub = f.data[3];
    const Key key{index, sub};
    if (silent_.count(key)) return std::nullopt;
    if (auto a = aborts_.find(key); a != aborts_.end()) return sdo_frame(node_, 0x80, index, sub, a->second);
    if (cs == 0x40) {
      if (index == 0x6061 && sub == 0) return sdo_frame(node_, 0x4F, index, sub, od_[{0x6060, 0}].first);
      if (index == 0x6041 && sub == 0) return sdo_frame(node_, 0x4B, index, sub, slave_.statusword());
      if (index == 0x603F && sub == 0) return sdo_frame(node_, 0x4B, index, sub, slave_.error_code());
      if ((index == 0x6063 || index == 0x6064) && sub == 0)  // position (internal / value): identity
        return sdo_frame(node_, 0x43, index, sub,
                         static_cast<uint32_t>(std::llround(q_ / (2 * M_PI) * joint_.inc_per_rev * joint_.gear_ratio)));
      auto it = od_.find(key);
      if (it == od_.end()) return sdo_frame(node_, 0x80, index, sub, 0x06020000);
      const uint8_t n = static_cast<uint8_t>(4 - it->second.second);
      return sdo_frame(node_, static_cast<uint8_t>(0x43 | (n << 2)), index, sub, it->second.first);
    }
    if ((cs & 0xE3) == 0x23) {  // expedited download, size indicated
      const uint8_t size = static_cast<uint8_t>(4 - ((cs >> 2) & 3));
      uint32_t v = canopen::get_le32(f.data + 4);
      if (size < 4) v &= (1u << (8 * size)) - 1;
      od_[key] = {v, size};
      return sdo_frame(node_, 0x60, index, sub, 0);
    }
    return sdo_frame(node_, 0x80, index, sub, 0x05040001);
  }

  static canopen::Signedness sign_of(uint16_t index) {
    return (index == 0x6064 || index == 0x6071 || index == 0x6077) ? canopen::Signedness::Signed
                                                                   : canopen::Signedness::Unsigned;
  }
  canopen::PdoLayout layout_of(uint16_t mapping_index) const {
    std::vector<canopen::PdoField> fields;
    for (uint32_t v : mapping(mapping_index)) {
      const auto e = canopen::PdoMapEntry::from_value(v);
      fields.push_back({e, sign_of(e.index)});
    }
    return canopen::PdoLayout(fields);
  }

  std::optional<can_frame> sync() {
    ++syncs_;
    // Latch the RPDO received since the last SYNC.
    uint16_t cw = last_cw_;
    if (rpdo_) {
      const canopen::PdoLayout rl = layout_of(0x1600);
      std::vector<int64_t> v(rl.size());
      if (canopen::unpack_pdo(rl, *rpdo_, v) == canopen::PdoStatus::Ok) {
        for (size_t i = 0; i < rl.size(); ++i) {
          if (rl.fields()[i].entry.index == 0x6040) cw = static_cast<uint16_t>(v[i]);
          if (rl.fields()[i].entry.index == 0x6071) target_permille_ = v[i];
        }
      }
      rpdo_.reset();
    }
    last_cw_ = cw;
    slave_.step(cw);
    const int64_t applied = slave_.torque_enabled() ? target_permille_ : 0;
    // Sample at t_k.
    const double inc_per_joint_rev = joint_.inc_per_rev * joint_.gear_ratio;
    const int64_t pos_inc = std::llround(q_ / (2 * M_PI) * inc_per_joint_rev);
    const canopen::PdoLayout tl = layout_of(0x1A00);
    std::vector<int64_t> v(tl.size());
    for (size_t i = 0; i < tl.size(); ++i) {
      switch (tl.fields()[i].entry.index) {
        case 0x6041: v[i] = slave_.statusword(); break;
        case 0x6064: v[i] = pos_inc; break;
        case 0x6077: v[i] = applied; break;
        default: v[i] = 0;
      }
    }
    can_frame t{};
    t.can_id = 0x180u + node_;
    const bool packed = canopen::pack_pdo(tl, v, t) == canopen::PdoStatus::Ok;
    // Integrate over [t_k, t_k + T]: τ_joint = ‰/1000 · rated · N (motor torque through the gear).
    const double tau = applied / 1000.0 * joint_.rated_torque_mNm / 1000.0 * joint_.gear_ratio;
    const double a = tau / joint_.inertia, dt = joint_.cycle_s;
    q_ += qd_ * dt + 0.5 * a * dt * dt;
    qd_ += a * dt;
    if (!packed || !tpdo_on_) return std::nullopt;
    return t;
  }

  int node_;
  Joint joint_;
  std::map<Key, std::pair<uint32_t, uint8_t>> od_;
  std::map<Key, uint32_t> aborts_;
  std::set<Key> silent_;
  uint8_t nmt_ = 0x00;
  bool booted_ = false;
  bool heartbeat_on_ = true;
  bool tpdo_on_ = true;
  double last_heartbeat_s_ = -1e9;
  canopen::Cia402Slave slave_;
  std::optional<can_frame> rpdo_;
  uint16_t last_cw_ = 0;
  int64_t target_permille_ = 0;
  double q_ = 0, qd_ = 0;
  int syncs_ = 0;
};

/// A FakeCstNode on a bus, served by its own thread (heartbeats on wall time). Port: HubPort
/// (a hub bus, HubNode) or SocketCanPort (a kernel interface such as vcan0, SocketCanNode).
template <class Port>
class PortNode {
 public:
  PortNode(const std::string& bus, int node, FakeCstNode::Joint joint = {})
      : port_(bus), node_(node, joint), thread_([this] { run(); }) {}
  ~PortNode() {
    stop_ = true;
    thread_.join();
  }
  /// Runs `fn` on the node under its lock (for knobs and inspection).
  template <class Fn>
  auto with(Fn fn) {
    std::lock_guard<std::mutex> lock(mutex_);
    return fn(node_);
  }
  /// A drive fault: the EMCY goes out before any later frame of the node (as a drive sends it
  /// on detection, before the next statusword).
  void inject_fault(uint16_t code, uint8_t error_register) {
    std::lock_guard<std::mutex> lock(mutex_);
    outbox_.push_back(node_.inject_fault(code, error_register));
  }
  /// A drive fault whose EMCY is lost: only the statusword and 0x603F tell.
  void inject_fault_without_emcy(uint16_t code) {
    std::lock_guard<std::mutex> lock(mutex_);
    node_.inject_fault(code, 0x01);
  }
  /// Queues `f` for the node thread to send (the port is used by that thread only).
  void post(const can_frame& f) {
    std::lock_guard<std::mutex> lock(mutex_);
    outbox_.push_back(f);
  }

 private:
  void run() {
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop_) {
      ReceivedFrame rf;
      bool any = false;
      while (port_.receive(rf).has_frame()) {
        any = true;
        std::lock_guard<std::mutex> lock(mutex_);
        flush();
        for (const can_frame& out : node_.on_frame(rf.frame)) port_.send(out);
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (auto hb = node_.heartbeat(now)) port_.send(*hb);
        flush();
      }
      if (!any) {
        pollfd p{port_.fd(), POLLIN, 0};
        ::poll(&p, 1, 1);
      }
    }
  }
  void flush() {  // under mutex_
    for (const can_frame& f : outbox_) port_.send(f);
    outbox_.clear();
  }
  Port port_;
  FakeCstNode node_;
  std::mutex mutex_;
  std::vector<can_frame> outbox_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};
using HubNode = PortNode<HubPort>;

}  // namespace torquelab::can::test
