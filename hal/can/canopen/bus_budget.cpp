#include "hal/can/canopen/bus_budget.h"

#include <cstdint>
#include <cstdio>

namespace torquelab::canopen {
namespace {

FrameBits drive_bits(const DrivePdoSet& d) {
  FrameBits a = frames_bits(d.rpdo_bytes), b = frames_bits(d.tpdo_bytes);
  return {a.nominal + b.nominal, a.worst + b.worst};
}

constexpr int64_t kNsPerS = 1'000'000'000;

// The budget's products (bitrate · T_ns · limit, up to 2^157) are formed in 128 bits, saturated
// at the top of that range: exact wherever a comparison can go either way, and never signed
// overflow for any int64 rate and period.
using Wide = __int128;
constexpr Wide kWideMax = ~(Wide{1} << 127);
/// a · b for a, b ≥ 0, saturated at kWideMax.
Wide mul_sat(Wide a, Wide b) { return a == 0 || b == 0 ? 0 : a > kWideMax / b ? kWideMax : a * b; }
int64_t to_int64_sat(Wide v) { return v > INT64_MAX ? INT64_MAX : v < INT64_MIN ? INT64_MIN : static_cast<int64_t>(v); }

}  // namespace

FrameBits frames_bits(const std::vector<int>& lengths) {
  FrameBits b;
  for (int n : lengths) {
    b.nominal += frame_bits_nominal(n);
    b.worst += frame_bits_worst(n);
  }
  return b;
}

BusLoad bus_load(const BusConfig& c) {
  BusLoad l;
  l.bits = {frame_bits_nominal(c.sync_bytes), frame_bits_worst(c.sync_bytes)};
  for (const DrivePdoSet& d : c.drives) {
    const FrameBits b = drive_bits(d);
    l.bits.nominal += b.nominal;
    l.bits.worst += b.worst;
  }
  if (c.ati_ft) {
    const FrameBits b = frames_bits({0, 8, 6});
    l.bits.nominal += b.nominal;
    l.bits.worst += b.worst;
  }
  l.capacity_bits =
      c.bitrate_bps > 0 && c.cycle_ns > 0 ? to_int64_sat(mul_sat(c.bitrate_bps, c.cycle_ns) / kNsPerS) : 0;
  const double cap = static_cast<double>(c.bitrate_bps) * static_cast<double>(c.cycle_ns) / kNsPerS;
  if (cap > 0) {
    l.load_nominal = static_cast<double>(l.bits.nominal) / cap;
    l.load_worst = static_cast<double>(l.bits.worst) / cap;
  }
  return l;
}

BusCheck check_bus_budget(const BusConfig& c) {
  BusCheck r;
  r.load = bus_load(c);
  char msg[320];
  if (c.bitrate_bps <= 0 || c.cycle_ns <= 0) {
    std::snprintf(msg, sizeof msg, "bus budget: bitrate %lld bit/s and cycle %lld ns must be positive",
                  static_cast<long long>(c.bitrate_bps), static_cast<long long>(c.cycle_ns));
    r.message = msg;
    return r;
  }
  if (c.load_limit_percent < 0 || c.load_limit_percent > 100) {
    std::snprintf(msg, sizeof msg, "bus budget: load limit %d %% is not a share of the bus (expected 0..100)",
                  c.load_limit_percent);
    r.message = msg;
    return r;
  }
  // worst · 1e9 · 100 ≤ limit · bitrate · T_ns, in integers (exact at the boundary).
  r.ok = mul_sat(mul_sat(r.load.bits.worst, kNsPerS), 100) <=
         mul_sat(mul_sat(c.load_limit_percent, c.bitrate_bps), c.cycle_ns);
  if (!r.ok) {
    std::snprintf(msg, sizeof msg,
                  "bus budget: worst-case load %.1f %% (%lld bits per %.0f µs cycle at %lld kbit/s, "
                  "%zu drives%s) exceeds the %d %% limit (%.0f bits)",
                  100.0 * r.load.load_worst, static_cast<long long>(r.load.bits.worst),
                  static_cast<double>(c.cycle_ns) / 1000.0, static_cast<long long>(c.bitrate_bps / 1000),
                  c.drives.size(), c.ati_ft ? " + F/T sensor" : "", c.load_limit_percent,
                  static_cast<double>(c.load_limit_percent) * static_cast<double>(c.bitrate_bps) *
                      static_cast<double>(c.cycle_ns) / (100.0 * kNsPerS));
    r.message = msg;
  }
  return r;
}

int max_drives_per_bus(const DrivePdoSet& drive, int64_t bitrate_bps, int64_t cycle_ns, int load_limit_percent,
                       bool worst_case, int sync_bytes) {
  const FrameBits d = drive_bits(drive);
  const int64_t per_drive = worst_case ? d.worst : d.nominal;
  const int64_t sync = worst_case ? frame_bits_worst(sync_bytes) : frame_bits_nominal(sync_bytes);
  // ⌊(limit/100 · bitrate · T_ns/1e9 − sync) / per_drive⌋, scaled by 100·1e9.
  if (bitrate_bps <= 0 || cycle_ns <= 0 || load_limit_percent <= 0 || per_drive <= 0) return 0;
  const Wide budget = mul_sat(mul_sat(load_limit_percent, bitrate_bps), cycle_ns) - Wide{sync} * kNsPerS * 100;
  if (budget < 0) return 0;
  const Wide drives = budget / (Wide{per_drive} * kNsPerS * 100);
  return drives > INT32_MAX ? INT32_MAX : static_cast<int>(drives);
}

}  // namespace torquelab::canopen
