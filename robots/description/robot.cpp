#include "robots/description/robot.h"

#include "robots/description/install_paths.h"

#include <urdf_parser/urdf_parser.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace torquelab {
namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw RobotConfigError(file.string() + ": " + what);
}

/// node[key] of a mapping (an empty section reads as an empty mapping); a scalar or a list
/// where the mapping belongs is refused naming `ctx` (yaml-cpp would throw BadSubscript).
YAML::Node child(const YAML::Node& node, const char* key, const std::filesystem::path& file, const std::string& ctx) {
  if (!node.IsMap() && !node.IsNull())
    fail(file, ctx + "expected a mapping with '" + key + "' (line " + std::to_string(node.Mark().line + 1) + "), got " +
                   (node.IsScalar() ? "'" + node.Scalar() + "'" : "a list"));
  return node[key];
}

template <typename T>
T get(const YAML::Node& node, const char* key, const std::filesystem::path& file, const std::string& ctx) {
  const YAML::Node v = child(node, key, file, ctx);
  if (!v) fail(file, ctx + "missing key '" + key + "'");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    std::ostringstream s;
    s << ctx << "key '" << key << "' has a value of the wrong type (line " << v.Mark().line + 1 << ")";
    fail(file, s.str());
  }
}

template <typename T>
T get_or(const YAML::Node& node, const char* key, T fallback, const std::filesystem::path& file,
         const std::string& ctx) {
  return child(node, key, file, ctx) ? get<T>(node, key, file, ctx) : fallback;
}

std::vector<double> get_vector(const YAML::Node& node, const char* key, size_t expected,
                               const std::filesystem::path& file, const std::string& ctx) {
  auto v = get<std::vector<double>>(node, key, file, ctx);
  if (expected && v.size() != expected)
    fail(file, ctx + "'" + key + "' has " + std::to_string(v.size()) + " values, expected " + std::to_string(expected));
  for (double x : v)
    if (!std::isfinite(x)) fail(file, ctx + "'" + key + "' contains a non-finite value");
  return v;
}

void require_positive(double v, const std::filesystem::path& file, const std::string& what) {
  if (!(v > 0) || !std::isfinite(v)) {
    std::ostringstream s;
    s << what << " = " << v << ", expected a finite value > 0";
    fail(file, s.str());
  }
}

Pose to_pose(const urdf::Pose& p) {
  Pose out;
  out.xyz = {p.position.x, p.position.y, p.position.z};
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  out.quat_wxyz = {w, x, y, z};
  return out;
}

// R(q) I R(q)^T for an inertia given in the inertial frame I, re-expressed in the link frame.
std::array<double, 6> rotate_inertia(const urdf::Inertial& in) {
  double x, y, z, w;
  in.origin.rotation.getQuaternion(x, y, z, w);
  const double R[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
  const double I[3][3] = {{in.ixx, in.ixy, in.ixz}, {in.ixy, in.iyy, in.iyz}, {in.ixz, in.iyz, in.izz}};
  double out[3][3] = {};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) out[a][b] += R[a][k] * I[k][l] * R[b][l];
  return {out[0][0], out[1][1], out[2][2], out[0][1], out[0][2], out[1][2]};
}

// Symmetric 3×3 positive definite (Sylvester) and physically realisable (triangle inequality).
bool inertia_valid(const std::array<double, 6>& i) {
  const double xx = i[0], yy = i[1], zz = i[2], xy = i[3], xz = i[4], yz = i[5];
  const double d1 = xx, d2 = xx * yy - xy * xy;
  const double d3 = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
  if (!(d1 > 0 && d2 > 0 && d3 > 0)) return false;
  const double eps = 1e-12 * (xx + yy + zz);
  return xx + yy + eps >= zz && xx + zz + eps >= yy && yy + zz + eps >= xx;
}

