# A short tour of task-space control on the planar redundant arm (robots/planar3: 3 joints, the
# task is the tip's x, y, so a one-dimensional null space), where the theory can be checked by
# hand: joint PD → computed torque (ë + 20 ė + 100 e = 0 per task axis) → null-space posture
# motion (the tip stays). Runs on the simulation; in lockstep it is one run per file:
#   torquelab experiment experiments/planar3.yaml --mode lockstep
name: planar3
robot: robots/planar3/robot.yaml
backend: sim
hal:
  mode: realtime
  watchdog_ms: 60
  # The ideal plant: the theory's claims hold as stated (tip goal within 1 mm, the tip still while
  # the posture moves). On the realistic one (the robot file's, delete this line) the joints'
  # Coulomb friction, which no plugin compensates, leaves 3.9 mm at the last tip goal and drags the
  # tip by up to 3 cm while the posture moves (docs/controllers.md, "Known gaps").
  plant: ideal
steps:
  - say: "1. enable, joint PD to the start pose"
  - enable
  - switch: joint_pd
  - goal: {joint: [0.3, 1.0, 1.0], duration: 1}
  - wait: 1.5

  - say: "2. computed torque on the task x, y: two tip goals (the values of the declared axes)"
  - switch: {to: computed_torque, blend_ms: 200}
  - goal: {pose: [0.55, 0.65], duration: 1.5}
  - wait: 2
  - goal: {pose: [0.30, 0.80], duration: 1.5}
  - wait: 2

  - say: "3. null space: the posture folds the last joint, the tip stays at (0.30, 0.80)"
  - switch: {to: nullspace, blend_ms: 200}
  - goal: {posture: [0.3, 0.9, 1.6], duration: 2}
  - wait: 2.5

  - say: "4. back to hold"
  - switch: {to: hold, blend_ms: 200}
  - wait: 0.5
  - status
  - disable
