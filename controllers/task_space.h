// Everything a task-space controller plugin uses, by concept (this header only gathers them):
//   controllers/so3.h            rotation log/exp: the orientation error on SO(3)
//   controllers/task_reference.h TaskSpace (the declared task axes), TaskReference, task_error
//   controllers/workspace.h      Workspace: the arm's reach
//   controllers/pose_goal.h      PoseGoal: a pose goal the controller interpolates itself
//   controllers/trajectory.h     the quintic, JointGoal
//   controllers/task_params.h    with_task_gains (the parameters every task-space plugin declares), task_gains
//   controllers/task_guard.h     JointHeadroom, TaskGuard: near a singularity and the joint limits
//   controllers/task_torque.h    task_torque: τ = Jᵀ(Λ a + μ + p + F_extra) + Nᵀ τ₀
//   controllers/rate_shaper.h    RateShaper: within the torque-rate limit by slowing the task acceleration
//   controllers/friction.h       viscous friction compensation
// Tool-weight compensation and the tip-to-sensor transform: model/tool_load.h.
#pragma once

#include "controllers/friction.h"
#include "controllers/pose_goal.h"
#include "controllers/rate_shaper.h"
#include "controllers/so3.h"
#include "controllers/task_guard.h"
#include "controllers/task_params.h"
#include "controllers/task_reference.h"
#include "controllers/task_torque.h"
#include "controllers/trajectory.h"
#include "controllers/workspace.h"
