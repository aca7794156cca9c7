// Every message type round-trips through encode/decode, and a truncated, fingerprint-corrupted
// or over-long buffer is rejected by channels::decode — never read past its end (the buffers
// here are exact-size heap copies, so a read past the end is caught under ASan/valgrind).
#include <gtest/gtest.h>

#include <climits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "lcmtypes/channels.h"
#include "lcmtypes/owner.h"
#include "support/alloc_guard.h"
#include "torquelab/hal_request_t.hpp"
#include "torquelab/hal_status_t.hpp"
#include "torquelab/joint_command_t.hpp"
#include "torquelab/joint_state_t.hpp"
#include "torquelab/setpoint_t.hpp"
#include "torquelab/supervisor_request_t.hpp"
#include "torquelab/supervisor_status_t.hpp"
#include "torquelab/wrench_t.hpp"

namespace torquelab {
namespace {

template <typename T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> buf(m.getEncodedSize());
  EXPECT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return buf;
}

// Round trip, then every truncation and a flipped fingerprint byte must be refused.
template <typename T>
void check(const T& m) {
  const auto buf = encode(m);
  const auto back = channels::decode<T>(buf.data(), static_cast<int64_t>(buf.size()));
  ASSERT_TRUE(back.has_value()) << T::getTypeName();
  EXPECT_EQ(encode(*back), buf) << T::getTypeName() << ": decode(encode(m)) differs";
  for (size_t len = 0; len < buf.size(); ++len) {
    std::vector<uint8_t> cut(buf.begin(), buf.begin() + len);
    EXPECT_FALSE(channels::decode<T>(cut.empty() ? nullptr : cut.data(), static_cast<int64_t>(len)).has_value())
        << T::getTypeName() << " truncated to " << len << " of " << buf.size() << " bytes was accepted";
  }
  for (int byte = 0; byte < 8; ++byte) {
    auto bad = buf;
    bad[byte] ^= 0x5a;
    EXPECT_FALSE(channels::decode<T>(bad.data(), static_cast<int64_t>(bad.size())).has_value())
        << T::getTypeName() << ": corrupted fingerprint byte " << byte << " accepted";
  }
  auto longer = buf;
  longer.push_back(0);
  EXPECT_FALSE(channels::decode<T>(longer.data(), static_cast<int64_t>(longer.size())).has_value())
      << T::getTypeName() << ": trailing garbage accepted";
}

TEST(LcmTypes, JointStateRoundTrips) {
  joint_state_t m{};
  m.utime = 123456789;
  m.seq = 42;
  m.num_joints = 7;
  for (int i = 0; i < 7; ++i) {
    m.position.push_back(0.1 * i);
    m.velocity.push_back(-0.2 * i);
    m.torque_measured.push_back(1.5 * i);
    m.torque_applied.push_back(-2.5 * i);
  }
  m.hal_state = hal_status_t::STATE_ENABLED;
  check(m);
}

TEST(LcmTypes, WrenchRoundTrips) {
  wrench_t m{};
  m.utime = 5;
  m.seq = 6;
  m.frame = "ft_sensor";
  for (int i = 0; i < 3; ++i) {
    m.force[i] = i + 0.5;
    m.torque[i] = -i - 0.25;
  }
  m.status = wrench_t::STATUS_SATURATED;
  check(m);
}

TEST(LcmTypes, JointCommandRoundTrips) {
  joint_command_t m{};
  m.utime = 1;
  m.state_seq = 41;
  m.lease = 77;
  m.num_joints = 7;
  m.torque.assign(7, 3.25);
  check(m);
}

TEST(LcmTypes, HalRequestAndStatusRoundTrip) {
  hal_request_t r{};
  r.request_id = 9;
  r.kind = hal_request_t::ACQUIRE;
  r.requester = "supervisor";
  check(r);
  hal_status_t s{};
  s.backend = "sim";
  s.robot = "iiwa14";
  s.state = hal_status_t::STATE_HOLD;
  s.state_reason = "watchdog: no command for 20.0 ms";
  s.num_joints = 7;
  s.drive_state.assign(
      7,
      int8_t{
          hal_status_t::
              DRIVE_ENABLED});  // a copy: assign() takes a reference, and lcm-gen defines no storage for the constant
  s.drive_fault.assign(7, 0x2310);
  s.limit_joint = "iiwa_joint_4";
  s.request_message = "granted";
  check(s);
}

// A process tells its own status (looped back by LCM) from another's by the first 16 bytes.
TEST(LcmTypes, TheInstanceIdIsReadWithoutDecodingAndOnlyFromItsOwnType) {
  hal_status_t h{};
  h.instance = -0x0123456789abcdefLL;  // every byte distinct, the sign bit set
  h.host = "lab-pc";
  h.pid = 4242;
  h.robot = "iiwa14";
  const auto hb = encode(h);
  EXPECT_EQ(owner::peek_instance<hal_status_t>(hb.data(), int64_t(hb.size())), h.instance);
  EXPECT_EQ(owner::peek_instance<hal_status_t>(hb.data(), 16), h.instance);
  EXPECT_EQ(owner::peek_instance<hal_status_t>(hb.data(), 15), std::nullopt);
  EXPECT_EQ(owner::peek_instance<supervisor_status_t>(hb.data(), int64_t(hb.size())), std::nullopt)
      << "another type's fingerprint";
  supervisor_status_t s{};
  s.instance = 77;
  const auto sb = encode(s);
  EXPECT_EQ(owner::peek_instance<supervisor_status_t>(sb.data(), int64_t(sb.size())), 77);
  EXPECT_EQ(owner::describe(h), "robot 'iiwa14', backend , host lab-pc, pid 4242");
  const owner::Identity a = owner::make_identity(), b = owner::make_identity();
  EXPECT_NE(a.instance, 0);
  EXPECT_NE(a.instance, b.instance);
  EXPECT_EQ(a.pid, int32_t(::getpid()));
}

TEST(LcmTypes, SupervisorMessagesRoundTrip) {
  supervisor_request_t r{};
  r.kind = supervisor_request_t::SET_PARAM;
  r.controller = "joint_pd";
  r.param_name = "stiffness_scale";
  r.param_value = 0.5;
  check(r);
  supervisor_status_t s{};
  s.active = "joint_pd";
  s.num_plugins = 2;
  s.plugins.resize(2);
  s.plugins[0].name = "hold";
  s.plugins[1].name = "joint_pd";
  s.plugins[1].num_params = 1;
  s.plugins[1].params.resize(1);
  s.plugins[1].params[0].name = "stiffness_scale";
  s.plugins[1].params[0].unit = "1";
  check(s);
  setpoint_t p{};
  p.kind = setpoint_t::POSE;
  p.duration = 2;
  p.num_values = 7;
  p.values = {0.5, 0, 0.3, 1, 0, 0, 0};
  check(p);
}

TEST(LcmTypes, RandomBytesNeverDecodeAsState) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 400);
  for (int k = 0; k < 2000; ++k) {
    std::vector<uint8_t> junk(len(rng) + 1);
    for (auto& b : junk) b = static_cast<uint8_t>(byte(rng));
    EXPECT_FALSE(channels::decode<joint_state_t>(junk.data(), static_cast<int64_t>(junk.size())).has_value());
    EXPECT_FALSE(channels::decode<joint_command_t>(junk.data(), static_cast<int64_t>(junk.size())).has_value());
  }
}

