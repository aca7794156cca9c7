// CAN bus budget (docs/canopen.md §13): bit times per frame and the per-cycle load of a
// bus configuration, with the check the master runs before it starts: Σ worst-case bits per
// cycle ≤ 80 % of bitrate · T, else refuse.
//
// Classical CAN, 11-bit ID, n data bytes, including the 3-bit intermission:
//   nominal (no stuffing)   47 + 8n bits
//   worst-case stuffing     55 + 10n bits   (stuff bits ⌊(33 + 8n)/4⌋; Davis et al., Real-Time
//                                            Systems 35(3), 2007)
// 29-bit IDs: 67 + 8n nominal, 80 + 10n worst case.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace torquelab::canopen {

/// Pre: 0 ≤ n ≤ 8 data bytes.
inline constexpr int frame_bits_nominal(int n, bool extended_id = false) { return (extended_id ? 67 : 47) + 8 * n; }
inline constexpr int frame_bits_worst(int n, bool extended_id = false) { return (extended_id ? 80 : 55) + 10 * n; }

/// Bits of a list of frames (data lengths in bytes), 11-bit IDs.
struct FrameBits {
  int64_t nominal = 0;
  int64_t worst = 0;
};
FrameBits frames_bits(const std::vector<int>& data_lengths);

/// The PDOs one drive exchanges per cycle (data bytes of each frame).
struct DrivePdoSet {
  std::vector<int> rpdo_bytes;  // master → drive
  std::vector<int> tpdo_bytes;  // drive → master
};

struct BusConfig {
  int64_t bitrate_bps = 1'000'000;
  int64_t cycle_ns = 1'000'000;  // SYNC period T
  int sync_bytes = 0;            // 0, or 1 with a SYNC counter (0x1019 ≥ 2)
  std::vector<DrivePdoSet> drives;
  bool ati_ft = false;          // ATI Net CAN OEM sample: DLC-0 request + 8-byte + 6-byte reply
  int load_limit_percent = 80;  // keep the rest for SDO, EMCY, heartbeats, retransmissions
};

struct BusLoad {
  FrameBits bits;             // per cycle
  int64_t capacity_bits = 0;  // bitrate · T (rounded down)
  double load_nominal = 0;    // bits.nominal / (bitrate · T)
  double load_worst = 0;
};
BusLoad bus_load(const BusConfig& c);

struct BusCheck {
  bool ok = false;
  BusLoad load;
  std::string message;  // on refusal: the computed worst-case load and the limit
};
/// Refuses (ok = false) when worst-case bits per cycle exceed load_limit_percent of
/// bitrate · T; also refuses a non-positive bitrate or period and a limit outside 0..100 %.
/// Exact integer arithmetic (128-bit: no overflow for any int64 rate and period).
BusCheck check_bus_budget(const BusConfig& c);

/// drives = ⌊(limit · bitrate · T − SYNC) / bits_per_drive⌋ for identical drives (no F/T),
/// with the worst-case or nominal bit counts.
int max_drives_per_bus(const DrivePdoSet& drive, int64_t bitrate_bps, int64_t cycle_ns, int load_limit_percent,
                       bool worst_case, int sync_bytes = 0);

}  // namespace torquelab::canopen
