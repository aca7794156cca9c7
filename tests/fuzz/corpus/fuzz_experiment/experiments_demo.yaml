# The demo tour of torquelab on the simulated iiwa14 (scripts/demo runs it):
#   torquelab experiment experiments/demo.yaml
# On the arm, change the one word `backend: sim` to `backend: can` (or pass --backend can).
# joint PD to the start pose → computed-torque pose goals → hybrid press (10 N) and slide
# (20 cm) on the table → null-space elbow motion → hold; switching live between them.
name: demo
robot: robots/iiwa14/robot.yaml
backend: sim
hal:
  mode: realtime
  # The HAL's default command watchdog is 20 ms. The supervisor is not a real-time process,
  # and on a shared 2-core VM it misses that deadline now and then, so the demo allows 60 ms.
  watchdog_ms: 60
steps:
  - say: "1. enable (the supervisor takes over in hold), joint PD to the start pose"
  - enable
  - switch: joint_pd
  - goal: {joint: [0, 0.7853981633974483, 0, -1.5707963267948966, 0, 0.7853981633974483, 0], duration: 1.5}
  - wait: 2

  - say: "2. computed torque (task space): two pose goals, quintic profiles"
  - switch: {to: computed_torque, blend_ms: 200}
  - goal: {pose: [0.55, 0.15, 0.30], quat: [0, 0, 1, 0], duration: 1.5}   # tool pointing down
  - wait: 2
  - goal: {pose: [0.58, 0, 0.148], rpy: [0, 3.141592653589793, 0], duration: 1.5}   # back above the table
  - wait: 2

  - say: "3. hybrid force/position: approach the table, press 10 N, slide 20 cm at 5 cm/s"
  # The plugin's shipped parameters (its remedies for a stiff surface; docs/controllers.md, "Safe defaults").
  - switch: {to: hybrid_force_position, blend_ms: 200}
  - goal: {wrench: [0, 0, -10, 0, 0, 0], axes: z, duration: 0}
  - wait: 3
  - goal: {pose: [0.58, 0.2, 0.11], quat: [0, 0, 1, 0], duration: 4}
  - wait: 5

  - say: "4. lift off with computed torque, then null-space control: elbow +0.5 rad, tip held"
  - switch: {to: computed_torque, blend_ms: 300}
  - goal: {pose: [0.45, 0, 0.25], quat: [0, 0, 1, 0], duration: 1.5}
  - wait: 2
  - switch: {to: nullspace, blend_ms: 200}
  - goal: {posture: [0, 0.7, 0.5, -1.5, 0, 0.9, 0], duration: 2.5}
  - wait: 3

  - say: "5. back to hold; the supervisor's view"
  - switch: {to: hold, blend_ms: 200}
  - wait: 0.5
  - status
  - disable