// A length field (array count or string length) the buffer cannot hold is refused like any
// malformed buffer: no exception out of decode (it would unwind through LCM's C dispatch and
// terminate the HAL or the supervisor) and nothing allocated for it (lcm-gen sizes an array from
// its count before reading it). `make(k)` builds a message whose field is k long; the field is
// found as the first byte where the encodings for k = 1 and k = 2 differ (big-endian int32).
// Found by tests/fuzz (fuzz_supervisor_messages: a wrench_t whose frame length is 0 threw
// std::length_error); lcmtypes/harden_decoders.cmake is the fix.
template <typename T, typename Make>
void refuses_impossible_length(Make make, const char* field, bool is_string) {
  const auto a = encode(make(1)), b = encode(make(2));
  size_t i = 0;
  while (i < a.size() && a[i] == b[i]) ++i;
  ASSERT_GE(i, 3u) << T::getTypeName() << "." << field;
  const size_t at = i - 3;
  const auto left = static_cast<int32_t>(a.size() - (at + 4));  // bytes after the length field
  std::vector<int32_t> bad = {-1, INT32_MIN, left + 1, 1 << 24};
  if (is_string) bad.push_back(0);  // a string's length counts its NUL: at least 1
  for (const int32_t v : bad) {
    auto buf = a;
    for (int k = 0; k < 4; ++k) buf[at + k] = static_cast<uint8_t>(static_cast<uint32_t>(v) >> (24 - 8 * k));
    std::optional<T> m;
    std::size_t allocated = 0;
    {
      torquelab::testing::AllocationGuard guard;
      EXPECT_NO_THROW(m = channels::decode<T>(buf.data(), static_cast<int64_t>(buf.size())))
          << T::getTypeName() << "." << field << " = " << v;
      allocated = guard.count();
    }
    EXPECT_FALSE(m.has_value()) << T::getTypeName() << "." << field << " = " << v << " accepted";
    EXPECT_EQ(allocated, 0u) << T::getTypeName() << "." << field << " = " << v << ": allocated for it";
  }
}

