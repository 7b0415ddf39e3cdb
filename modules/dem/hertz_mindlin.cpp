#include "modules/dem/hertz_mindlin.hpp"

#include <Eigen/Eigenvalues>

#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "engine/errors.hpp"
#include "engine/reduce.hpp"
#include "engine/scene.hpp"

namespace upm::dem {

using schema::Json;

namespace {

constexpr const char* kPtr = "/modules/dem/hertz_mindlin";
constexpr int kMaxSubsteps = 64;
const double kSqrt56 = std::sqrt(5.0 / 6.0);

// The dimensionless clipped Hertz law with Tsuji damping: x'' = -max(0, x^1.5 + sqrt(5) b x^0.25
// x'), x(0) = 0, x'(0) = 1 (b = |beta|). Returns the rebound speed.
double clipped_rebound(double b) {
  auto acc = [b](double x, double v) {
    const double xp = std::max(x, 0.0);
    return -std::max(0.0, xp * std::sqrt(xp) + std::sqrt(5.0) * b * std::sqrt(std::sqrt(xp)) * v);
  };
  double x = 0, v = 1;
  const double h = 2e-4;
  for (int k = 0; k < 10'000'000; ++k) {
    const double k1x = v, k1v = acc(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (xn <= 0 && k > 0) {
      const double w = x / (x - xn);  // linear interpolation to x = 0
      return -(v + w * (vn - v));
    }
    x = xn;
    v = vn;
  }
  return 0.0;
}

}  // namespace

double restitution_for_beta(double beta) {
  return clipped_rebound(std::abs(beta));
}

double beta_for_restitution(double e) {
  if (e >= 1.0) return 0.0;
  double lo = 0, hi = 1;
  while (clipped_rebound(hi) > e)
    hi *= 2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (clipped_rebound(mid) > e ? lo : hi) = mid;
  }
  return -0.5 * (lo + hi);
}

template <int D>
Json HertzMindlin<D>::parameters(int) {
  using schema::Property;
  std::vector<Property> mats;
  Json material = schema::object(
      "elastic properties of a particle set (G = E / (2 (1 + nu)) is derived)",
      {{"youngs_modulus", schema::number({.doc = "Young's modulus E", .unit = "Pa", .gt = 0.0}),
        true},
       {"poisson", schema::number({.doc = "Poisson's ratio", .min = 0.0, .lt = 0.5}), true},
       {"mass", schema::string("particle mass: the cell's rho dx^D (a body of particles keeps its "
                               "true mass) or, in 3D, the sphere's rho (pi/6) dx^3",
                               "cell", {"cell", "sphere"})}});
  for (const auto& s : set_names())
    if (s.kind == SetKind::Solid) mats.push_back({s.name, material});
  mats.push_back(
      {"walls", schema::object(
                    "the analytic walls (the tanks and polylines of /sets/walls)",
                    {{"rigid", schema::boolean("infinitely stiff walls", true)},
                     {"youngs_modulus",
                      schema::number(
                          {.doc = "Young's modulus E (when not rigid)", .unit = "Pa", .gt = 0.0})},
                     {"poisson",
                      schema::number(
                          {.doc = "Poisson's ratio (when not rigid)", .min = 0.0, .lt = 0.5})}})});
  std::vector<std::string> names;
  for (const auto& s : set_names())
    if (s.kind != SetKind::Fluid) names.push_back(s.name);
  Json pair_names = schema::string("a solid set or walls", std::nullopt, names);
  Json pair = pair_names;
  Json interaction = schema::object(
      "contact properties of one pair of materials",
      {{"sets",
        Json{{"type", "array"},
             {"items", pair},
             {"minItems", 2},
             {"maxItems", 2},
             {"description", "the two materials, e.g. [\"slide\", \"walls\"]"}},
        true},
       {"friction", schema::number({.doc = "Coulomb friction coefficient mu", .min = 0.0}), true},
       {"restitution",
        schema::number({.doc = "normal coefficient of restitution e", .gt = 0.0, .max = 1.0}),
        true},
       {"rolling_friction",
        schema::number({.doc = "rolling resistance mu_r: a torque mu_r R* F_n against the "
                               "relative spin (constant directional torque, Zhou et al. 1999); "
                               "not in the paper, 0 = off",
                        .def = 0.0,
                        .min = 0.0})},
       {"held_friction",
        schema::number({.doc = "friction against sliding and rolling before "
                               "/modules/dem/hertz_mindlin/release_time: a slope held by its peak "
                               "strength until the release (then `friction`, the residual value, "
                               "and `rolling_friction`)",
                        .min = 0.0})}});
  return schema::object(
      "Hertz-Mindlin DEM contacts with friction and rotation",
      {{"materials", schema::object("materials by particle set", mats), true},
       {"interactions", schema::array(interaction, "one entry per pair of materials in contact", 1),
        true},
       {"max_overlap", schema::number({.doc = "largest overlap, as a fraction of the radius, "
                                              "before the run is stopped",
                                       .def = 0.1,
                                       .gt = 0.0,
                                       .max = 1.0})},
       {"settling_damping",
        schema::number({.doc = "viscous damping rate of the solids' velocities and spins before "
                               "release_time (dynamic relaxation: a slide settles at rest on its "
                               "slope; 0 = off); limits dt to 1 / rate",
                        .unit = "1/s",
                        .def = 0.0,
                        .min = 0.0})},
       {"side_walls",
        schema::object(
            "2D: friction of the free grains on the flume's side walls, which a 2D scene does "
            "not have (a narrow flume: Jop, Forterre & Pouliquen 2005). Each grain stands for "
            "a slice across the flume of `width`; the walls' shear stress is friction x "
            "stress_ratio x p, p the grain's mean in-plane contact stress, spread over that "
            "width: a deceleration friction stress_ratio (r / width) (sum of its contacts' normal "
            "forces) / m against its velocity, never reversing it. Not in the paper; rigid "
            "clumps are not affected",
            {{"width",
              schema::number(
                  {.doc = "the flume's width between its side walls", .unit = "m", .gt = 0.0}),
              true},
             {"friction",
              schema::number(
                  {.doc = "Coulomb friction of the grains on the side walls", .min = 0.0}),
              true},
             {"stress_ratio",
              schema::number({.doc = "the side walls' normal stress over the grain's mean "
                                     "in-plane stress p (1: the out-of-plane stress is p, as in "
                                     "plane-strain granular flow)",
                              .def = 1.0,
                              .gt = 0.0})}})},
       {"gate",
        schema::object(
            "2D, not in the paper: a flume's gate, a straight segment of the walls' material (the "
            "pairs' interactions with walls) that holds the solids at rest until release_time and "
            "then moves at `velocity` (a gate lowered or lifted at a finite speed) until it has "
            "moved `travel`, when it is gone. The water does not see it",
            {{"from", schema::vector(2, {.doc = "one end at rest", .unit = "m"}), true},
             {"to", schema::vector(2, {.doc = "the other end at rest", .unit = "m"}), true},
             {"velocity",
              schema::vector(2, {.doc = "its velocity from release_time on", .unit = "m/s"}), true},
             {"travel",
              schema::number(
                  {.doc = "the distance it moves before it is gone", .unit = "m", .gt = 0.0}),
              true},
             {"friction",
              schema::number({.doc = "the solids' friction on the gate (default: their friction "
                                     "with the walls); before the release a pair's "
                                     "held_friction acts instead, where it has one",
                              .min = 0.0})}})},
       {"release_time",
        schema::number({.doc = "time at which held_friction gives way to friction and the "
                               "settling damping ends",
                        .unit = "s",
                        .def = 0.0,
                        .min = 0.0})},
       {"substeps",
        schema::integer({.doc = "DEM sub-steps per time step (multiple time stepping, r-RESPA): "
                                "the grains are advanced in this many velocity-Verlet sub-steps "
                                "under their contacts, the fluid's drag and gravity held over the "
                                "step; the contact limit then bounds the sub-step, so the step "
                                "may be this many times longer. Free grains only (no rigid "
                                "clump); 1 = off; 0 = as many as the contact limit needs at each "
                                "step (at most 64)",
                         .def = 1,
                         .min = 0,
                         .max = kMaxSubsteps})}});
}

template <int D>
HertzMindlin<D>::HertzMindlin(const Json& p, const Json& scene) {
  max_overlap_ = p["max_overlap"].get<double>();
  release_time_ = p["release_time"].get<double>();
  settling_damping_ = p["settling_damping"].get<double>();
  substeps_ = p["substeps"].get<int>();
  if (p.contains("gate")) {
    if (D != 2) throw ConfigError(std::string(kPtr) + "/gate", "a gate is for 2D scenes");
    const Json& g = p["gate"];
    auto vec2 = [&](const char* k) { return Vec<2>(g[k][0].get<double>(), g[k][1].get<double>()); };
    gate_ = {vec2("from"),
             vec2("to"),
             vec2("velocity"),
             g["travel"].get<double>(),
             g.contains("friction") ? g["friction"].get<double>() : -1.0,
             true};
    if ((gate_.b - gate_.a).norm() <= 0)
      throw ConfigError(std::string(kPtr) + "/gate/to", "the gate's two ends are the same point");
    if (gate_.velocity.norm() <= 0)
      throw ConfigError(std::string(kPtr) + "/gate/velocity",
                        "a gate that does not move is a wall (/sets/walls)");
    // The gate takes the pairs' laws with the walls, so there must be walls to name them.
    if (!scene["sets"].contains("walls"))
      throw ConfigError(std::string(kPtr) + "/gate",
                        "a gate needs /sets/walls (its contacts are the solids' interactions "
                        "with walls)");
    // A clump's contact time limit counts the fixed walls it can touch, not a moving gate.
    for (const auto& [name, set] : scene["sets"].items())
      if (set.is_object() && set.contains("rigid") &&
          (set["rigid"].value("translation", std::string("free")) != "none" ||
           set["rigid"].value("rotation", true)))
        throw ConfigError(std::string(kPtr) + "/gate",
                          "set '" + name +
                              "' is a rigid clump that can move: its contact time limit does "
                              "not count a moving gate (a fixed clump, translation \"none\" "
                              "and no rotation, may stand beside one)");
  }
  if (p.contains("side_walls")) {
    if (D != 2)
      throw ConfigError(std::string(kPtr) + "/side_walls",
                        "side walls are for 2D scenes (a 3D scene has its own walls)");
    const Json& sw = p["side_walls"];
    side_wall_rate_ =
        sw["friction"].get<double>() * sw["stress_ratio"].get<double>() / sw["width"].get<double>();
  }
  if (settling_damping_ > 0 && release_time_ <= 0)
    throw ConfigError(std::string(kPtr) + "/settling_damping",
                      "needs /modules/dem/hertz_mindlin/release_time > 0 (when it ends)");
  for (const auto& s : set_names())
    if (s.kind == SetKind::Solid && scene["sets"].contains(s.name)) {
      if (!p["materials"].contains(s.name))
        throw ConfigError(std::string(kPtr) + "/materials/" + s.name,
                          std::string("set '") + s.name + "' needs a material");
      solid_names_.push_back(s.name);
      spacing_.push_back(set_spacing(scene, s.name));
      dx_max_ = std::max(dx_max_, spacing_.back());
    }
  if (solid_names_.empty())
    throw ConfigError(kPtr, "no solid particle set (slide, box, grains) for the DEM");
  if (p.contains("side_walls") && p["side_walls"]["width"].get<double>() < dx_max_)
    throw ConfigError(
        std::string(kPtr) + "/side_walls/width",
        "narrower than one grain (the largest solid spacing, " + std::to_string(dx_max_) + " m)");
  if (side_wall_rate_ > 0 &&
      std::all_of(solid_names_.begin(), solid_names_.end(),
                  [&](const std::string& n) { return scene["sets"][n].contains("rigid"); }))
    throw ConfigError(std::string(kPtr) + "/side_walls",
                      "act on free grains only, and every solid set of this scene is a rigid "
                      "clump (a clump's walls would need their own contact)");
  // Materials: the solid sets in order, then the walls.
  for (const auto& name : solid_names_) {
    const Json& m = p["materials"][name];
    Material mat{m["youngs_modulus"].get<double>(), m["poisson"].get<double>(), 0, false,
                 m["mass"] == "sphere"};
    mat.G = mat.E / (2 * (1 + mat.nu));
    if (D == 2 && mat.sphere_mass)
      throw ConfigError(std::string(kPtr) + "/materials/" + name + "/mass",
                        "\"sphere\" masses are 3D only; a 2D particle is its dx x dx cell");
    materials_.push_back(mat);
  }
  Material wall{0, 0, 0, true};
  if (p["materials"].contains("walls")) {
    const Json& w = p["materials"]["walls"];
    wall.rigid = w.value("rigid", true);
    if (!wall.rigid) {
      if (!w.contains("youngs_modulus") || !w.contains("poisson"))
        throw ConfigError(std::string(kPtr) + "/materials/walls",
                          "non-rigid walls need youngs_modulus and poisson");
      wall.E = w["youngs_modulus"].get<double>();
      wall.nu = w["poisson"].get<double>();
      wall.G = wall.E / (2 * (1 + wall.nu));
    }
  }
  materials_.push_back(wall);
  n_mat_ = materials_.size();
  laws_.assign(n_mat_ * n_mat_, PairLaw{});
  std::vector<bool> given(n_mat_ * n_mat_, false);
  auto index_of = [&](const std::string& name, const std::string& ptr) -> std::size_t {
    if (name == "walls") return n_mat_ - 1;
    for (std::size_t k = 0; k < solid_names_.size(); ++k)
      if (solid_names_[k] == name) return k;
    throw ConfigError(ptr, "'" + name + "' is not a solid set of this scene");
  };
  for (std::size_t k = 0; k < p["interactions"].size(); ++k) {
    const std::string ptr = std::string(kPtr) + "/interactions/" + std::to_string(k);
    const Json& it = p["interactions"][k];
    const std::size_t a = index_of(it["sets"][0], ptr + "/sets/0");
    const std::size_t b = index_of(it["sets"][1], ptr + "/sets/1");
    if (a == n_mat_ - 1 && b == n_mat_ - 1) throw ConfigError(ptr + "/sets", "walls with walls");
    const Material &ma = materials_[a], &mb = materials_[b];
    PairLaw law;
    law.E_star = 1.0 / ((ma.rigid ? 0 : (1 - ma.nu * ma.nu) / ma.E) +
                        (mb.rigid ? 0 : (1 - mb.nu * mb.nu) / mb.E));
    law.G_star = 1.0 / ((ma.rigid ? 0 : (2 - ma.nu) / ma.G) + (mb.rigid ? 0 : (2 - mb.nu) / mb.G));
    law.friction = it["friction"].get<double>();
    law.restitution = it["restitution"].get<double>();
    law.beta = beta_for_restitution(law.restitution);
    law.rolling = it["rolling_friction"].get<double>();
    if (it.contains("held_friction")) {
      if (release_time_ <= 0)
        throw ConfigError(ptr + "/held_friction",
                          "needs /modules/dem/hertz_mindlin/release_time > 0 (when it ends)");
      law.held_friction = it["held_friction"].get<double>();
    }
    laws_[a * n_mat_ + b] = laws_[b * n_mat_ + a] = law;
    given[a * n_mat_ + b] = given[b * n_mat_ + a] = true;
  }
  const bool walls = scene["sets"].contains("walls");
  for (std::size_t a = 0; a < n_mat_; ++a)
    for (std::size_t b = a; b < n_mat_; ++b) {
      if (a == n_mat_ - 1 || (b == n_mat_ - 1 && !walls)) continue;
      if (!given[a * n_mat_ + b])
        throw ConfigError(std::string(kPtr) + "/interactions",
                          "no entry for the pair [" + solid_names_[a] + ", " +
                              (b == n_mat_ - 1 ? std::string("walls") : solid_names_[b]) + "]");
    }

  // Analytic walls from the geometry of /sets/walls.
  if (!walls) return;
  const Json& w = scene["sets"]["walls"];
  int object = 0;
  auto add_polyline = [&](std::vector<Vec<2>> pts, bool closed) {
    const int first_vertex = static_cast<int>(vertices_.size());
    const int first_segment = static_cast<int>(segments_.size());
    const int nv = static_cast<int>(pts.size());
    const int ns = closed ? nv : nv - 1;
    for (int k = 0; k < ns; ++k)
      segments_.push_back({pts[k], pts[(k + 1) % nv], object, first_segment + k});
    for (int k = 0; k < nv; ++k) {
      vertices_.push_back(pts[k]);
      int before = k - 1, after = k;
      if (closed && before < 0) before = ns - 1;
      if (after >= ns) after = -1;
      vertex_segments_.push_back(
          {before < 0 ? -1 : first_segment + before, after < 0 ? -1 : first_segment + after});
    }
    (void)first_vertex;
    ++object;
  };
  for (const auto& t : w["tanks"]) {
    Vec<D> lo, hi;
    for (int d = 0; d < D; ++d)
      lo[d] = t["min"][d].get<double>(), hi[d] = t["max"][d].get<double>();
    const bool open = t["open_top"].get<bool>();
    if constexpr (D == 2) {
      std::vector<Vec<2>> pts = {
          {lo.x(), hi.y()}, {lo.x(), lo.y()}, {hi.x(), lo.y()}, {hi.x(), hi.y()}};
      add_polyline(pts, !open);
    } else {
      int index = 0;
      for (int axis = 0; axis < 3; ++axis)
        for (int side = 0; side < 2; ++side) {
          if (axis == 2 && side == 1 && open) continue;
          faces_.push_back({axis, side == 0 ? lo[axis] : hi[axis], lo, hi, object, index++});
        }
      ++object;
    }
  }
  if constexpr (D == 2)
    for (const auto& pl : w["polylines"]) {
      std::vector<Vec<2>> pts;
      for (const auto& q : pl["points"])
        pts.emplace_back(q[0].get<double>(), q[1].get<double>());
      add_polyline(pts, false);
    }
}

// A rigid clump has no internal contacts: its stiffest mode is the whole body (effective mass
// m_eff = 1 / (1/M + r_max^2 / I_min) with rotation, M without) on the springs of the particles
// that can touch something at once. Its contact limit is a single particle's times
// sqrt(m_eff / (N m)) with N the number of those springs along the stiffest free direction:
// - a clump on the lattice that does not rotate keeps its orientation. A wall along a lattice
//   axis can touch only particles exposed towards it (their lattice neighbour on that side
//   empty; this holds for concave clumps and stepped walls too), any other wall any surface
//   particle, a wall vertex at most one particle (they are 2 r apart). Each contact is a normal
//   spring and a tangential one (k_t / k_n = 4 G* / E* <= 1), so a wall with normal n and N_w
//   such particles adds N_w (n n^T + k_t/k_n (I - n n^T)) to the stiffness matrix K, a vertex at
//   most I. A wall along an axis the clump may not translate along stays at its present distance:
//   it counts only where a particle already overlaps it (by more than 1e-6 r: below that the
//   Hertz stiffness, growing as sqrt(overlap), is under 1e-3 of a contact's). N is the largest
//   eigenvalue of K on the free axes (every subset of the walls is no stiffer);
// - a clump that rotates, lies off the lattice, or can touch another solid set may meet anything
//   with any particle on its surface: N = N_s (a lattice neighbour site empty). N <= N_s.
template <int D>
double HertzMindlin<D>::rigid_factor(const ParticleSet<D>& s, std::size_t material) const {
  const auto& x = s.position();
  const auto& m = s.mass();
  const std::size_t n = s.size();
  if (n == 0) return 1.0;
  const double dx = spacing_[material], radius = 0.5 * dx;
  std::set<std::array<long, D>> sites;
  auto site = [&](const V& p) {  // lattice site relative to the first particle (any origin)
    std::array<long, D> c;
    for (int d = 0; d < D; ++d)
      c[d] = std::lround((p[d] - x[0][d]) / dx);
    return c;
  };
  for (std::size_t i = 0; i < n; ++i)
    sites.insert(site(x[i]));
  double M = 0, m_max = 0;
  V X = V::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    M += m[i];
    X += m[i] * x[i];
    m_max = std::max(m_max, m[i]);
  }
  X /= M;
  std::size_t surface = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = site(x[i]);
    bool open = false;
    for (int d = 0; d < D && !open; ++d)
      for (int step : {-1, 1}) {
        auto nb = c;
        nb[d] += step;
        open = open || !sites.count(nb);
      }
    surface += open;
  }
  double springs = static_cast<double>(std::max<std::size_t>(surface, 1));
  bool other_solid = false;
  for (std::size_t b = 0; b + 1 < n_mat_; ++b)
    other_solid = other_solid || (b != material && law(material, b).E_star != 0);
  // On the lattice: one particle per site, each on its site.
  bool lattice = sites.size() == n;
  for (std::size_t i = 0; i < n && lattice; ++i)
    for (int d = 0; d < D; ++d) {
      const double k = (x[i][d] - x[0][d]) / dx;
      lattice = lattice && std::abs(k - std::round(k)) < 1e-6;
    }
  if (!s.rigid.rotate && !other_solid && lattice) {
    auto exposed = [&](int axis, int step) {  // particles whose neighbour site at +step is empty
      std::size_t count = 0;
      for (std::size_t i = 0; i < n; ++i) {
        auto c = site(x[i]);
        c[axis] += step;
        count += !sites.count(c);
      }
      return static_cast<double>(count);
    };
    const PairLaw& lw = law(material, n_mat_ - 1);
    const double kappa = std::min(1.0, 4.0 * lw.G_star / lw.E_star);
    const Eigen::Matrix<double, D, D> I = Eigen::Matrix<double, D, D>::Identity();
    Eigen::Matrix<double, D, D> K = Eigen::Matrix<double, D, D>::Zero();
    // A wall through point p with unit normal nrm.
    auto add_wall = [&](const V& nrm, const V& p) {
      int axis = -1;
      for (int d = 0; d < D; ++d)
        if (std::abs(nrm[d]) > 1 - 1e-12) axis = d;
      if (axis >= 0 && !s.rigid.translate[axis]) {
        bool overlaps = false;
        for (std::size_t i = 0; i < n && !overlaps; ++i)
          overlaps = std::abs((x[i] - p).dot(nrm)) < radius * (1 - 1e-6);
        if (!overlaps) return;
      }
      const double count =
          axis < 0 ? static_cast<double>(surface) : std::max(exposed(axis, -1), exposed(axis, 1));
      K += count * (nrm * nrm.transpose() + kappa * (I - nrm * nrm.transpose()));
    };
    if constexpr (D == 2) {
      for (const auto& g : segments_) {
        const Vec<2> t = (g.b - g.a).normalized();
        add_wall(Vec<2>(-t[1], t[0]), g.a);
      }
      K += static_cast<double>(vertices_.size()) * I;
    } else {
      for (const auto& f : faces_) {
        V p = V::Zero();
        p[f.axis] = f.coord;
        add_wall(V::Unit(f.axis), p);
      }
    }
    for (int d = 0; d < D; ++d)
      if (!s.rigid.translate[d]) {
        K.row(d).setZero();
        K.col(d).setZero();
      }
    const double largest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>>(K).eigenvalues()[D - 1];
    if (largest <= 0) return INFINITY;  // nothing it can move against: no contact limit
    springs = std::min(springs, largest);
  }
  double m_eff = M;
  if (s.rigid.rotate) {
    double r2 = 0;
    Eigen::Matrix<double, D == 2 ? 1 : 3, D == 2 ? 1 : 3> I;
    I.setZero();
    for (std::size_t i = 0; i < n; ++i) {
      const V r = x[i] - X;
      r2 = std::max(r2, r.squaredNorm());
      const double own = 0.4 * m[i] * radius * radius;
      if constexpr (D == 2) {
        I(0, 0) += m[i] * r.squaredNorm() + own;
      } else {
        I += m[i] * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose()) +
             own * Eigen::Matrix3d::Identity();
      }
    }
    double I_min = I(0, 0);
    if constexpr (D == 3)
      I_min = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(I).eigenvalues()[0];
    m_eff = 1.0 / (1.0 / M + r2 / I_min);
  }
  return std::sqrt(m_eff / (springs * m_max));
}

