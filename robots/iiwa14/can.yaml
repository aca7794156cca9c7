# The iiwa14's CAN side for `torquelab-hal --backend can` (format: hal/can/master/can_config.h).
# 1 kHz SYNC, 1 Mbit/s: 3 drives per bus at worst-case stuffing (docs/canopen.md §13), so the
# 7 joints take three buses (3 + 3 + 1) and the wrist F/T sensor has a fourth to itself.
# On the lab PC these are SocketCAN interfaces; with `--can-hub` (the emulator) hub buses of
# the same names. [EDS] values below are this stack's emulated drives': take the real ones
# from the drives' EDS files before the first run on the arm.
#
# Units: joint torque = permille/1000 · rated_torque · gear_ratio · efficiency, so joints 1–4
# resolve 0.01 N·m (10 N·m joint-side rated) and reach 320 N·m at 32000 ‰; joint 5 resolves
# 0.004 N·m, joints 6–7 0.002 N·m. Position: 65536 counts/rev × gear 100 → ≈ 1e-6 rad.
cycle_hz: 1000
master_node: 1
# Faults are what real CANopen stacks fault on (hal/can/master/can_master.h): heartbeat loss,
# EMCY, a statusword fault, an NMT state change, TPDO1 silence; a late or missing TPDO1 is
# counted (hal_status_t.tpdo_late / tpdo_missing), never a fault by itself.
drive_heartbeat_ms: 20       # 0x1017 of every drive
heartbeat_timeout_ms: 60     # the master's consumer: 3 drive heartbeat periods
master_heartbeat_ms: 10      # the master's own heartbeat
drive_watch_master_ms: 30    # 0x1016:1: a dead master's last torque acts ≈ 30 ms, then quick stop (0x6007 = 3)
tpdo_timeout_ms: 10          # a drive owing its TPDO1 longer than this → Fault
rx_wait_us: 500          # read() waits up to 0.5 ms for the TPDOs answering the last SYNC
# q̇ from the encoder counts (hal/can/master/cia402_drive.h, docs/can.md "Joint velocity"):
# backward_difference (half a cycle of lag), second_order (none, 2x the count noise), or
# tracking_observer (a third-order observer at velocity_observer_hz: no lag at constant
# acceleration, count noise 1/22 of the backward difference's at 40 Hz). The observer at 40 Hz
# makes the demo tour over the emulator smooth in lockstep (the hybrid press from 24 % of cycles
# changing a torque by > 0.5 N·m to 0.5 %, p99 1.0 → 0.11 N·m), but in real time on a loaded
# 2-core host joint PD then runs the light wrist (joint 5) into its velocity limit (RealtimeCanSmoke:
# it passes at 160 Hz, where the press is not smooth). So the HAL publishes the backward difference,
# and the supervisor gives the controllers a model-based observer's q̇ instead (robot.yaml
# velocity_estimate auto, docs/velocity.md).
velocity_estimate: backward_difference
velocity_observer_hz: 40
buses:
  - {name: can0, kind: socketcan, bitrate: 1000000}
  - {name: can1, kind: socketcan, bitrate: 1000000}
  - {name: can2, kind: socketcan, bitrate: 1000000}
  - {name: can3, kind: socketcan, bitrate: 1000000}
joints:
  - {name: iiwa_joint_1, bus: can0, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 100, max_torque_permille: 32000}
  - {name: iiwa_joint_2, bus: can0, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 100, max_torque_permille: 32000}
  - {name: iiwa_joint_3, bus: can0, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 100, max_torque_permille: 17600}
  - {name: iiwa_joint_4, bus: can1, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 100, max_torque_permille: 17600}
  - {name: iiwa_joint_5, bus: can1, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 40, max_torque_permille: 27500, velocity_observer_hz: 160}
  - {name: iiwa_joint_6, bus: can1, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 20, max_torque_permille: 20000, velocity_observer_hz: 160}
  - {name: iiwa_joint_7, bus: can2, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 20, max_torque_permille: 20000, velocity_observer_hz: 160}
ft_sensor:
  bus: can3
  base_id: 0x68
  frame: ft_sensor
