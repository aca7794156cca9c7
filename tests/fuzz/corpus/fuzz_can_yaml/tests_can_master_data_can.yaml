# Example can.yaml (format: hal/can/master/can_config.h): a 7-joint arm at 1 kHz on three
# 1 Mbit/s buses (3 + 3 + 1 drives, docs/canopen.md §13) and the F/T sensor on a fourth.
cycle_hz: 1000
master_node: 1
heartbeat_timeout_ms: 250
drive_heartbeat_ms: 100
buses:
  - {name: can0, kind: socketcan, bitrate: 1000000}
  - {name: can1, kind: socketcan}
  - {name: can2, kind: socketcan}
  - {name: can3, kind: socketcan}
joints:
  - {name: iiwa_joint_1, bus: can0, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 1200}
  - {name: iiwa_joint_2, bus: can0, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 1200}
  - {name: iiwa_joint_3, bus: can0, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 800}
  - {name: iiwa_joint_4, bus: can1, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 160, rated_torque_mNm: 800}
  - {name: iiwa_joint_5, bus: can1, node: 3, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 640}
  - {name: iiwa_joint_6, bus: can1, node: 4, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 400,
     max_torque_permille: 3000, efficiency: 0.9}
  - {name: iiwa_joint_7, bus: can2, node: 2, encoder_counts_per_rev: 65536, gear_ratio: 100, rated_torque_mNm: 400,
     position_offset_inc: -1200}
ft_sensor:
  bus: can3
  base_id: 0x68
  frame: ft_sensor
