# Two-link planar arm with closed-form dynamics (analytic tests). No F/T sensor.
name: planar2
urdf: planar2.urdf
base_frame: base
tip_frame: tip
task_axes: [0, 1]                # the task is the tip position in the plane (x, y)
gravity: [0.0, -9.81, 0.0]
joints:
  - {name: joint1, position: [-3.1, 3.1], velocity: 5.0, torque: 50}
  - {name: joint2, position: [-3.1, 3.1], velocity: 5.0, torque: 50}
soft_limit_margin: 0.05
torque_rate_limit: 1000.0
home: [0.3, 0.6]
gains:
  stiffness: [100, 50]
  damping: [20, 10]
# The simulated arm; every key: docs/simulation.md.
sim:
  # Realistic with the iiwa14's drives (its can.yaml: 65536 counts × gear 100, 0.01 N·m torque
  # step, a CiA 402 drive's one-cycle delay) and its assumed friction and ripple
  # (../iiwa14/robot.yaml, docs/simulation.md); no F/T sensor. `plant: ideal` (or --plant ideal)
  # switches them off: the closed-form tests of these textbook arms run ideal.
  plant: realistic
  joint_damping: 0.0
  coulomb_friction: 0.15
  friction_velocity: 0.2
  stribeck_friction: 0.05
  stribeck_velocity: 0.1
  stop_stiffness: 20000.0
  stop_dissipation: 1.0
  tip_radius: 0.01
  table: {enabled: false, height: 0.0, stiffness: 1.0e8, dissipation: 1.0, static_friction: 0.5, dynamic_friction: 0.4, transition_velocity: 0.01}
  encoder_resolution: 9.587379924285257e-07
  torque_resolution: 0.01
  command_delay: 1
  torque_ripple: 0.01
  ripple_periods: 500
  seed: 1
