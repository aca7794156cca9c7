// PlantJoints: the joints of ONE sim::Plant (the Simbody arm) behind one JointPlant adapter
// per joint, so that every emulated CiA 402 drive of the arm — on whichever bus — drives the
// same multibody system.
//
// Stepping: one SYNC round = every drive's on_sync(). The plant steps ONCE per round, at the
// FIRST advance() of the round, under the torques every joint set in the previous round; the
// other advance() calls of the round do nothing. Each joint remembers the plant step it last
// saw (advances(i)): an advance() of a joint that has seen the latest step starts a new round
// and steps; one that has not (the round already stepped) only catches up. Drives that miss
// SYNCs (during bring-up, NMT resets) thus rejoin the rounds without stepping the plant twice. So all drives sample the same stepped state, whatever order the buses'
// SYNCs arrive in. Lockstep (step_round): one fixed step of the plant's dt (1 / cycle_hz of
// can.yaml). Real time (advance): the round's first drive passes the time since its previous
// SYNC, and the plant advances by that (sim::Plant::step_for): a real arm moves for the time
// that really passed, so a late SYNC shows in the positions as it would on the arm.
//
// Brakes (like sim/sim_backend.cpp's SimDrive): each joint has an "enabled" source (the
// drive node's state == Operation enabled; no source = always enabled), sampled at the step.
// A joint is braked unless its drive was enabled at this step AND at the previous one: the
// brake releases one SYNC period after the drive enters Operation enabled. That period is
// the brake release delay of a real drive; it is what lets the master's first torque command
// (sent once it sees Operation enabled) be applied as the brake opens — the brake release
// pre-loads the commanded torque, so a gravity-compensated arm does not sag. A drive leaving
// Operation enabled brakes its joint at the next step, or — with a brake engage delay
// (set_brake_engage_steps, the drive profile's brake_engage_ms) — that many steps later: in
// between the joint is unpowered (the drive applies no torque outside Operation enabled) and
// free, so it sags under gravity until the brake holds, as a real holding brake's closing time
// lets it. Brake changes re-initialise the integrator (only on change).
//
// Units: the adapter converts between the drive node's joint torque (motor torque · N,
// efficiency 1 in DriveNode) and the plant's: τ_plant = η · τ_drive, so the joint torque the
// master computes (t‰ · τ_rated · N · η) is the torque the plant gets. Positions reported to
// the drive include the position offset: q_drive = q + offset_inc · 2π / (inc_per_rev · N),
// so the master's (pos − offset) gives back q. Velocity is the plant's exact q̇.
//
// Not thread-safe: one thread (the pump thread) calls everything.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "sim/can/joint_plant.h"
#include "robots/description/robot.h"
#include "sim/plant.h"

namespace torquelab::can::emulator::arm {

class PlantJoints {
 public:
  /// Per-joint conversion between the drive's view and the plant's (see above).
  struct JointUnits {
    double efficiency = 1.0;  // η in (0, 1]
    double offset_rad = 0.0;  // added to q in what the drive reports
  };

  /// Builds the plant at the robot's home pose with `options` (dt = options.dt). Brakes start
  /// engaged (drives come up disabled). Throws what sim::Plant throws, std::invalid_argument
  /// for units.size() ≠ the robot's joint count or a bad efficiency.
  PlantJoints(const RobotDescription& robot, const sim::PlantOptions& options, std::vector<JointUnits> units);
  ~PlantJoints();
  PlantJoints(const PlantJoints&) = delete;
  PlantJoints& operator=(const PlantJoints&) = delete;

  int num_joints() const { return n_; }
  /// The adapter a DriveNode of joint i drives.
  JointPlant& joint(int i);
  /// Where joint i's brake decision comes from (configuration time; allocates).
  void set_enabled_source(int i, std::function<bool()> enabled);
  /// Steps joint i's brake takes to close after its drive leaves Operation enabled (0 = the
  /// next step). Configuration time.
  void set_brake_engage_steps(int i, int steps);

  sim::Plant& plant() { return *plant_; }
  const sim::Plant& plant() const { return *plant_; }
  uint64_t steps() const { return steps_; }
  /// The plant step joint i last saw at its advance() (== steps() once its SYNC of the round
  /// is handled).
  uint64_t advances(int i) const;
  bool braked(int i) const;
  /// Steps since the last step at which some joint was braked (0 while any brake is on).
  uint64_t released_steps() const { return released_steps_; }
  /// Puts the arm at (q, q̇) (sim::Plant::reset; braked joints get q̇ = 0). For tests.
  void reset(const double* q, const double* qd);
  /// Lockstep: one plant step of a whole SYNC round, under the torques every drive set for
  /// it (the drives latch first, then the owner steps, then the drives answer); every joint
  /// has then seen the step. The brakes follow the rule above.
  void step_round();
  /// Real time with no SYNC (a dead or frozen master): one step of dt_s under the torques the
  /// drives apply now (their last target, or none once a drive left Operation enabled), the
  /// brakes as at a SYNC round. The next SYNC round steps the rest of its interval only.
  void free_step(double dt_s);

 private:
  class Joint;
  void advance_from(int i, double dt_s);
  void step(double dt_s);  // dt_s > 0: step_for(dt_s), else one fixed step
  void refresh();

  int n_ = 0;
  std::unique_ptr<sim::Plant> plant_;
  std::vector<JointUnits> units_;
  std::vector<std::unique_ptr<Joint>> joints_;
  std::vector<std::function<bool()>> enabled_;
  std::vector<uint64_t> advances_;
  std::vector<int> enabled_steps_;   // consecutive steps the drive was seen enabled
  std::vector<int> disabled_steps_;  // consecutive steps the drive was seen not enabled
  std::vector<int> engage_steps_;    // brake closing delay per joint, steps
  std::unique_ptr<bool[]> brakes_;
  std::vector<double> tau_plant_;  // N·m, set by the drives, applied at the next step
  std::vector<double> q_, qd_;     // state after the last step
  uint64_t steps_ = 0;
  double free_s_ = 0;  // s the plant was moved by free_step() since the last SYNC round
  uint64_t released_steps_ = 0;
};

}  // namespace torquelab::can::emulator::arm
