# can.yaml for torquelab-arm-emulator (format: hal/can/master/can_config.h): the iiwa14 on
# four buses of the userspace hub (3 + 3 + 1 drives, the F/T sensor on its own bus).
#   torquelab-arm-emulator --robot robots/iiwa14/robot.yaml --can tests/sim/can/arm/data/can.yaml
# Rated torques are chosen for the CST resolution: 1 ‰ of 0x6076 through the gear is the
# smallest joint-torque step (here ≤ 1 mN·m on the light wrist joints, 6.4 mN·m on the
# shoulder), so a pure gravity-compensation hold does not drift; the 32767 ‰ range still
# covers each joint's gravity load at home.
cycle_hz: 1000
master_node: 1
heartbeat_timeout_ms: 250
drive_heartbeat_ms: 100
rx_wait_us: 20000
buses:
  - {name: can0, kind: hub}
  - {name: can1, kind: hub}
  - {name: can2, kind: hub}
  - {name: can3, kind: hub}
joints:
  - {name: iiwa_joint_1, bus: can0, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 40}
  - {name: iiwa_joint_2, bus: can0, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 40}
  - {name: iiwa_joint_3, bus: can0, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 20}
  - {name: iiwa_joint_4, bus: can1, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 20}
  - {name: iiwa_joint_5, bus: can1, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 10}
  - {name: iiwa_joint_6, bus: can1, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 10,
     efficiency: 0.9}
  - {name: iiwa_joint_7, bus: can2, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 1,
     position_offset_inc: -1200}
ft_sensor:
  bus: can3
  base_id: 0x68