template <int D>
void HertzMindlin<D>::setup(Scene<D>& sc) {
  for (std::size_t k = 0; k < solid_names_.size(); ++k) {
    ParticleSet<D>* s = sc.find(solid_names_[k]);
    SolidSet ss;
    ss.set = s;
    ss.scene_index = sc.index_of(*s);
    ss.material = materials_[k];
    ss.acc = &s->template add<V>("dem_acceleration", false);
    s->acceleration_sources.push_back(ss.acc);
    s->add_rotation();
    ss.contacts = &s->template add<ContactList<D>>("contacts", false);
    auto& inertia = s->template add<double>("inertia", false);  // (2/5) m r^2, for rigid bodies
    ss.radius = 0.5 * spacing_[k];
    const double radius = ss.radius;
    ss.mass_factor = D == 2 ? spacing_[k] : 1.0;
    if (D == 3 && ss.material.sphere_mass)
      for (std::size_t i = 0; i < s->size(); ++i)
        s->mass()[i] *= std::numbers::pi / 6.0;
    // Rayleigh time with the particle's effective density (its contact mass over the sphere).
    double rho_eff = 0;
    for (std::size_t i = 0; i < s->size(); ++i)
      rho_eff = std::max(rho_eff, s->mass()[i] * ss.mass_factor /
                                      (4.0 / 3.0 * std::numbers::pi * std::pow(radius, 3)));
    for (std::size_t i = 0; i < s->size(); ++i)
      inertia[i] = 0.4 * s->mass()[i] * radius * radius;
    ss.t_rayleigh = std::numbers::pi * radius * std::sqrt(rho_eff / ss.material.G) /
                    (0.1631 * ss.material.nu + 0.8766);
    if (s->rigid.enabled) ss.t_rayleigh *= rigid_factor(*s, k);
    if (substeps_ != 1) {
      // A clump's motion is its body's (the integrator's rigid kick); sub-stepping it would need
      // the body's sums in every sub-step. A fixed clump (no translation, no rotation and at rest:
      // a rough bed of glued grains; a locked axis keeps its initial velocity) does not move, and
      // the free grains meet it in every sub-step.
      const bool fixed = s->rigid.enabled && !s->rigid.rotate &&
                         std::none_of(s->rigid.translate.begin(), s->rigid.translate.end(),
                                      [](bool t) { return t; }) &&
                         std::all_of(s->velocity().begin(), s->velocity().end(),
                                     [](const V& u) { return u.squaredNorm() == 0; });
      if (s->rigid.enabled && !fixed)
        throw ConfigError(std::string(kPtr) + "/substeps",
                          "sub-steps are for free grains and fixed clumps; set '" + s->name() +
                              "' is a moving rigid clump (/sets/" + s->name() + "/rigid): use 1");
      if (!fixed) s->fast_acceleration = ss.acc;
    }
    solids_.push_back(std::move(ss));
  }
  // Cells enough for the largest contact range with a quarter of it to spare for the sub-steps'
  // travel (one cell wherever the water's kernel support is 1.25 grains or more).
  const double cells = std::ceil(1.25 * dx_max_ / sc.grid.cell_size());
  if (cells > kMaxStencil) {
    std::size_t k = 0;
    while (spacing_[k] < dx_max_)
      ++k;
    throw ConfigError("/sets/" + solid_names_[k] + "/spacing",
                      "grains of " + std::to_string(dx_max_) + " m span " +
                          std::to_string(static_cast<int>(cells)) + " of the water's neighbour " +
                          "cells (" + std::to_string(sc.grid.cell_size()) + " m) each way; at " +
                          "most " + std::to_string(kMaxStencil) +
                          ": refine the grains or coarsen /spacing");
  }
  stencil_ = std::max(1, static_cast<int>(cells));
  reach_ = stencil_ * sc.grid.cell_size() - dx_max_;
  if (substeps_ != 1) sc.fast_forces = [this, &sc](double h, double t) { evaluate(sc, h, t); };
  if (substeps_ > 1) sc.substeps = substeps_;
  if (substeps_ == 0) {  // as many as the step needs: h <= cfl t_R and h <= 1 / settling rate
    double t = INFINITY;
    for (const auto& A : solids_)
      t = std::min(t, A.t_rayleigh);
    sc.substep_rule = [this, &sc, t](double dt) {
      double n = std::ceil(dt / (sc.cfl * t) * (1 - 1e-12));
      if (settling_damping_ > 0 && sc.time + dt < release_time_)
        n = std::max(n, std::ceil(dt * settling_damping_ * (1 - 1e-12)));
      const int k = std::clamp(static_cast<int>(n), 1, kMaxSubsteps);
      substeps_used_ = std::max(substeps_used_, k);
      return k;
    };
  }
}

