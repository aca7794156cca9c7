// Shared by the emulator tests: a drive node on a 1-DOF joint with a frame buffer, driven by
// frames written in the can-utils notation of docs/canopen.md.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "can/canopen/frame_text.h"
#include "sim/can/drive_node.h"

namespace torquelab::can::emulator::test {

using canopen::test::frame_text;
using canopen::test::parse_frame;

inline std::vector<std::string> texts(const std::vector<can_frame>& frames) {
  std::vector<std::string> out;
  for (const auto& f : frames) out.push_back(frame_text(f));
  return out;
}

struct Bench {
  explicit Bench(DriveConfig c, double inertia = 0.001, double damping = 0.0)
      : joint(inertia, damping), node(c, joint, sink) {
    node.power_on();
    boot = texts(sink.take());
  }
  /// Sends `text`, returns what the node answered.
  std::vector<std::string> send(const std::string& text) {
    node.on_frame(parse_frame(text));
    return texts(sink.take());
  }
  /// One SDO exchange; "" when the node did not answer.
  std::string sdo(const std::string& request) {
    auto r = send(request);
    return r.size() == 1 ? r[0] : (r.empty() ? "" : "several frames: " + r[0] + " " + r[1]);
  }
  std::vector<can_frame> sync() {
    node.on_frame(parse_frame("080#"));
    return sink.take();
  }

  Integrator1Dof joint;
  FrameBuffer sink;
  DriveNode node;
  std::vector<std::string> boot;  // what power_on() sent
};

inline DriveConfig node_config(int node) {
  DriveConfig c;
  c.node = node;
  return c;
}

}  // namespace torquelab::can::emulator::test
