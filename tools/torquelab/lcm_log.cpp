#include "torquelab/lcm_log.h"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

namespace torquelab::cli {
namespace {

constexpr uint32_t kSync = 0xEDA1DA01;
constexpr size_t kHeader = 4 + 8 + 8 + 4 + 4;
// lcm-logger refuses channels longer than this (lcm_eventlog.c); a longer one is damage.
constexpr uint32_t kMaxChannel = 256;

uint64_t be(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

std::string hex(uint64_t v) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%08llX", static_cast<unsigned long long>(v));
  return b;
}

}  // namespace

LcmLog read_lcm_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LcmLogError("cannot open '" + path + "': " + std::strerror(errno));
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  LcmLog log;
  log.path = path;
  log.size_bytes = bytes.size();
  if (bytes.empty()) throw LcmLogError("'" + path + "' is empty (expected an lcm-logger recording)");
  const size_t n = bytes.size();
  auto sync_at = [&](size_t i) { return i + 4 <= n && be(&bytes[i], 4) == kSync; };
  if (!sync_at(0))
    throw LcmLogError("'" + path + "' is not an LCM log: byte 0 holds " +
                      (n >= 4 ? hex(be(&bytes[0], 4)) : std::string("less than 4 bytes")) +
                      ", expected the event sync word 0xEDA1DA01 (a file written by lcm-logger)");
  size_t i = 0;
  while (i < n) {
    if (!sync_at(i)) {  // damage: look for the next record
      size_t j = i + 1;
      while (j < n && !sync_at(j)) ++j;
      log.problems.push_back("byte " + std::to_string(i) + ": " + std::to_string(j - i) +
                             " bytes that are no event record skipped (expected the sync word 0xEDA1DA01)");
      i = j;
      continue;
    }
    if (n - i < kHeader) {
      log.problems.push_back("byte " + std::to_string(i) + ": the last record is truncated (" + std::to_string(n - i) +
                             " bytes, a header needs " + std::to_string(kHeader) + "): lcm-logger stopped mid-write");
      break;
    }
    const uint8_t* h = &bytes[i];
    LogEvent ev;
    ev.event_number = static_cast<int64_t>(be(h + 4, 8));
    ev.timestamp_us = static_cast<int64_t>(be(h + 12, 8));
    const uint32_t channel_len = static_cast<uint32_t>(be(h + 20, 4));
    const uint32_t data_len = static_cast<uint32_t>(be(h + 24, 4));
    if (channel_len == 0 || channel_len > kMaxChannel) {
      log.problems.push_back("byte " + std::to_string(i) + ": a record with channel length " +
                             std::to_string(channel_len) + " (expected 1.." + std::to_string(kMaxChannel) +
                             "): skipped as damage");
      i += 4;
      continue;
    }
    const uint64_t end = i + kHeader + uint64_t(channel_len) + data_len;
    if (end > n) {
      log.problems.push_back("byte " + std::to_string(i) + ": the last record is truncated (channel " +
                             std::to_string(channel_len) + " + data " + std::to_string(data_len) + " bytes, " +
                             std::to_string(n - i - kHeader) + " left): lcm-logger stopped mid-write");
      break;
    }
    ev.channel.assign(reinterpret_cast<const char*>(h + kHeader), channel_len);
    ev.data.assign(h + kHeader + channel_len, h + kHeader + channel_len + data_len);
    log.events.push_back(std::move(ev));
    i = static_cast<size_t>(end);
  }
  return log;
}

}  // namespace torquelab::cli
