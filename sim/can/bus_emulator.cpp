#include "sim/can/bus_emulator.h"

#include <algorithm>
#include <poll.h>

#include <cerrno>

#include "hal/can/canopen/cob_id.h"

namespace torquelab::can::emulator {

BusEmulator::BusEmulator(CanPort& port) : port_(port), sink_(port) {}

void BusEmulator::PortSink::send(const can_frame& f) {
  const SendStatus s = port.send(f);
  if (s.ok())
    ++stats.sent;
  else if (s.result == SendResult::tx_queue_full)
    ++stats.tx_dropped;
  else
    ++stats.tx_errors;
}

void BusEmulator::power_on(int64_t now_ns) {
  for (EmulatedNode* n : nodes_) n->on_time(now_ns);
  for (EmulatedNode* n : nodes_) n->power_on();
}

int BusEmulator::next(ReceivedFrame& rx) {
  const ReceiveStatus s = port_.receive(rx);
  if (s.result == ReceiveResult::empty) return 0;
  if (s.result == ReceiveResult::error) {
    last_error_ = s.message();
    return -1;
  }
  ++sink_.stats.received;
  if (rx.frame.can_id == canopen::cob::kSync && rx.frame.len <= 1) ++sink_.stats.syncs;
  return 1;
}

int BusEmulator::take(std::vector<ReceivedFrame>& out) {
  int count = 0, r;
  ReceivedFrame rx;
  while ((r = next(rx)) > 0) {
    ++count;
    out.push_back(rx);
  }
  return r < 0 ? -1 : count;
}

void BusEmulator::feed(const ReceivedFrame& rx) {
  if (frame_stamps_)
    for (EmulatedNode* n : nodes_) n->set_time(rx.monotonic_stamp.count());  // when it was put on the bus
  for (EmulatedNode* n : nodes_) n->on_frame(rx.frame);
}

int64_t BusEmulator::next_deadline_ns() const {
  int64_t next = INT64_MAX;
  for (const EmulatedNode* n : nodes_) next = std::min(next, n->next_deadline_ns());
  return next;
}

void BusEmulator::tick(int64_t now_ns) {
  for (EmulatedNode* n : nodes_) n->on_time(now_ns);
}

int BusEmulator::pump(int64_t now_ns) {
  for (EmulatedNode* n : nodes_) n->set_time(now_ns);  // frames below are stamped with this time
  int count = 0, r;
  ReceivedFrame rx;
  while ((r = next(rx)) > 0) {
    ++count;
    feed(rx);
  }
  if (r < 0) return -1;
  tick(now_ns);  // then the timers (heartbeats, deadlines)
  return count;
}

bool BusEmulator::run(const std::atomic<bool>& stop, std::chrono::milliseconds tick) {
  power_on(monotonic_now().count());
  while (!stop.load(std::memory_order_relaxed)) {
    pollfd p{port_.fd(), POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(tick.count()));
    if (r < 0 && errno != EINTR) {
      last_error_ = "poll on the CAN port failed";
      return false;
    }
    if (p.revents & (POLLHUP | POLLERR)) {
      last_error_ = "the CAN port " + port_.name() + " hung up (hub gone?)";
      return false;
    }
    if (pump(monotonic_now().count()) < 0) return false;
  }
  return true;
}

}  // namespace torquelab::can::emulator