// A relative path that is not in the working directory is looked up in the installed share/torquelab
// and the source tree (install_paths.h), so `--robot robots/iiwa14/robot.yaml` works anywhere.
RobotConfig parse_yaml(const std::filesystem::path& given) {
  const std::filesystem::path file = install::data_file(given);
  if (!std::filesystem::exists(file)) fail(given, "robot config not found" + install::searched(given));
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    fail(file, std::string("malformed YAML: ") + e.what());
  }
  if (!root.IsMap()) fail(file, "expected a YAML mapping at the top level");
  RobotConfig c;
  c.config_file = file;
  c.name = get<std::string>(root, "name", file, "");
  c.urdf_file = file.parent_path() / get<std::string>(root, "urdf", file, "");
  c.base_frame = get<std::string>(root, "base_frame", file, "");
  c.tip_frame = get<std::string>(root, "tip_frame", file, "");
  c.sensor_frame = get_or<std::string>(root, "sensor_frame", "", file, "");
  c.tool_frame = get_or<std::string>(root, "tool_frame", "", file, "");
  if (c.sensor_frame.empty() != c.tool_frame.empty())
    fail(file, "sensor_frame and tool_frame must be given together (the tool is welded to the sensor)");
  const auto g = get_vector(root, "gravity", 3, file, "");
  c.gravity = {g[0], g[1], g[2]};

  const YAML::Node joints = root["joints"];
  if (!joints || !joints.IsSequence() || joints.size() == 0)
    fail(file, "'joints' must be a non-empty list of {name, position, velocity, torque}");
  for (size_t i = 0; i < joints.size(); ++i) {
    const std::string ctx = "joints[" + std::to_string(i) + "]: ";
    JointLimits j;
    j.name = get<std::string>(joints[i], "name", file, ctx);
    const auto pos = get_vector(joints[i], "position", 2, file, ctx);
    j.position_min = pos[0];
    j.position_max = pos[1];
    if (!(j.position_min < j.position_max)) fail(file, ctx + j.name + ": position limits [min, max] need min < max");
    j.velocity = get<double>(joints[i], "velocity", file, ctx);
    j.torque = get<double>(joints[i], "torque", file, ctx);
    require_positive(j.velocity, file, ctx + j.name + ": velocity limit");
    require_positive(j.torque, file, ctx + j.name + ": torque limit");
    c.joints.push_back(j);
  }
  const size_t n = c.joints.size();
  if (const YAML::Node locked = root["locked_joints"]) {
    if (!locked.IsMap()) fail(file, "'locked_joints' must map joint names to angles");
    for (const auto& kv : locked) {
      if (!kv.first.IsScalar()) fail(file, "locked_joints: a key that is not a joint name");
      c.locked_joints.emplace_back(kv.first.Scalar(),
                                   get<double>(locked, kv.first.Scalar().c_str(), file, "locked_joints: "));
    }
  }
  c.soft_limit_margin = get_or<double>(root, "soft_limit_margin", 0.05, file, "");
  if (!(c.soft_limit_margin >= 0)) fail(file, "soft_limit_margin must be >= 0");
  c.torque_rate_limit = get_or<double>(root, "torque_rate_limit", 1000.0, file, "");
  require_positive(c.torque_rate_limit, file, "torque_rate_limit");
  c.home = root["home"] ? get_vector(root, "home", n, file, "") : std::vector<double>(n, 0.0);
  if (const YAML::Node gains = root["gains"]) {
    c.stiffness = get_vector(gains, "stiffness", n, file, "gains: ");
    c.damping = get_vector(gains, "damping", n, file, "gains: ");
  } else {
    c.stiffness.assign(n, 100.0);
    c.damping.assign(n, 20.0);
  }
  if (root["viscous_friction"]) {
    c.viscous_friction = get_vector(root, "viscous_friction", n, file, "");
    for (double b : c.viscous_friction)
      if (b < 0) fail(file, "viscous_friction values must be >= 0 N·m·s/rad");
  }
  if (root["task_axes"]) {
    c.task_axes = get<std::vector<int>>(root, "task_axes", file, "");
    std::set<int> seen;
    for (int a : c.task_axes)
      if (a < 0 || a > 5 || !seen.insert(a).second)
        fail(file, "task_axes must be distinct indices 0..5 of [vx vy vz wx wy wz]");
    if (c.task_axes.empty()) fail(file, "task_axes must not be empty");
  }
  if (const YAML::Node fl = root["ft_limits"]) {
    if (!c.has_ft_sensor()) fail(file, "ft_limits given but the robot has no F/T sensor (sensor_frame)");
    if (!fl.IsMap()) fail(file, "ft_limits must be a mapping {force, torque, hal_force, hal_torque}");
    FtLimits& L = c.ft_limits;
    const std::pair<const char*, std::array<double, 3>*> items[] = {
        {"force", &L.force}, {"torque", &L.torque}, {"hal_force", &L.hal_force}, {"hal_torque", &L.hal_torque}};
    for (const auto& [key, dst] : items) {
      const auto v = get_vector(fl, key, 3, file, "ft_limits: ");
      for (int i = 0; i < 3; ++i) {
        require_positive(v[i], file, std::string("ft_limits.") + key + "[" + std::to_string(i) + "]");
        (*dst)[i] = v[i];
      }
    }
    static const char* axis[] = {"x", "y", "z"};
    auto check = [&](const char* hal, const char* sup, const std::array<double, 3>& h, const std::array<double, 3>& l,
                     const char* unit) {
      for (int i = 0; i < 3; ++i)
        if (h[i] < l[i]) {
          std::ostringstream m;
          m << "ft_limits." << hal << "[" << axis[i] << "] = " << h[i] << " " << unit << " is below " << sup << "["
            << axis[i] << "] = " << l[i] << " " << unit << ": expected the HAL's limit >= the supervisor's";
          fail(file, m.str());
        }
    };
    check("hal_force", "force", L.hal_force, L.force, "N");
    check("hal_torque", "torque", L.hal_torque, L.torque, "N·m");
    L.enabled = true;
  }
  if (const YAML::Node v = root["velocity_estimate"]) {
    const std::string ctx = "velocity_estimate: ";
    const std::string src = get_or<std::string>(v, "source", "auto", file, ctx);
    using Source = VelocityEstimate::Source;
    if (src == "auto")
      c.velocity_estimate.source = Source::kAuto;
    else if (src == "hal")
      c.velocity_estimate.source = Source::kHal;
    else if (src == "observer")
      c.velocity_estimate.source = Source::kObserver;
    else
      fail(file, "velocity_estimate.source is '" + src + "': expected auto, hal or observer");
    c.velocity_estimate.observer_hz = get_or<double>(v, "observer_hz", c.velocity_estimate.observer_hz, file, ctx);
    require_positive(c.velocity_estimate.observer_hz, file, "velocity_estimate.observer_hz");
    c.velocity_estimate.contact_deadband =
        get_or<double>(v, "contact_deadband", c.velocity_estimate.contact_deadband, file, ctx);
    if (!(c.velocity_estimate.contact_deadband >= 0 && c.velocity_estimate.contact_deadband <= 100))
      fail(file, "velocity_estimate.contact_deadband = " + std::to_string(c.velocity_estimate.contact_deadband) +
                     ": expected 0..100 N");
  }
  if (const YAML::Node s = root["sim"]) {  // (ideal_sim below lists what `plant: ideal` removes)
    SimConfig& sc = c.sim;
    const std::string ctx = "sim: ";
    const std::string plant = get_or<std::string>(s, "plant", "realistic", file, ctx);
    if (plant != "realistic" && plant != "ideal")
      fail(file, "sim.plant is '" + plant + "': expected realistic or ideal");
    sc.ideal = plant == "ideal";
    sc.joint_damping = get_or<double>(s, "joint_damping", sc.joint_damping, file, ctx);
    sc.coulomb_friction = get_or<double>(s, "coulomb_friction", sc.coulomb_friction, file, ctx);
    sc.friction_velocity = get_or<double>(s, "friction_velocity", sc.friction_velocity, file, ctx);
    sc.stop_stiffness = get_or<double>(s, "stop_stiffness", sc.stop_stiffness, file, ctx);
    sc.stop_dissipation = get_or<double>(s, "stop_dissipation", sc.stop_dissipation, file, ctx);
    sc.tip_radius = get_or<double>(s, "tip_radius", sc.tip_radius, file, ctx);
    sc.ft_noise = get_or<double>(s, "ft_noise", sc.ft_noise, file, ctx);
    sc.encoder_resolution = get_or<double>(s, "encoder_resolution", sc.encoder_resolution, file, ctx);
    sc.joint_torque_noise = get_or<double>(s, "joint_torque_noise", sc.joint_torque_noise, file, ctx);
    sc.seed = get_or<unsigned>(s, "seed", sc.seed, file, ctx);
    sc.ft_bias_drift = get_or<double>(s, "ft_bias_drift", sc.ft_bias_drift, file, ctx);
    sc.torque_resolution = get_or<double>(s, "torque_resolution", sc.torque_resolution, file, ctx);
    sc.torque_ripple = get_or<double>(s, "torque_ripple", sc.torque_ripple, file, ctx);
    sc.ripple_periods = get_or<double>(s, "ripple_periods", sc.ripple_periods, file, ctx);
    sc.stribeck_friction = get_or<double>(s, "stribeck_friction", sc.stribeck_friction, file, ctx);
    sc.stribeck_velocity = get_or<double>(s, "stribeck_velocity", sc.stribeck_velocity, file, ctx);
    sc.command_delay = get_or<int>(s, "command_delay", sc.command_delay, file, ctx);
    sc.payload = get_or<double>(s, "payload", sc.payload, file, ctx);
    sc.inertia_error = get_or<double>(s, "inertia_error", sc.inertia_error, file, ctx);
    sc.friction_scale = get_or<double>(s, "friction_scale", sc.friction_scale, file, ctx);
    // A misspelt key would silently leave an effect off: every key must be one of these.
    static const char* const kSimKeys[] = {"plant", "joint_damping", "coulomb_friction", "friction_velocity", "stop_stiffness",
                                           "stop_dissipation", "tip_radius", "table", "ft_noise", "ft_bias",
                                           "encoder_resolution", "joint_torque_noise", "seed", "ft_bias_drift", "torque_resolution",
                                           "torque_ripple", "ripple_periods", "stribeck_friction",
                                           "stribeck_velocity", "command_delay", "payload", "inertia_error",
                                           "friction_scale"};
    for (const auto& kv : s) {
      const std::string key = kv.first.as<std::string>();
      if (std::find_if(std::begin(kSimKeys), std::end(kSimKeys), [&](const char* k) { return key == k; }) ==
          std::end(kSimKeys)) {
        std::string expected;
        for (const char* k : kSimKeys) expected += std::string(expected.empty() ? "" : ", ") + k;
        fail(file, "sim: unknown key '" + key + "' (expected one of " + expected + ")");
      }
    }
    if (sc.ft_bias_drift < 0 || sc.torque_resolution < 0 || sc.stribeck_friction < 0 || sc.joint_torque_noise < 0)
      fail(file, "sim: ft_bias_drift, torque_resolution, stribeck_friction, joint_torque_noise must be >= 0");
    if (!(sc.torque_ripple >= 0 && sc.torque_ripple < 0.5))
      fail(file, "sim: torque_ripple " + std::to_string(sc.torque_ripple) + ": expected a share in [0, 0.5)");
    if (sc.torque_ripple > 0 && !(sc.ripple_periods > 0))
      fail(file, "sim: torque_ripple needs ripple_periods > 0 (periods per joint revolution)");
    require_positive(sc.stribeck_velocity, file, "sim: stribeck_velocity");
    if (!(sc.payload >= 0 && sc.payload <= 100))
      fail(file, "sim: payload " + std::to_string(sc.payload) + ": expected a mass in [0, 100] kg");
    if (!(sc.inertia_error >= 0 && sc.inertia_error < 0.5))
      fail(file, "sim: inertia_error " + std::to_string(sc.inertia_error) + ": expected a share in [0, 0.5)");
    if (!(sc.friction_scale >= 0 && sc.friction_scale <= 10))
      fail(file, "sim: friction_scale " + std::to_string(sc.friction_scale) + ": expected a factor in [0, 10]");
    if (sc.command_delay != 0 && sc.command_delay != 1)
      fail(file, "sim: command_delay " + std::to_string(sc.command_delay) + ": expected 0 or 1 (steps)");
    if (s["ft_bias"]) {
      const auto b = get_vector(s, "ft_bias", 6, file, ctx);
      std::copy(b.begin(), b.end(), sc.ft_bias.begin());
    }
    if (sc.joint_damping < 0 || sc.coulomb_friction < 0 || sc.ft_noise < 0 || sc.encoder_resolution < 0)
      fail(file, "sim: joint_damping, coulomb_friction, ft_noise, encoder_resolution must be >= 0");
    require_positive(sc.friction_velocity, file, "sim: friction_velocity");
    require_positive(sc.tip_radius, file, "sim: tip_radius");
    if (const YAML::Node t = s["table"]) {
      TableConfig& tc = sc.table;
      const std::string tctx = "sim.table: ";
      tc.enabled = get_or<bool>(t, "enabled", true, file, tctx);
      tc.height = get_or<double>(t, "height", tc.height, file, tctx);
      tc.stiffness = get_or<double>(t, "stiffness", tc.stiffness, file, tctx);
      tc.dissipation = get_or<double>(t, "dissipation", tc.dissipation, file, tctx);
      tc.static_friction = get_or<double>(t, "static_friction", tc.static_friction, file, tctx);
      tc.dynamic_friction = get_or<double>(t, "dynamic_friction", tc.dynamic_friction, file, tctx);
      tc.transition_velocity = get_or<double>(t, "transition_velocity", tc.transition_velocity, file, tctx);
      require_positive(tc.stiffness, file, "sim.table.stiffness");
      require_positive(tc.transition_velocity, file, "sim.table.transition_velocity");
      if (tc.dynamic_friction > tc.static_friction)
        fail(file, "sim.table: dynamic_friction must not exceed static_friction");
    }
  }
  return c;
}

}  // namespace