TEST(LcmTypes, HalChannelsRefuseLengthsTheBufferCannotHold) {
  refuses_impossible_length<joint_command_t>(
      [](int k) {
        joint_command_t c{};
        c.num_joints = k;
        c.torque.assign(k, 1.0);
        return c;
      },
      "num_joints", false);
  refuses_impossible_length<hal_request_t>(
      [](int k) {
        hal_request_t r{};
        r.requester = std::string(k, 's');
        return r;
      },
      "requester", true);
}

TEST(LcmTypes, SupervisorChannelsRefuseLengthsTheBufferCannotHold) {
  refuses_impossible_length<joint_state_t>(
      [](int k) {
        joint_state_t s{};
        s.num_joints = k;
        s.position.assign(k, 0.5);
        s.velocity.assign(k, 0.0);
        s.torque_measured.assign(k, 0.0);
        s.torque_applied.assign(k, 0.0);
        return s;
      },
      "num_joints", false);
  refuses_impossible_length<wrench_t>(
      [](int k) {
        wrench_t w{};
        w.frame = std::string(k, 'f');
        return w;
      },
      "frame", true);
  refuses_impossible_length<setpoint_t>(
      [](int k) {
        setpoint_t p{};
        p.kind = setpoint_t::JOINT;
        p.num_values = k;
        p.values.assign(k, 0.1);
        return p;
      },
      "num_values", false);
  refuses_impossible_length<supervisor_request_t>(
      [](int k) {
        supervisor_request_t r{};
        r.controller = std::string(k, 'c');
        return r;
      },
      "controller", true);
  refuses_impossible_length<hal_status_t>(
      [](int k) {
        hal_status_t h{};
        h.backend = "sim";
        h.num_joints = k;
        h.drive_state.assign(k, 1);
        h.drive_fault.assign(k, 0);
        return h;
      },
      "num_joints", false);
  refuses_impossible_length<hal_status_t>(
      [](int k) {
        hal_status_t h{};
        h.state_reason = std::string(k, 'r');
        return h;
      },
      "state_reason", true);
}

}  // namespace
}  // namespace torquelab