template <int D>
std::vector<std::string> HertzMindlin<D>::writes() const {
  std::vector<std::string> w;
  for (const auto& n : solid_names_) {
    w.push_back(n + "/dem_acceleration");
    w.push_back(n + "/angular_acceleration");
    w.push_back(n + "/contacts");
  }
  return w;
}

template <int D>
void HertzMindlin<D>::compute(Scene<D>& sc) {
  // The positions at the step's end; with sub-steps, the end of the last one.
  evaluate(sc, sc.dt / sc.substeps, sc.time + sc.dt);
  if (substeps_ != 1) {  // the sub-steps find contacts in the step's grid: bound the travel
    double v2 = 0;
    for (const auto& A : solids_)
      for (const auto& v : A.set->velocity())
        v2 = std::max(v2, v.squaredNorm());
    vmax_ = std::sqrt(v2);
  }
}

// dt: the (sub-)step the tangential springs and the rolling cap advance over; now: the time of the
// positions this evaluation sees.
template <int D>
void HertzMindlin<D>::evaluate(Scene<D>& sc, double dt, double now) {
  for (const auto& A : solids_)  // the first sub-steps after a resume come before any rebuild
    sc.ensure_binned(A.scene_index);
  const bool before_release = now < release_time_;
  const bool settling = before_release && settling_damping_ > 0;
  // The gate where it is now: at rest until the release, then moving until it has gone `travel`.
  const double gate_time = std::max(0.0, now - release_time_);
  const bool gate_on = gate_.on && gate_.velocity.norm() * gate_time < gate_.travel;
  const Vec<2> gate_shift = gate_.velocity * gate_time;
  const Vec<2> gate_a = gate_.a + gate_shift, gate_b = gate_.b + gate_shift;
  const Vec<2> gate_v = before_release ? Vec<2>(Vec<2>::Zero()) : gate_.velocity;
  std::atomic<long long> contacts{0};
  std::atomic<bool> overlap{false};
  std::atomic<int> most_found{0};  // the most contacts one particle has this evaluation

  for (std::size_t a = 0; a < solids_.size(); ++a) {
    SolidSet& A = solids_[a];
    ParticleSet<D>& sa = *A.set;
    const std::size_t n = sa.size();
    const auto& x = sa.position();
    const auto& v = sa.velocity();
    const auto& w = *sa.angular_velocity;
    const auto& m = sa.mass();
    auto& acc = *A.acc;
    auto& alpha = *sa.angular_acceleration;
    const auto& old = *A.contacts;
    A.next.resize(n);
    A.elastic.resize(n);
    A.deepest.resize(n);
    A.deepest_key.resize(n);
    A.found.resize(n);
    const std::size_t wall_mat = n_mat_ - 1;
    const double r = A.radius;
    const double inertia_factor = 0.4 * r * r;  // I = (2/5) m r^2

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& rg) {
      long long local_contacts = 0;
      int local_most = 0;
      for (std::size_t i = rg.begin(); i != rg.end(); ++i) {
        const double mi = m[i] * A.mass_factor;  // the 3D contact law's mass
        V force = V::Zero();
        R torque = R::Zero();
        double elastic = 0, deepest = 0, fn_sum = 0;
        std::int64_t deepest_key = 0;
        int found = 0;
        ContactList<D>& out = A.next[i];
        out.count = 0;
        const ContactList<D>& prev = old[i];

        // One contact: n points from the partner to i, vc is i's contact-point velocity
        // relative to the partner's.
        // weight: what the contact's force counts per unit thickness of i's slice, over 1 / its
        // own thickness (2D): a slice of the coarser grain meets a column of the finer ones, so
        // both feel the force per the finer slice's thickness and Newton's third law holds per
        // unit depth; 1 against walls, between equal grains and in 3D.
        auto contact = [&](std::int64_t key, const V& nrm, double delta, const V& vc, double m_star,
                           double r_star, const PairLaw& law, double share, const R& spin,
                           double weight) {
          const double sqrt_rd = std::sqrt(r_star * delta);
          const double kn = 4.0 / 3.0 * law.E_star * sqrt_rd;
          const double sn = 2.0 * law.E_star * sqrt_rd, st = 8.0 * law.G_star * sqrt_rd;
          const double gn = -2.0 * kSqrt56 * law.beta * std::sqrt(sn * m_star);
          const double gt = -2.0 * kSqrt56 * law.beta * std::sqrt(st * m_star);
          const double vn = vc.dot(nrm);
          const double fn = std::max(0.0, kn * delta - gn * vn);
          const V vt = vc - vn * nrm;
          V xi = V::Zero();
          for (int c = 0; c < prev.count; ++c)
            if (prev.key[c] == key) {
              xi = prev.xi[c];
              const double len = xi.norm();
              xi -= xi.dot(nrm) * nrm;  // rotate into the current tangent plane
              const double len2 = xi.norm();
              if (len2 > 0) xi *= len / len2;
              break;
            }
          xi += vt * dt;
          V ft = -st * xi - gt * vt;
          // Held (before the release): sliding and rolling both resisted by held_friction.
          const bool held = before_release && law.held_friction >= 0;
          const double limit = (held ? law.held_friction : law.friction) * fn;
          const double ftn = ft.norm();
          if (ftn > limit) {  // Coulomb: slide; the spring alone carries the sliding force
            ft *= ftn > 0 ? limit / ftn : 0.0;
            xi = st > 0 ? V(-ft / st) : V::Zero();
          }
          if (out.count < ContactList<D>::kCapacity) {  // beyond it the run stops (below)
            out.key[out.count] = key;
            out.xi[out.count] = xi;
            ++out.count;
          }
          ++found;
          fn_sum += weight * fn;
          force += weight * (fn * nrm + ft);
          if constexpr (D == 2)
            torque[0] += weight * (-r * (nrm.x() * ft.y() - nrm.y() * ft.x()));
          else
            torque += weight * (-r * nrm.cross(ft));
          const double mu_r = held ? std::max(law.rolling, law.held_friction) : law.rolling;
          if (mu_r > 0) {  // rolling resistance, never reversing the relative spin
            // Rolling is the relative spin about axes in the contact plane; the spin about the
            // normal (twist) rolls nothing and is left alone. In 2D all spin is in-plane rolling.
            R roll = spin;
            if constexpr (D == 3) roll -= roll.dot(nrm) * nrm;
            const double roll_norm = roll.norm();
            if (roll_norm > 0) {
              const double cap = inertia_factor * m_star * roll_norm / std::max(dt, 1e-300);
              torque -= weight * std::min(mu_r * r_star * fn, cap) * roll / roll_norm;
            }
          }
          elastic += weight * share * (0.4 * kn * delta * delta + 0.5 * st * xi.squaredNorm());
          if (delta > deepest) deepest = delta, deepest_key = key;
          if (delta > max_overlap_ * r) overlap.store(true, std::memory_order_relaxed);
          ++local_contacts;
        };
        auto spin_cross_n = [](const R& om, const V& nrm) -> V {  // omega x n
          if constexpr (D == 2)
            return V(-om[0] * nrm.y(), om[0] * nrm.x());
          else
            return om.cross(nrm);
        };

        // Particle-particle contacts, every solid set.
        for (std::size_t b = 0; b < solids_.size(); ++b) {
          const SolidSet& B = solids_[b];
          const ParticleSet<D>& sb = *B.set;
          const auto& xb = sb.position();
          const auto& vb = sb.velocity();
          const auto& wb = *sb.angular_velocity;
          const auto& mb = sb.mass();
          const auto& idb = sb.id();
          const PairLaw& lw = law(a, b);
          if (a == b && sa.rigid.enabled) continue;  // a clump does not touch itself
          // Spheres of radii r and r_b: in contact within r + r_b, R* = r r_b / (r + r_b); the
          // contact point lies r from i's centre and r_b from j's.
          const double rb = B.radius, range = r + rb, r_star = r * rb / range;
          const double weight = A.mass_factor / std::min(A.mass_factor, B.mass_factor);
          sc.grid.for_each_neighbour(
              x[i], sc.binned[B.scene_index], xb, range,
              [&](Index j, const V& d, double r2) {
                if (a == b && j == i) return;
                const double dist = std::sqrt(r2);
                if (dist == 0) return;
                const V nrm = d / dist;
                const V vc = v[i] - vb[j] - spin_cross_n(r * w[i] + rb * wb[j], nrm);
                const double mj = mb[j] * B.mass_factor;
                const std::int64_t key = (static_cast<std::int64_t>(B.scene_index) << 40) | idb[j];
                contact(key, nrm, range - dist, vc, mi * mj / (mi + mj), r_star, lw, 0.5,
                        w[i] - wb[j], weight);
              },
              stencil_);
        }

        // Walls.
        const PairLaw& lw = law(a, wall_mat);
        if constexpr (D == 2) {
          std::array<int, 8> touched{};
          int ntouched = 0;
          for (const auto& s : segments_) {
            const Vec<2> ab = s.b - s.a;
            const double t = (x[i] - s.a).dot(ab) / ab.squaredNorm();
            if (t <= 0 || t >= 1) continue;
            const Vec<2> d = x[i] - (s.a + t * ab);
            const double dist = d.norm();
            if (dist >= r || dist == 0) continue;
            if (ntouched < 8) touched[ntouched++] = s.index;
            const Vec<2> nrm = d / dist;
            contact(-1 - 2 * static_cast<std::int64_t>(s.index), nrm, r - dist,
                    v[i] - r * spin_cross_n(w[i], nrm), mi, r, lw, 1.0, w[i], 1.0);
          }
          for (std::size_t k = 0; k < vertices_.size(); ++k) {
            const Vec<2> d = x[i] - vertices_[k];
            const double dist = d.norm();
            if (dist >= r || dist == 0) continue;
            bool face = false;
            for (int q = 0; q < ntouched; ++q)
              face = face || touched[q] == vertex_segments_[k][0] ||
                     touched[q] == vertex_segments_[k][1];
            if (face) continue;
            const Vec<2> nrm = d / dist;
            contact(-2 - 2 * static_cast<std::int64_t>(k), nrm, r - dist,
                    v[i] - r * spin_cross_n(w[i], nrm), mi, r, lw, 1.0, w[i], 1.0);
          }
          if (gate_on) {  // the gate: its face, else its nearer end, moving at gate_v
            PairLaw gate_law = lw;
            if (gate_.friction >= 0) gate_law.friction = gate_.friction;
            const Vec<2> ab = gate_b - gate_a;
            const double t = (x[i] - gate_a).dot(ab) / ab.squaredNorm();
            const Vec<2> foot = t <= 0 ? gate_a : t >= 1 ? gate_b : Vec<2>(gate_a + t * ab);
            const Vec<2> d = x[i] - foot;
            const double dist = d.norm();
            if (dist < r && dist > 0) {
              const std::int64_t face = static_cast<std::int64_t>(segments_.size());
              const std::int64_t end = static_cast<std::int64_t>(vertices_.size()) + (t >= 1);
              const Vec<2> nrm = d / dist;
              contact(t > 0 && t < 1 ? -1 - 2 * face : -2 - 2 * end, nrm, r - dist,
                      v[i] - gate_v - r * spin_cross_n(w[i], nrm), mi, r, gate_law, 1.0, w[i], 1.0);
            }
          }
        } else {
          for (const auto& f : faces_) {
            const int ax = f.axis;
            bool inside = true;
            for (int d = 0; d < 3; ++d)
              if (d != ax) inside = inside && x[i][d] >= f.lo[d] && x[i][d] <= f.hi[d];
            if (!inside) continue;
            const bool low = f.coord == f.lo[ax];
            const double dist = low ? x[i][ax] - f.coord : f.coord - x[i][ax];
            if (dist >= r || dist <= 0) continue;
            V nrm = V::Zero();
            nrm[ax] = low ? 1.0 : -1.0;
            contact(-1 - 2 * static_cast<std::int64_t>(f.index + 64 * f.object), nrm, r - dist,
                    v[i] - r * spin_cross_n(w[i], nrm), mi, r, lw, 1.0, w[i], 1.0);
          }
        }
        acc[i] = force / mi;
        alpha[i] = torque / (inertia_factor * mi);
        if (side_wall_rate_ > 0 && !sa.rigid.enabled) {
          // The side walls' friction on the grain's slice: against its velocity (the contact
          // point on a side wall moves with the grain's centre: in-plane spin does not move it),
          // capped so that it alone never reverses the velocity within this (sub-)step.
          const double speed = v[i].norm();
          if (speed > 0) {
            const double decel = side_wall_rate_ * r * fn_sum / mi;
            acc[i] -= std::min(decel, speed / std::max(dt, 1e-300)) / speed * v[i];
          }
        }
        if (settling) {  // dynamic relaxation before the release
          acc[i] -= settling_damping_ * v[i];
          alpha[i] -= settling_damping_ * w[i];
        }
        A.elastic[i] = elastic / A.mass_factor;
        A.deepest[i] = deepest;
        A.deepest_key[i] = deepest_key;
        A.found[i] = found;
        local_most = std::max(local_most, found);
      }
      contacts.fetch_add(local_contacts, std::memory_order_relaxed);
      for (int seen = most_found.load();
           local_most > seen && !most_found.compare_exchange_weak(seen, local_most);) {
      }
    });
  }
  // Swap in the new contact lists (each particle wrote only its own).
  long long particles = 0;
  for (auto& A : solids_) {
    A.contacts->swap(A.next);
    particles += static_cast<long long>(A.set->size());
  }
  if (dt > 0 && particles > 0) {
    contact_sum_ += static_cast<double>(contacts.load()) / static_cast<double>(particles);
    ++evaluations_;
  }
  // Beyond the history table's capacity the run stops, naming the particle with the most contacts
  // (the lowest id among equals, so the message does not depend on the memory order).
  const int most = most_found.load();
  max_contacts_ = std::max(max_contacts_, most);
  if (most > ContactList<D>::kCapacity) {
    Id most_id = -1;
    const SolidSet* most_set = nullptr;
    for (const auto& A : solids_) {  // the first set that has one, its lowest id
      for (std::size_t i = 0; i < A.set->size(); ++i)
        if (A.found[i] == most && (most_id < 0 || A.set->id()[i] < most_id))
          most_id = A.set->id()[i];
      if (most_id >= 0) {
        most_set = &A;
        break;
      }
    }
    std::ostringstream os;
    os << "the particle touches " << most << " particles and walls at once, more than the contact "
       << "history table holds (" << ContactList<D>::kCapacity << " in " << D
       << "D; a dense packing of equal particles has " << (D == 2 ? 6 : 12)
       << "): the overlaps are far too deep for the contact law; reduce /time/cfl, stiffen the "
          "material or lower /modules/dem/hertz_mindlin/max_overlap to stop earlier";
    RunError e("dem/hertz_mindlin", most_id, os.str());
    e.set = most_set->set->name();
    throw e;
  }
  if (overlap) {
    // Name the deepest pair.
    double worst = 0, worst_r = 1;
    Id who = -1;
    std::int64_t key = 0;
    std::string set;
    for (const auto& A : solids_)
      for (std::size_t i = 0; i < A.set->size(); ++i)
        if (A.deepest[i] / A.radius > worst / worst_r)
          worst = A.deepest[i], worst_r = A.radius, who = A.set->id()[i], key = A.deepest_key[i],
          set = A.set->name();
    std::ostringstream os;
    os << "contact overlap " << worst / worst_r << " r with ";
    if (key >= 0)
      os << "particle " << (key & ((std::int64_t{1} << 40) - 1)) << " of set "
         << sc.sets[static_cast<std::size_t>(key >> 40)]->name();
    else
      os << "a wall";
    os << " exceeds /modules/dem/hertz_mindlin/max_overlap = " << max_overlap_
       << " r: the contact is too stiff for the step or the particles were generated "
          "overlapping; reduce /time/cfl, or for soft material at high impact speed (Hertz: "
          "delta/R grows as (v^2 / E)^(2/5)) raise the limit (--resume DIR --set "
          "/modules/dem/hertz_mindlin/max_overlap=...)";
    RunError e("dem/hertz_mindlin", who, os.str());
    e.set = set;
    throw e;
  }
}

