#pragma once
/// \file A small MJCF loader: the subset the Unitree G1 files use.
///
/// Supported: `<compiler angle>`, `<option timestep gravity>`, one top-level `<default>` with
/// `joint` / `geom` attributes, nested `<body pos quat>`, `<inertial pos quat mass
/// diaginertia>`, hinge and free joints (`<freejoint>` too) with axis, range, limited,
/// armature, damping, frictionloss and `actuatorfrcrange`, sphere / box / capsule / cylinder
/// geoms (`pos quat size contype conaffinity`), and `<motor joint gear forcerange>`. Mesh geoms
/// are skipped (counted in `MjcfInfo`); geoms with contype = conaffinity = 0 are visual and
/// skipped. Anything else the model would need (euler angles, default classes, slide or ball
/// joints, other actuators, tendons, equality constraints, …) throws `wmloco::Error` naming the
/// element, the attribute and the line.

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <wmloco/core/check.hpp>
#include <wmloco/sim/detail/xml.hpp>
#include <wmloco/sim/model.hpp>

namespace wmloco::sim {

/// What the loader skipped, for the caller to judge.
struct MjcfInfo {
  int mesh_geoms = 0;    ///< mesh geoms ignored (no mesh collision)
  int visual_geoms = 0;  ///< contype = conaffinity = 0 geoms ignored
};

namespace detail {

struct MjcfReader {
  Model model;
  MjcfInfo info;
  bool degrees = true;  // MJCF's default angle unit
  const XmlElement* joint_default = nullptr;
  const XmlElement* geom_default = nullptr;
  std::vector<double> joint_force_limit;  // per body, from actuatorfrcrange

  [[noreturn]] static void unsupported(const XmlElement& el, std::string_view attr,
                                       std::string_view why) {
    WMLOCO_REQUIRE(false, "mjcf: <", el.name, "> line ", el.line, ": attribute '", attr,
                   "' ", why);
    std::abort();
  }

  static std::vector<double> numbers(const XmlElement& el, std::string_view attr,
                                     const std::string& text) {
    std::vector<double> out;
    std::istringstream in(text);
    std::string tok;
    while (in >> tok) {
      char* end = nullptr;
      const double x = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0') unsupported(el, attr, "is not a number list");
      out.push_back(x);
    }
    return out;
  }
  static const std::string* lookup(const XmlElement& el, const XmlElement* def,
                                   std::string_view attr) {
    if (const auto* v = el.find(attr)) return v;
    return def ? def->find(attr) : nullptr;
  }
  static double scalar(const XmlElement& el, const XmlElement* def, std::string_view attr,
                       double fallback) {
    const auto* s = lookup(el, def, attr);
    if (!s) return fallback;
    const auto v = numbers(el, attr, *s);
    if (v.size() != 1) unsupported(el, attr, "needs one number");
    return v[0];
  }
  template <int N>
  static Eigen::Matrix<double, N, 1> vec(const XmlElement& el, const XmlElement* def,
                                         std::string_view attr,
                                         const Eigen::Matrix<double, N, 1>& fallback) {
    const auto* s = lookup(el, def, attr);
    if (!s) return fallback;
    const auto v = numbers(el, attr, *s);
    if (static_cast<int>(v.size()) != N) unsupported(el, attr, "has the wrong number of values");
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) out[i] = v[static_cast<std::size_t>(i)];
    return out;
  }
  static Quatd quat(const XmlElement& el) {
    const Vec4<double> q = vec<4>(el, nullptr, "quat", Vec4<double>(1, 0, 0, 0));
    if (q.norm() < 1e-12) unsupported(el, "quat", "is zero");
    return Quatd(q[0], q[1], q[2], q[3]).normalized();
  }
  static void reject(const XmlElement& el, std::initializer_list<std::string_view> attrs) {
    for (const auto a : attrs)
      if (el.find(a)) unsupported(el, a, "is not supported by the wmloco MJCF loader");
  }
  static bool flag(const XmlElement& el, const XmlElement* def, std::string_view attr) {
    const auto* s = lookup(el, def, attr);
    return s && *s == "true";
  }

  void read_defaults(const XmlElement& def) {
    reject(def, {"class"});
    for (const auto& child : def.children) {
      if (child.name == "joint") joint_default = &child;
      else if (child.name == "geom") geom_default = &child;
      else if (child.name == "default") unsupported(child, "class", "nested defaults unsupported");
      else unsupported(child, child.name, "defaults for this element are not supported");
    }
  }

