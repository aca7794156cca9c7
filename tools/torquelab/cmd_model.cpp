// `torquelab model`: the model set at one (q, q̇), as JSON or readable text.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "model/model.h"
#include "torquelab/args.h"

namespace torquelab::cli {
namespace {

template <typename M>
nlohmann::json rows(const M& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    out.push_back(row);
  }
  return out;
}

template <typename V>
nlohmann::json vec(const V& v) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}

template <typename M>
void print_matrix(const char* name, const M& m) {
  std::printf("%s (%ldx%ld):\n", name, static_cast<long>(m.rows()), static_cast<long>(m.cols()));
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    std::printf("  ");
    for (Eigen::Index c = 0; c < m.cols(); ++c) std::printf("%12.6f", m(r, c));
    std::printf("\n");
  }
}

}  // namespace

int cmd_model(const Args& args) {
  const Options opt("model", args);
  const RobotDescription robot = load_robot(opt.require("robot"));
  const int n = robot.config.num_joints();
  Model model(robot, opt.get("tip").value_or(""));
  const std::vector<double> q = parse_numbers(opt.require("q"), "q", n);
  const std::vector<double> qd = opt.get("qd") ? parse_numbers(*opt.get("qd"), "qd", n) : std::vector<double>(n, 0.0);
  ModelData d = model.make_data();
  model.compute(Eigen::Map<const Eigen::VectorXd>(q.data(), n), Eigen::Map<const Eigen::VectorXd>(qd.data(), n), d);

  const Eigen::Vector4d quat(d.tip_quaternion.w(), d.tip_quaternion.x(), d.tip_quaternion.y(), d.tip_quaternion.z());
  if (opt.flag("json")) {
    nlohmann::json j;
    j["robot"] = robot.config.name;
    j["gravity"] = robot.config.gravity;
    j["tip_frame"] = model.tip_frame();
    j["q"] = q;
    j["qd"] = qd;
    j["pose"] = {{"position", vec(d.tip_position)}, {"quaternion_wxyz", vec(quat)}, {"rotation", rows(d.tip_rotation)}};
    j["J"] = rows(d.J);
    j["Jdot_qd"] = vec(d.Jdot_qd);
    j["M"] = rows(d.M);
    j["c"] = vec(d.c);
    j["g"] = vec(d.g);
    j["task_axes"] = robot.config.task_axes;
    j["task_singular"] = d.task_singular;
    j["task_min_singular_value"] = d.task_min_singular_value;
    j["Lambda"] = rows(d.task_inertia);
    j["mu"] = vec(d.task_coriolis);
    j["p"] = vec(d.task_gravity);
    j["Jbar"] = rows(d.dyn_consistent_inverse);
    j["N_T"] = rows(d.nullspace_projector);
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("robot %s, tip frame %s, %d joints\n", robot.config.name.c_str(), model.tip_frame().c_str(), n);
  print_matrix("q (rad)", Eigen::Map<const Eigen::RowVectorXd>(q.data(), n));
  print_matrix("qd (rad/s)", Eigen::Map<const Eigen::RowVectorXd>(qd.data(), n));
  print_matrix("tip position (m, base frame)", d.tip_position.transpose());
  print_matrix("tip quaternion (w x y z)", quat.transpose());
  print_matrix("J  [v; w]", d.J);
  print_matrix("Jdot*qd", d.Jdot_qd.transpose());
  print_matrix("M (kg m^2)", d.M);
  print_matrix("c (N m)", d.c.transpose());
  print_matrix("g (N m)", d.g.transpose());
  if (d.task_singular) {
    std::printf("task Jacobian singular (smallest singular value %.3g): Lambda, mu, p, Jbar, N_T undefined\n",
                d.task_min_singular_value);
    return 0;
  }
  std::printf("smallest singular value of the task Jacobian: %.4f\n", d.task_min_singular_value);
  print_matrix("Lambda (task inertia)", d.task_inertia);
  print_matrix("mu (task Coriolis)", d.task_coriolis.transpose());
  print_matrix("p (task gravity)", d.task_gravity.transpose());
  print_matrix("Jbar (dynamically consistent inverse)", d.dyn_consistent_inverse);
  print_matrix("N_T (null-space projector)", d.nullspace_projector);
  return 0;
}

}  // namespace torquelab::cli