template <int D>
void HertzMindlin<D>::dt_limits(std::vector<DtLimit>& out) const {
  double t = INFINITY;
  for (const auto& A : solids_)
    t = std::min(t, A.t_rayleigh);
  // With sub-steps both limits bound the sub-step, dt / substeps.
  const double n = substeps_ == 0 ? kMaxSubsteps : substeps_;
  out.push_back(
      {substeps_ != 1 ? "dem/hertz_mindlin Rayleigh (per sub-step)" : "dem/hertz_mindlin Rayleigh",
       n * t});
  // Sub-steps look up contacts in the grid binned at the step's start: a grain may travel at most
  // half the cell's margin beyond the contact range in one step (a neighbour further out would
  // be missed).
  if (substeps_ != 1 && vmax_ > 0 && reach_ > 0)
    out.push_back({"dem/hertz_mindlin sub-step travel", 0.5 * reach_ / vmax_, false});
  // Explicit damping decays monotonically while rate x dt <= 1 (the cfl factor is not needed).
  if (settling_damping_ > 0)
    out.push_back({"dem/hertz_mindlin settling damping", n / settling_damping_, false});
}

template <int D>
double HertzMindlin<D>::stored_energy(const Scene<D>&) const {
  double e = 0;
  for (const auto& A : solids_) {
    const auto& w = *A.set->angular_velocity;
    const auto& m = A.set->mass();
    const double I = 0.4 * A.radius * A.radius;
    e += deterministic_sum(A.set->size(), [&](std::size_t i) {
      const double el = i < A.elastic.size() ? A.elastic[i] : 0.0;
      return 0.5 * I * m[i] * w[i].squaredNorm() + el;
    });
  }
  return e;
}