  void read_joint(const XmlElement& el, Body& body, bool free) {
    reject(el, {"class", "ref", "springref", "springdamper"});
    if (body.joint != JointType::fixed) unsupported(el, "name", "second joint in one body");
    const std::string type = free ? "free" : (lookup(el, joint_default, "type")
                                                  ? *lookup(el, joint_default, "type")
                                                  : std::string("hinge"));
    if (const auto* n = el.find("name")) body.joint_name = *n;
    if (type == "free") {
      body.joint = JointType::free;
      return;
    }
    if (type != "hinge") unsupported(el, "type", "'" + type + "' (only hinge and free)");
    body.joint = JointType::hinge;
    if (vec<3>(el, joint_default, "pos", Vec3d::Zero()).norm() > 1e-12)
      unsupported(el, "pos", "must be 0 0 0 (joint at the body origin)");
    if (scalar(el, joint_default, "stiffness", 0) != 0)
      unsupported(el, "stiffness", "non-zero joint springs are not supported");
    body.axis = vec<3>(el, joint_default, "axis", Vec3d::UnitZ());
    const double unit = degrees ? M_PI / 180 : 1.0;
    if (const auto* r = lookup(el, joint_default, "range")) {
      const auto v = numbers(el, "range", *r);
      if (v.size() != 2 || v[0] > v[1]) unsupported(el, "range", "needs lower <= upper");
      const auto* lim = lookup(el, joint_default, "limited");
      body.limited = !lim || *lim != "false";
      body.lower = v[0] * unit;
      body.upper = v[1] * unit;
    } else if (flag(el, joint_default, "limited")) {
      unsupported(el, "limited", "is true but no range is given");
    }
    body.armature = scalar(el, joint_default, "armature", 0);
    body.damping = scalar(el, joint_default, "damping", 0);
    body.frictionloss = scalar(el, joint_default, "frictionloss", 0);
    if (body.armature < 0 || body.damping < 0 || body.frictionloss < 0)
      unsupported(el, "armature/damping/frictionloss", "must be >= 0");
    if (const auto* f = lookup(el, joint_default, "actuatorfrcrange")) {
      const auto v = numbers(el, "actuatorfrcrange", *f);
      if (v.size() != 2 || v[0] > v[1]) unsupported(el, "actuatorfrcrange", "needs lo <= hi");
      joint_force_limit.back() = std::max(std::abs(v[0]), std::abs(v[1]));
    }
  }

  void read_geom(const XmlElement& el, int body) {
    reject(el, {"class", "fromto", "euler", "axisangle", "xyaxes", "zaxis"});
    const auto* t = lookup(el, geom_default, "type");
    const std::string type = t ? *t : "sphere";
    if (type == "mesh") {
      ++info.mesh_geoms;
      return;
    }
    const double contype = scalar(el, geom_default, "contype", 1);
    const double conaffinity = scalar(el, geom_default, "conaffinity", 1);
    if (contype == 0 && conaffinity == 0) {
      ++info.visual_geoms;
      return;
    }
    Geom g;
    if (const auto* n = el.find("name")) g.name = *n;
    g.body = body;
    g.pos = vec<3>(el, geom_default, "pos", Vec3d::Zero());
    g.quat = quat(el);
    const auto* s = lookup(el, geom_default, "size");
    if (!s) unsupported(el, "size", "is required for primitive geoms");
    const auto size = numbers(el, "size", *s);
    if (type == "sphere") {
      if (size.empty()) unsupported(el, "size", "needs a radius");
      g.type = GeomType::sphere;
      g.radius = size[0];
    } else if (type == "box") {
      if (size.size() != 3) unsupported(el, "size", "needs three half-extents for a box");
      g.type = GeomType::box;
      g.half_size = Vec3d(size[0], size[1], size[2]);
    } else if (type == "capsule" || type == "cylinder") {
      if (size.size() < 2) unsupported(el, "size", "needs radius and half-length");
      g.type = GeomType::capsule;
      g.radius = size[0];
      g.half_length = size[1];
    } else {
      unsupported(el, "type", "'" + type + "' geoms are not supported");
    }
    model.geoms.push_back(std::move(g));
  }

