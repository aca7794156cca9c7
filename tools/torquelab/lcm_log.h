// Reading an lcm-logger recording event by event, with errors a user can act on.
//
// The file format (LCM's eventlog, big-endian, one record per message, no file header):
//   int32 sync 0xEDA1DA01 | int64 event number | int64 timestamp (µs, the logger's wall clock
//   at receipt) | int32 channel length | int32 data length | channel bytes | data bytes
//
// LCM's own reader (lcm_eventlog_read_next_event) skips bytes silently until it finds a sync
// word, so a file that is no log at all reads as an empty log, and a damaged one loses events
// without a word. This reader refuses a file that does not begin with a record, and reports
// what it had to skip: a damaged span (resynchronised at the next sync word) and a truncated
// last record (lcm-logger killed mid-write) are kept in `problems`, not fatal.
// No LCM, no decoding of the payloads: that is the caller's (channels::decode).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace torquelab::cli {

struct LogEvent {
  int64_t event_number = 0;
  int64_t timestamp_us = 0;  // µs since the Unix epoch, lcm-logger's clock when it received the message
  std::string channel;
  std::vector<uint8_t> data;  // the LCM message (8-byte fingerprint + fields)
};

struct LcmLog {
  std::string path;
  uint64_t size_bytes = 0;
  std::vector<LogEvent> events;       // in file order
  std::vector<std::string> problems;  // what was skipped and where ("byte 1234: ..."); empty for a clean file
};

/// Not an LCM log (or unreadable): the message names the file, the byte offset and what was expected.
class LcmLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads the whole file. Throws LcmLogError when it cannot be opened, is empty, or does not
/// begin with an event record.
LcmLog read_lcm_log(const std::string& path);

}  // namespace torquelab::cli