template <int D>
Json HertzMindlin<D>::info() const {
  Json laws = Json::array();
  for (std::size_t a = 0; a < n_mat_; ++a)
    for (std::size_t b = a; b < n_mat_; ++b) {
      const PairLaw& l = laws_[a * n_mat_ + b];
      if (l.E_star == 0) continue;
      laws.push_back({{"sets",
                       {a + 1 == n_mat_ ? "walls" : solid_names_[a],
                        b + 1 == n_mat_ ? "walls" : solid_names_[b]}},
                      {"E_star_Pa", l.E_star},
                      {"G_star_Pa", l.G_star},
                      {"restitution", l.restitution},
                      {"beta_calibrated", l.beta}});
    }
  double tr = INFINITY;
  for (const auto& A : solids_)
    tr = std::min(tr, A.t_rayleigh);
  Json radii = Json::object();
  for (const auto& A : solids_)
    radii[A.set->name()] = A.radius;
  return {{"radius_m", 0.5 * dx_max_},
          {"radii_m", radii},
          {"rayleigh_time_s", tr},
          {"substeps", substeps_},
          {"side_wall_rate", side_wall_rate_},
          {"substeps_most", substeps_ == 0 ? substeps_used_ : substeps_},
          {"contacts_per_particle", evaluations_ ? contact_sum_ / evaluations_ : 0.0},
          {"max_contacts_per_particle", max_contacts_},
          {"contact_table_capacity", ContactList<D>::kCapacity},
          {"pairs", laws}};
}

template <int D>
Json HertzMindlin<D>::save_state() const {
  return {{"contact_sum", contact_sum_},
          {"evaluations", evaluations_},
          {"max_contacts", max_contacts_},
          {"substeps_used", substeps_used_},
          {"vmax", vmax_}};
}

template <int D>
Json HertzMindlin<D>::summary() const {
  return {{"max_contacts_per_particle", max_contacts_}};
}

template <int D>
void HertzMindlin<D>::load_state(const Json& s) {
  contact_sum_ = s.at("contact_sum").get<double>();
  evaluations_ = s.at("evaluations").get<long long>();
  max_contacts_ = s.value("max_contacts", 0);  // (absent in checkpoints from before it)
  substeps_used_ = s.value("substeps_used", 0);
  vmax_ = s.value("vmax", 0.0);
}

template class HertzMindlin<2>;
template class HertzMindlin<3>;

}  // namespace upm::dem
