# KUKA LBR iiwa 14 R820 with wrist F/T sensor and a 0.5 kg spherical-tip tool.
# Paths are relative to this file. Units SI, angles rad.
name: iiwa14
urdf: iiwa14.urdf
base_frame: iiwa_link_0          # task-space quantities are expressed in this frame
tip_frame: tool_tip              # default task point (J, pose, Λ are at its origin)
sensor_frame: ft_sensor          # wrist F/T sensor frame; omit for an arm without sensor
tool_frame: tool                 # body welded to the sensor (sim reads the weld reaction)
gravity: [0.0, 0.0, -9.81]       # m/s², in the base frame

# Per-joint limits, base to tip. position: hard limits; the HAL holds at soft limits
# (hard limits shrunk by soft_limit_margin).
joints:
  - {name: iiwa_joint_1, position: [-2.96705972839, 2.96705972839], velocity: 1.4835298641951802, torque: 320}
  - {name: iiwa_joint_2, position: [-2.09439510239, 2.09439510239], velocity: 1.4835298641951802, torque: 320}
  - {name: iiwa_joint_3, position: [-2.96705972839, 2.96705972839], velocity: 1.7453292519943295, torque: 176}
  - {name: iiwa_joint_4, position: [-2.09439510239, 2.09439510239], velocity: 1.3089969389957472, torque: 176}
  - {name: iiwa_joint_5, position: [-2.96705972839, 2.96705972839], velocity: 2.2689280275926285, torque: 110}
  - {name: iiwa_joint_6, position: [-2.09439510239, 2.09439510239], velocity: 2.356194490192345, torque: 40}
  - {name: iiwa_joint_7, position: [-3.05432619099, 3.05432619099], velocity: 2.356194490192345, torque: 40}
soft_limit_margin: 0.05          # rad
torque_rate_limit: 1000.0        # N·m/s per joint (1 N·m per ms)

home: [0.0, 0.7853981633974483, 0.0, -1.5707963267948966, 0.0, 0.7853981633974483, 0.0]

# Defaults for joint-space controllers (joint_pd, hold). The wrist joints are light in this
# model (no reflected rotor inertia: M⁻¹ of joint 7 ≈ 866 1/(kg·m²) at home), so a discrete
# 1 kHz damper is stable only for b·dt·M⁻¹ < ~1 (with a one-cycle delay < 0.5): joint 7 needs
# b < 0.58, joints 5 and 6 b < 9. Critically damped there at these stiffnesses.
gains:
  stiffness: [600, 600, 400, 400, 200, 100, 20]      # N·m/rad
  damping:   [40, 40, 30, 30, 4, 4, 0.4]             # N·m·s/rad

# Contact-force reflex: per-axis limits on the contact wrench at the sensor (sensor frame,
# about its origin, the tool's weight removed). Beyond force/torque the supervisor hands the
# arm to `hold` in that cycle; beyond hal_force/hal_torque the HAL holds by itself (in case the
# supervisor does not). Recovery: `torquelab enable`, then switch. See docs/safety.md, "Contact-force reflex".
ft_limits:
  force: [40, 40, 40]            # N
  torque: [5, 5, 5]              # N·m
  hal_force: [80, 80, 80]        # N
  hal_torque: [10, 10, 10]       # N·m

velocity_estimate:               # the controllers' joint velocity (docs/velocity.md)
  source: auto                   # auto: a model-based observer when the HAL's q̇ is a difference of
                                 # encoder counts (backend can), the HAL's q̇ otherwise; hal; observer
  observer_hz: 20                # Hz, its three error poles; at 1 kHz it passes 1/86 of the count
                                 # noise power of the backward difference
  contact_deadband: 1.0          # N (N·m × 0.1): the F/T contact wrench in the observer's prediction,
                                 # soft-thresholded by this: in free space the sensor's noise is no contact

# The simulated arm (torquelab-hal --backend sim, and the emulated arm behind --backend can):
# every key, and where each value comes from: docs/simulation.md. `plant: ideal` (or
# `--plant ideal`) switches off every effect of a real sensor chain and drive below, leaving the
# rigid bodies, joint_damping, the stops and the table: for the closed-form tests.
sim:
  plant: realistic
  joint_damping: 0.5             # N·m·s/rad, viscous, every joint (URDF <dynamics damping>)
  # Joint friction beyond the viscous part: assumed (no identification of this arm here), at the
  # level a joint-torque loop leaves on a torque-controlled arm (a few tenths of the 0.3–1.3 N·m
  # identified on a Franka Panda's joints, Gaz et al., RA-L 2019), and small enough that the 1 ms
  # fixed step stays stable on the light wrist at twice the friction.
  coulomb_friction: 0.15         # N·m, smooth (tanh) Coulomb friction amplitude
  friction_velocity: 0.2         # rad/s, tanh transition velocity
  stribeck_friction: 0.05        # N·m above the Coulomb level at rest
  stribeck_velocity: 0.1         # rad/s
  stop_stiffness: 20000.0        # N·m/rad, joint stops at the hard limits
  stop_dissipation: 1.0          # s/rad
  tip_radius: 0.01               # m, contact sphere at tip_frame
  table:
    enabled: true
    height: 0.10                 # m, table surface z in the base frame (half-space below)
    stiffness: 1.0e8             # Pa, compliant contact modulus
    dissipation: 1.0             # s/m
    static_friction: 0.5
    dynamic_friction: 0.4
    transition_velocity: 0.01    # m/s; >= 0.01 so friction does not chatter at 1 ms steps
  # The drives (can.yaml beside this file states their resolution):
  encoder_resolution: 9.587379924285257e-07  # rad: 2π / (65536 counts per motor turn × gear 100)
  torque_resolution: 0.01        # N·m: 0x6071 is in ‰ of the rated torque, 10 N·m at the joint
                                 # (joints 1–4; the wrist's are finer: the coarsest is used)
  command_delay: 1               # steps: a CiA 402 drive applies the target written after SYNC k at SYNC k+1
  torque_ripple: 0.01            # share of the torque: assumed, 1 % (a permanent-magnet motor
  ripple_periods: 500            # with 5 pole pairs behind the 100:1 gear)
  # The wrist F/T sensor: assumed, 3 counts of the ATI board's 1/32 N as the emulated board
  # reports it (take the real sensor's resolution from its calibration sheet), and a slow drift.
  ft_noise: 0.1                  # N (and N·m × 0.1), std dev of white sensor noise
  ft_bias: [0, 0, 0, 0, 0, 0]    # N, N·m; constant sensor bias until tare
  ft_bias_drift: 0.01            # N/√s, the bias's random walk
  # The joint torque sensors (the iiwa has one in every joint): assumed, white, no data sheet here.
  joint_torque_noise: 0.05       # N·m, std dev; what joint_state_t.torque_measured reads
  seed: 1                        # the noise's seed (torquelab-hal --seed)