const LinkSpec* RobotDescription::find_link(const std::string& name) const {
  for (const auto& l : links)
    if (l.name == name) return &l;
  return nullptr;
}

const JointSpec* RobotDescription::joint_to(const std::string& child_link) const {
  for (const auto& j : joints)
    if (j.child == child_link) return &j;
  return nullptr;
}

RobotDescription load_robot(const std::filesystem::path& robot_yaml) {
  RobotDescription d;
  d.config = parse_yaml(robot_yaml);
  const RobotConfig& c = d.config;
  const auto& urdf_path = c.urdf_file;
  if (!std::filesystem::exists(urdf_path)) fail(robot_yaml, "URDF '" + urdf_path.string() + "' not found");
  std::ifstream in(urdf_path);
  std::stringstream buf;
  buf << in.rdbuf();
  urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(buf.str());
  if (!urdf) fail(urdf_path, "malformed URDF (urdfdom could not parse it)");

  urdf::LinkConstSharedPtr root = urdf->getLink(c.base_frame);
  if (!root) fail(robot_yaml, "base_frame '" + c.base_frame + "' is not a link of " + urdf_path.string());
  d.root_link = c.base_frame;

  std::map<std::string, double> locked(c.locked_joints.begin(), c.locked_joints.end());
  // Depth-first from the base, parents before children.
  std::vector<urdf::LinkConstSharedPtr> stack{root};
  while (!stack.empty()) {
    auto link = stack.back();
    stack.pop_back();
    LinkSpec ls;
    ls.name = link->name;
    if (link->inertial) {
      ls.has_inertial = true;
      ls.mass = link->inertial->mass;
      ls.com = {link->inertial->origin.position.x, link->inertial->origin.position.y,
                link->inertial->origin.position.z};
      ls.inertia = rotate_inertia(*link->inertial);
      if (link->name != c.base_frame) {
        require_positive(ls.mass, urdf_path, "link '" + ls.name + "' mass");
        if (!inertia_valid(ls.inertia))
          fail(urdf_path,
               "link '" + ls.name + "': inertia is not positive definite (or violates the triangle inequality)");
      }
    }
    d.links.push_back(ls);
    for (const auto& j : link->child_joints) {
      JointSpec js;
      js.name = j->name;
      js.parent = j->parent_link_name;
      js.child = j->child_link_name;
      js.origin = to_pose(j->parent_to_joint_origin_transform);
      const double an = std::sqrt(j->axis.x * j->axis.x + j->axis.y * j->axis.y + j->axis.z * j->axis.z);
      if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS) {
        if (!(an > 0)) fail(urdf_path, "joint '" + js.name + "' has a zero axis");
        js.type = JointSpec::Type::Revolute;
        js.axis = {j->axis.x / an, j->axis.y / an, j->axis.z / an};
        if (j->dynamics) js.damping = j->dynamics->damping;
        if (auto it = locked.find(js.name); it != locked.end()) {
          js.locked = true;
          js.locked_value = it->second;
          locked.erase(it);
        }
      } else if (j->type == urdf::Joint::FIXED) {
        js.type = JointSpec::Type::Fixed;
      } else {
        fail(urdf_path, "joint '" + js.name + "': only revolute, continuous and fixed joints are supported");
      }
      d.joints.push_back(js);
    }
    for (auto it = link->child_links.rbegin(); it != link->child_links.rend(); ++it) stack.push_back(*it);
  }
  // Reorder joints parents-before-children (the DFS above emits them in that order per link).
  if (!locked.empty()) fail(robot_yaml, "locked_joints names '" + locked.begin()->first + "', not a revolute joint");

  for (const auto* frame : {&c.tip_frame, &c.sensor_frame, &c.tool_frame})
    if (!frame->empty() && !d.find_link(*frame))
      fail(robot_yaml,
           "frame '" + *frame + "' is not a link below base_frame '" + c.base_frame + "' in " + urdf_path.string());

  // The actuated joints are the movable ones on the path base → tip, in order.
  std::vector<const JointSpec*> path;
  for (std::string link = c.tip_frame; link != c.base_frame;) {
    const JointSpec* j = d.joint_to(link);
    path.insert(path.begin(), j);
    link = j->parent;
  }
  for (const JointSpec* j : path)
    if (j->type == JointSpec::Type::Revolute && !j->locked) d.actuated.push_back(static_cast<int>(j - d.joints.data()));
  int movable_off_path = 0;
  for (const auto& j : d.joints)
    if (j.type == JointSpec::Type::Revolute && !j.locked) ++movable_off_path;
  movable_off_path -= static_cast<int>(d.actuated.size());
  if (movable_off_path > 0)
    fail(robot_yaml, "the URDF has movable joints off the base→tip chain; lock them in locked_joints");
  if (static_cast<int>(d.actuated.size()) != c.num_joints())
    fail(robot_yaml, "joint count mismatch: 'joints' lists " + std::to_string(c.num_joints()) + ", the URDF chain " +
                         c.base_frame + " → " + c.tip_frame + " has " + std::to_string(d.actuated.size()) +
                         " movable joints");
  for (size_t i = 0; i < d.actuated.size(); ++i)
    if (d.joints[d.actuated[i]].name != c.joints[i].name)
      fail(robot_yaml, "joints[" + std::to_string(i) + "] is '" + c.joints[i].name + "', the URDF chain has '" +
                           d.joints[d.actuated[i]].name + "' there");
  if (d.config.viscous_friction.empty())
    for (int idx : d.actuated) d.config.viscous_friction.push_back(d.joints[idx].damping);
  if (c.has_ft_sensor()) {
    const JointSpec* tj = d.joint_to(c.tool_frame);
    if (!tj || tj->type != JointSpec::Type::Fixed)
      fail(robot_yaml, "tool_frame '" + c.tool_frame + "' must hang on a fixed joint");
    const LinkSpec* tool = d.find_link(c.tool_frame);
    if (!tool->has_inertial)
      fail(robot_yaml, "tool_frame '" + c.tool_frame + "' needs an <inertial> (the sensor carries its weight)");
  }
  return d;
}

SimConfig ideal_sim(SimConfig sc) {
  sc.ideal = true;
  sc.coulomb_friction = sc.stribeck_friction = 0;
  sc.ft_noise = sc.ft_bias_drift = 0;
  sc.ft_bias = {0, 0, 0, 0, 0, 0};
  sc.encoder_resolution = sc.joint_torque_noise = 0;
  sc.torque_resolution = sc.torque_ripple = 0;
  sc.command_delay = 0;
  sc.payload = sc.inertia_error = 0;
  sc.friction_scale = 1;
  return sc;
}

}  // namespace torquelab
