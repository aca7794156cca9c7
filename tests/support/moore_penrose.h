// The Moore–Penrose null-space projector: the physically wrong one (A = I), for the tests that
// show the dynamically consistent Nᵀ is the one that leaves the task undisturbed.
#pragma once

#include "controllers/controller.h"

namespace torquelab {

/// Moore–Penrose (A = I) null-space projector for torques, Nᵀ_MP = I − Jᵀ (J⁺)ᵀ with
/// J⁺ = Jᵀ (J Jᵀ)⁻¹. Not dynamically consistent: test-only comparison (docs/architecture.md §1).
inline void moore_penrose_projector(const ModelData& m, MatrixN& N_T) {
  const MatrixT JJt = m.J_task * m.J_task.transpose();
  const MatrixNT J_pinv = m.J_task.transpose() * JJt.inverse();
  N_T.setIdentity(m.J_task.cols(), m.J_task.cols());
  N_T.noalias() -= m.J_task.transpose() * J_pinv.transpose();
}

}  // namespace torquelab