  void read_body(const XmlElement& el, int parent) {
    reject(el, {"childclass", "euler", "axisangle", "xyaxes", "zaxis"});
    Body body;
    if (const auto* n = el.find("name")) body.name = *n;
    body.parent = parent;
    body.pos = vec<3>(el, nullptr, "pos", Vec3d::Zero());
    body.quat = quat(el);
    joint_force_limit.push_back(std::numeric_limits<double>::infinity());
    bool has_inertial = false;
    for (const auto& c : el.children) {
      if (c.name == "inertial") {
        reject(c, {"fullinertia", "euler", "axisangle", "xyaxes", "zaxis"});
        const double mass = scalar(c, nullptr, "mass", -1);
        if (mass < 0) unsupported(c, "mass", "is required and must be >= 0");
        const Vec3d diag = vec<3>(c, nullptr, "diaginertia", Vec3d::Constant(-1));
        if ((diag.array() < 0).any()) unsupported(c, "diaginertia", "is required, >= 0");
        const Mat3d r = quat(c).toRotationMatrix();
        body.inertia = {mass, vec<3>(c, nullptr, "pos", Vec3d::Zero()),
                        r * diag.asDiagonal() * r.transpose()};
        has_inertial = true;
      } else if (c.name == "joint") {
        read_joint(c, body, false);
      } else if (c.name == "freejoint") {
        read_joint(c, body, true);
      }
    }
    if (!has_inertial) unsupported(el, "inertial", "missing (inertia from geoms unsupported)");
    if (body.joint == JointType::free && parent != -1)
      unsupported(el, "joint", "free joint on a non-root body");
    const int index = add_body(model, std::move(body));
    for (const auto& c : el.children) {
      if (c.name == "geom") read_geom(c, index);
      else if (c.name == "body") read_body(c, index);
      else if (c.name == "inertial" || c.name == "joint" || c.name == "freejoint" ||
               c.name == "site" || c.name == "camera" || c.name == "light")
        continue;
      else unsupported(c, c.name, "element not supported inside <body>");
    }
  }

  void read_actuators(const XmlElement& el) {
    for (const auto& c : el.children) {
      if (c.name != "motor") unsupported(c, c.name, "actuator type (only motor)");
      reject(c, {"class", "tendon", "site"});
      const auto* j = c.find("joint");
      if (!j) unsupported(c, "joint", "is required");
      Actuator a;
      if (const auto* n = c.find("name")) a.name = *n;
      a.body = model.joint_body(*j);
      if (model.bodies[static_cast<std::size_t>(a.body)].joint != JointType::hinge)
        unsupported(c, "joint", "must name a hinge");
      a.gear = scalar(c, nullptr, "gear", 1);
      a.torque_limit = joint_force_limit[static_cast<std::size_t>(a.body)];
      if (const auto* f = c.find("forcerange")) {
        const auto v = numbers(c, "forcerange", *f);
        if (v.size() != 2) unsupported(c, "forcerange", "needs two values");
        a.torque_limit = std::min(a.torque_limit, std::max(std::abs(v[0]), std::abs(v[1])));
      }
      model.actuators.push_back(std::move(a));
    }
  }

  void read(const XmlElement& root) {
    WMLOCO_REQUIRE(root.name == "mujoco", "mjcf: root element is <", root.name,
                   ">, expected <mujoco>");
    if (const auto* n = root.find("model")) model.name = *n;
    for (const auto& c : root.children) {
      if (c.name == "compiler") {
        if (const auto* a = c.find("angle")) degrees = *a != "radian";
        reject(c, {"eulerseq", "inertiafromgeom", "coordinate"});
      } else if (c.name == "option") {
        model.dt = scalar(c, nullptr, "timestep", model.dt);
        model.gravity = vec<3>(c, nullptr, "gravity", model.gravity);
      } else if (c.name == "default") {
        read_defaults(c);
      } else if (c.name == "tendon" || c.name == "equality") {
        if (!c.children.empty()) unsupported(c, c.name, "constraints are not supported");
      }
    }
    for (const auto& c : root.children) {
      if (c.name != "worldbody") continue;
      for (const auto& b : c.children)
        if (b.name == "body") read_body(b, -1);
    }
    for (const auto& c : root.children)
      if (c.name == "actuator") read_actuators(c);
  }
};

}  // namespace detail

/// Builds a model from MJCF text (see the file comment for the supported subset).
/// \param info if given, receives what was skipped
inline Model load_mjcf_string(std::string_view xml, MjcfInfo* info = nullptr) {
  detail::MjcfReader reader;
  reader.read(detail::parse_xml(xml));
  WMLOCO_REQUIRE(!reader.model.bodies.empty(), "mjcf: no bodies in <worldbody>");
  if (info) *info = reader.info;
  return std::move(reader.model);
}

/// Builds a model from an MJCF file.
inline Model load_mjcf(const std::string& path, MjcfInfo* info = nullptr) {
  std::ifstream in(path, std::ios::binary);
  WMLOCO_REQUIRE(in.good(), "mjcf: cannot open '", path, "'");
  std::ostringstream text;
  text << in.rdbuf();
  return load_mjcf_string(text.str(), info);
}

}  // namespace wmloco::sim
