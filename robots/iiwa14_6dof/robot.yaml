# iiwa 14 with joint 3 locked at 0: the non-redundant 6-joint arm (same URDF).
name: iiwa14_6dof
urdf: ../iiwa14/iiwa14.urdf
locked_joints: {iiwa_joint_3: 0.0}
base_frame: iiwa_link_0
tip_frame: tool_tip
sensor_frame: ft_sensor
tool_frame: tool
gravity: [0.0, 0.0, -9.81]
joints:
  - {name: iiwa_joint_1, position: [-2.96705972839, 2.96705972839], velocity: 1.4835298641951802, torque: 320}
  - {name: iiwa_joint_2, position: [-2.09439510239, 2.09439510239], velocity: 1.4835298641951802, torque: 320}
  - {name: iiwa_joint_4, position: [-2.09439510239, 2.09439510239], velocity: 1.3089969389957472, torque: 176}
  - {name: iiwa_joint_5, position: [-2.96705972839, 2.96705972839], velocity: 2.2689280275926285, torque: 110}
  - {name: iiwa_joint_6, position: [-2.09439510239, 2.09439510239], velocity: 2.356194490192345, torque: 40}
  - {name: iiwa_joint_7, position: [-3.05432619099, 3.05432619099], velocity: 2.356194490192345, torque: 40}
soft_limit_margin: 0.05
torque_rate_limit: 1000.0
home: [0.0, 0.7853981633974483, -1.5707963267948966, 0.0, 0.7853981633974483, 0.0]
gains:                           # wrist gains bounded for 1 kHz stability (see robots/iiwa14/robot.yaml)
  stiffness: [600, 600, 400, 200, 100, 20]
  damping:   [40, 40, 30, 4, 4, 0.4]
# Contact-force reflex: per-axis limits on the contact wrench at the sensor (sensor frame,
# about its origin, the tool's weight removed). Beyond force/torque the supervisor hands the
# arm to `hold` in that cycle; beyond hal_force/hal_torque the HAL holds by itself (in case the
# supervisor does not). Recovery: `torquelab enable`, then switch. See docs/safety.md, "Contact-force reflex".
ft_limits:
  force: [40, 40, 40]            # N
  torque: [5, 5, 5]              # N·m
  hal_force: [80, 80, 80]        # N
  hal_torque: [10, 10, 10]       # N·m

# The simulated arm: the iiwa14's, each value's source in ../iiwa14/robot.yaml and
# docs/simulation.md (`plant: ideal` or `--plant ideal` switches the sensor, drive and friction
# effects off).
sim:
  plant: realistic
  joint_damping: 0.5
  coulomb_friction: 0.15
  friction_velocity: 0.2
  stribeck_friction: 0.05
  stribeck_velocity: 0.1
  stop_stiffness: 20000.0
  stop_dissipation: 1.0
  tip_radius: 0.01
  table: {enabled: true, height: 0.10, stiffness: 1.0e8, dissipation: 1.0, static_friction: 0.5, dynamic_friction: 0.4, transition_velocity: 0.01}
  encoder_resolution: 9.587379924285257e-07
  torque_resolution: 0.01
  command_delay: 1
  torque_ripple: 0.01
  ripple_periods: 500
  ft_noise: 0.1
  ft_bias: [0, 0, 0, 0, 0, 0]
  ft_bias_drift: 0.01
  joint_torque_noise: 0.05
  seed: 1
