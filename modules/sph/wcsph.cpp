#include "modules/sph/wcsph.hpp"

#include "modules/sph/pair_rows.hpp"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <sstream>

#include "engine/errors.hpp"
#include "engine/integrator.hpp"
#include "engine/kernels.hpp"
#include "engine/reduce.hpp"
#include "engine/scene.hpp"

namespace upm::sph {

using schema::Json;

namespace {

constexpr const char* kPtr = "/modules/sph/wcsph";

struct Maxima {
  double a = 0;            // the largest |a|^2
  std::size_t paired = 0;  // particles with a fluid neighbour closer than dx / 2
  void join(const Maxima& o) {
    a = std::max(a, o.a);
    paired += o.paired;
  }
};

// (rho/rho0)^gamma, with the common gamma = 7 by multiplication.
inline double tait_power(double r, double gamma) {
  if (gamma == 7.0) {
    const double r2 = r * r, r4 = r2 * r2;
    return r4 * r2 * r;
  }
  return std::pow(r, gamma);
}

// Each particle's acceleration in a rigid body: A + alpha x r + Omega x (Omega x r), r from the
// centre of mass, with the body's last A and Omega (the step's start) and alpha from its torque
// (3D: I^-1 (T - Omega x L), Euler's equations in the world frame). Before the body's first kick
// (the run's first force evaluation) it has no A yet: gravity on its free axes stands in, the
// acceleration of a body the water does not yet hold (a box released at the surface); 0 there
// would extrapolate rho g r into the water under a body that is falling.
template <int D>
void wall_acceleration(const ParticleSet<D>& s, const Vec<D>& gravity, std::vector<Vec<D>>& out) {
  using Int = LeapfrogKDK<D>;
  const RigidBody<D>& b = s.rigid;
  const auto& x = s.position();
  out.resize(s.size());
  if (!b.initialised) {
    Vec<D> a = gravity;
    for (int d = 0; d < D; ++d)
      if (!b.translate[d]) a[d] = 0.0;
    std::fill(out.begin(), out.end(), a);
    return;
  }
  Rot<D> alpha = b.Alpha;
  if constexpr (D == 3)
    if (b.rotate) alpha = Int::world_inertia(b).ldlt().solve(b.T - b.Omega.cross(b.L));
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec<D> r = x[i] - b.X;
    out[i] =
        b.A + Int::spin_cross(alpha, r) + Int::spin_cross(b.Omega, Int::spin_cross(b.Omega, r));
  }
}

}  // namespace

template <int D>
Json WcSph<D>::parameters(int) {
  return schema::object(
      "weakly-compressible SPH water",
      {{"kernel", schema::string("the scene's /kernel under its older name: a config that sets it "
                                 "here has it moved to /kernel (giving both is an error)",
                                 std::nullopt, {"cubic_spline", "wendland_c2"})},
       {"c0", schema::number({.doc = "speed of sound; default 10 max(v_expected, sqrt(g H))",
                              .unit = "m/s",
                              .gt = 0.0})},
       {"expected_max_velocity",
        schema::number({.doc = "largest flow speed expected, for c0; default max(sqrt(2 g H), "
                               "initial speeds)",
                        .unit = "m/s",
                        .gt = 0.0})},
       {"gamma", schema::number({.doc = "Tait exponent (Eq. 3)", .def = 7.0, .min = 1.0})},
       {"viscosity", schema::number({.doc = "kinematic viscosity for the Morris laminar term",
                                     .unit = "m^2/s",
                                     .def = 1e-6,
                                     .min = 0.0})},
       {"artificial_viscosity",
        schema::number({.doc = "Monaghan artificial viscosity alpha (0: off)",
                        .def = 0.01,
                        .min = 0.0,
                        .max = 1.0})},
       {"density_diffusion",
        schema::string("density diffusion term", "fourtakas", {"fourtakas", "molteni", "none"})},
       {"delta",
        schema::number(
            {.doc = "density diffusion coefficient delta", .def = 0.1, .min = 0.0, .max = 1.0})},
       {"negative_pressure",
        schema::string("fluid pressure below zero: keep it (tension) or clip it to zero", "clip",
                       {"keep", "clip"})},
       {"still_water_level",
        schema::number({.doc = "initial pressure from one still-water level, P = rho0 g (level - "
                               "z), instead of each column's own top (for water under a floating "
                               "or partly immersed body)",
                        .unit = "m"})},
       {"max_paired_fraction",
        schema::number({.doc = "fraction of fluid particles with a fluid neighbour closer than "
                               "dx/2 above which the run is stopped (the pairing instability; "
                               "1: never)",
                        .def = 0.1,
                        .gt = 0.0,
                        .max = 1.0})},
       {"density_limit",
        schema::number({.doc = "compression rho/rho0 - 1 above which the run is stopped as "
                               "unstable; expansion is floored at rho0 (1 - limit)",
                        .def = 0.3,
                        .gt = 0.0,
                        .max = 1.0})},
       {"solid_walls",
        schema::array(schema::string("a rigid solid set", std::nullopt, {"slide", "box", "grains"}),
                      "rigid solid sets that the water sees as walls, as the fixed walls but "
                      "moving with their body (Adami's pressure with the body's acceleration, "
                      "no slip at its velocity): the water cannot enter them, and its pressure "
                      "and viscous forces on their particles are added to the body (a solid box; "
                      "coupling/darcy leaves these sets out). Each must be a rigid clump on the "
                      "water's spacing")}});
}

template <int D>
WcSph<D>::WcSph(const Json& p, const Json& scene) {
  kernel_ = kernel_kind(scene);
  diffusion_ = p["density_diffusion"] == "none"      ? Diffusion::None
               : p["density_diffusion"] == "molteni" ? Diffusion::Molteni
                                                     : Diffusion::Fourtakas;
  gamma_ = p["gamma"].get<double>();
  nu_ = p["viscosity"].get<double>();
  alpha_ = p["artificial_viscosity"].get<double>();
  delta_ = p["delta"].get<double>();
  density_limit_ = p["density_limit"].get<double>();
  max_paired_ = p["max_paired_fraction"].get<double>();
  clip_negative_ = p["negative_pressure"] == "clip";
  if (p.contains("c0")) c0_given_ = p["c0"].get<double>();
  if (p.contains("still_water_level")) {
    level_given_ = true;
    level_ = p["still_water_level"].get<double>();
  }
  if (p.contains("expected_max_velocity"))
    v_expected_given_ = p["expected_max_velocity"].get<double>();
  dx_ = scene["spacing"].get<double>();
  // The fluid pair terms are computed in float (pair_rows.hpp): masses, kernel gradients and
  // their products stay well inside float's range for spacings of 1e-6 to 1e4 m (in 3D the
  // product of two masses overflows near 3e5 m, the kernel gradient near h = 2e-8 m).
  if (!(dx_ >= 1e-6 && dx_ <= 1e4))
    throw ConfigError("/spacing",
                      "sph/wcsph computes its pair terms in float, which holds for "
                      "spacings of 1e-6 to 1e4 m; " +
                          std::to_string(dx_) + " m is outside");
  h_ = dx_ * scene["h_over_dx"].get<double>();
  for (int d = 0; d < D; ++d)
    g_[d] = scene["gravity"][d].get<double>();
  for (int d = 0; d + 1 < D; ++d)
    if (g_[d] != 0.0)
      throw ConfigError("/gravity/" + std::to_string(d),
                        "sph/wcsph initialises the hydrostatic pressure along the last axis: "
                        "gravity must point along it");
  if (!scene["sets"].contains("fluid"))
    throw ConfigError(kPtr, "sph/wcsph needs a 'fluid' set (/sets/fluid)");
  rho0_ = scene["sets"]["fluid"]["density"].get<double>();
  for (std::size_t k = 0; k < p["solid_walls"].size(); ++k) {
    const std::string name = p["solid_walls"][k].get<std::string>();
    const std::string ptr = std::string(kPtr) + "/solid_walls/" + std::to_string(k);
    if (!scene["sets"].contains(name))
      throw ConfigError(ptr, "set '" + name + "' is not in the scene (/sets/" + name + ")");
    if (!scene["sets"][name].contains("rigid"))
      throw ConfigError(ptr, "set '" + name + "' is not a rigid clump (/sets/" + name +
                                 "/rigid): a wall to the water moves as one body");
    if (std::abs(set_spacing(scene, name) - dx_) > 1e-9 * dx_)
      throw ConfigError(ptr, "set '" + name + "' has its own spacing (/sets/" + name +
                                 "/spacing): a wall to the water is on the water's lattice, "
                                 "whose volume dx^D its particles take");
    for (const auto& other : solid_walls_)
      if (other == name) throw ConfigError(ptr, "set '" + name + "' is listed twice");
    solid_walls_.push_back(name);
  }
  if (scene["sets"].contains("walls")) {
    const int layers = scene["sets"]["walls"]["layers"].get<int>();
    if (layers * dx_ < 2.0 * h_ * (1 - 1e-9))
      throw ConfigError("/sets/walls/layers",
                        std::to_string(layers) + " layers of " + std::to_string(dx_) +
                            " m do not cover the kernel support 2h = " + std::to_string(2 * h_) +
                            " m: fluid would leak through the walls; use at least " +
                            std::to_string(static_cast<int>(std::ceil(2 * h_ / dx_ - 1e-9))));
  }
}

template <int D>
void WcSph<D>::setup(Scene<D>& sc) {
  fluid_ = sc.find("fluid");
  walls_ = sc.find("walls");
  acc_ = &fluid_->template add<V>("sph_acceleration", false);
  fluid_->acceleration_sources.push_back(acc_);
  fluid_->add_integrated("density", "drho");
  drho_ = &fluid_->template get<double>("drho");
  pressure_ = &fluid_->template add<double>("pressure", true);
  if (walls_) {
    Boundary b;
    b.set = walls_;
    b.pressure = &walls_->template add<double>("pressure", true);
    bounds_.push_back(std::move(b));
  }
  for (const auto& name : solid_walls_) {
    Boundary b;
    b.set = sc.find(name);
    b.moving = true;
    b.pressure = &b.set->template add<double>("pressure", true);
    b.force = &b.set->template add<V>("sph_acceleration", false);
    b.set->acceleration_sources.push_back(b.force);
    bounds_.push_back(std::move(b));
  }
  for (auto& b : bounds_)  // after every push_back: own_rho's address is final
    b.rho = b.moving ? &b.own_rho : &b.set->density();

  // Hydrostatic initial state, column by column along the last axis.
  auto& x = fluid_->position();
  const std::size_t n = fluid_->size();
  const double gmag = -g_[D - 1];
  std::map<std::array<long, D - 1>, double> surface;
  auto column = [&](const V& p) {
    std::array<long, D - 1> c;
    for (int d = 0; d + 1 < D; ++d)
      c[d] = std::lround(std::floor(p[d] / dx_));
    return c;
  };
  double zmin = INFINITY, zmax = -INFINITY, vmax = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double top = x[i][D - 1] + 0.5 * dx_;
    auto [it, fresh] = surface.emplace(column(x[i]), top);
    if (!fresh) it->second = std::max(it->second, top);
    zmin = std::min(zmin, x[i][D - 1] - 0.5 * dx_);
    zmax = std::max(zmax, top);
    vmax = std::max(vmax, fluid_->velocity()[i].norm());
  }
  H_ = zmax - zmin;
  const double g_abs = g_.norm();
  v_expected_ =
      v_expected_given_ > 0 ? v_expected_given_ : std::max(std::sqrt(2.0 * g_abs * H_), vmax);
  c0_ = c0_given_ > 0 ? c0_given_ : 10.0 * std::max(v_expected_, std::sqrt(g_abs * H_));
  if (!(c0_ > 0))
    throw ConfigError(std::string(kPtr) + "/c0",
                      "cannot derive a speed of sound without gravity: give c0");
  B_ = rho0_ * c0_ * c0_ / gamma_;
  // At rest the deepest water is compressed by (1 + rho0 g H / B)^(1/gamma) - 1: above the
  // density limit the run would stop at its first step; say so now, with the c0 that is needed.
  const double rest = density_at(rho0_ * gmag * H_) / rho0_ - 1.0;
  if (!(rest < density_limit_)) {
    const double need =
        std::sqrt(gamma_ * gmag * H_ / (std::pow(1.0 + density_limit_, gamma_) - 1.0));
    std::ostringstream os;
    os << "c0 = " << c0_ << " m/s compresses the " << H_ << " m deep water at rest by "
       << 100 * rest << " %, above density_limit = " << density_limit_
       << ": the run would stop at once; c0 must exceed " << need
       << " m/s (and 10 x the flow speed for 1 % density error)";
    throw ConfigError(std::string(kPtr) + "/c0", os.str());
  }
  // A particle that starts among grains that displace the water holds its fluid fraction of its
  // cell (coupling/darcy displacement leaves it, and scales the masses where it is set up last).
  const std::vector<double>* fraction =
      fluid_->has("initial_fluid_fraction")
          ? &fluid_->template get<double>("initial_fluid_fraction")
          : nullptr;
  for (std::size_t i = 0; i < n; ++i) {
    const double top = level_given_ ? level_ : surface[column(x[i])];
    const double p = gmag > 0 ? rho0_ * gmag * std::max(0.0, top - x[i][D - 1]) : 0.0;
    const double rho = density_at(p);
    fluid_->density()[i] = rho;
    fluid_->mass()[i] = rho * std::pow(dx_, D) * (fraction ? (*fraction)[i] : 1.0);
    (*pressure_)[i] = p;
  }
}

template <int D>
std::vector<std::string> WcSph<D>::prepass_writes() const {
  std::vector<std::string> w = {"fluid/pressure", "fluid/density"};
  if (walls_) w.insert(w.end(), {"walls/pressure", "walls/density"});
  for (const auto& name : solid_walls_)
    w.push_back(name + "/pressure");
  return w;
}

template <int D>
std::vector<std::string> WcSph<D>::writes() const {
  std::vector<std::string> w = {"fluid/sph_acceleration", "fluid/drho"};
  for (const auto& name : solid_walls_)
    w.push_back(name + "/sph_acceleration");
  return w;
}

template <int D>
void WcSph<D>::prepass(Scene<D>& sc) {
  const std::size_t n = fluid_->size();
  auto& rho = fluid_->density();
  const auto& m = fluid_->mass();
  const auto& x = fluid_->position();
  const auto& v = fluid_->velocity();
  auto& p = *pressure_;
  std::atomic<bool> bad{false};
  // With clipped pressure the density is kept at or above rho0: a particle that meets a wall or
  // the bulk then builds pressure at once instead of first re-compressing from a splash's
  // expanded state (which lets droplets sink into walls).
  const double floor = clip_negative_ ? rho0_ : rho0_ * (1.0 - density_limit_);
  // Where grains displace the water (coupling/darcy displacement, which registers the fluid's
  // displacement_drho), a particle with grains in reach (solid_fraction > 0, from the last
  // step) takes the limit's floor instead: its density follows the space the grains leave it as
  // well as the space they take, and a floor at rho0 would keep every expansion as new volume.
  const std::vector<double>* grains_near =
      fluid_->has("displacement_drho") ? &fluid_->template get<double>("solid_fraction") : nullptr;
  const double floor_near = rho0_ * (1.0 - density_limit_);
  const auto& sorted = sc.cells(*fluid_).sorted;
  rows_.resize(n);
  const V lo = sc.grid.lower();
  const double cell_size = sc.grid.cell_size();
  // The largest speed of sound and flow speed (squared), for the time step and the Mach number.
  const std::pair<double, double> cv = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, 2048), std::pair<double, double>{0.0, 0.0},
      [&](const auto& r, std::pair<double, double> mx) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
          const std::size_t i = sorted[k];
          // Expansion (splashes, flow leaving a convex corner) is floored; compression beyond the
          // limit, or a non-finite density, is an instability and stops the run.
          const double f = grains_near && (*grains_near)[i] > 0 ? floor_near : floor;
          if (rho[i] < f) rho[i] = f;
          const double ratio = rho[i] / rho0_;
          if (!(ratio - 1.0 <= density_limit_)) bad.store(true, std::memory_order_relaxed);
          p[i] = B_ * (tait_power(ratio, gamma_) - 1.0);  // Eq. 3
          if (clip_negative_) p[i] = std::max(p[i], 0.0);
          const double c_i = sound_speed(ratio);
          mx.first = std::max(mx.first, c_i);
          mx.second = std::max(mx.second, v[i].squaredNorm());
          // What the vector pair loop reads (pair_rows.hpp), at the particle's rank: float,
          // positions relative to the particle's cell. Positions and velocities are final here:
          // the pre-pass runs after the neighbour rebuild, so x is in the cell it was binned in.
          const std::array<int, D> c = sc.grid.coords(x[i]);
          for (int d = 0; d < D; ++d) {
            rows_.xl[d][k] = static_cast<float>(x[i][d] - (lo[d] + c[d] * cell_size));
            rows_.cell[d][k] = static_cast<float>(c[d]);
            rows_.v[d][k] = static_cast<float>(v[i][d]);
          }
          rows_.drho[k] = static_cast<float>(rho[i] - rho0_);
          rows_.p_rho2[k] = static_cast<float>(p[i] / (rho[i] * rho[i]));
          rows_.sound[k] = static_cast<float>(c_i);
          rows_.m[k] = static_cast<float>(m[i]);
          rows_.vol[k] = static_cast<float>(m[i] / rho[i]);
        }
        return mx;
      },
      [](std::pair<double, double> a, const std::pair<double, double>& b) {
        return std::pair<double, double>{std::max(a.first, b.first), std::max(a.second, b.second)};
      });
  c_max_ = cv.first;
  mach_max_ = std::max(mach_max_, std::sqrt(cv.second) / c0_);
  if (bad) {
    std::size_t worst = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (!(rho[i] <= rho[worst])) worst = i;
    std::ostringstream os;
    os << "density " << rho[worst] << " kg/m^3 at (";
    for (int d = 0; d < D; ++d)
      os << (d ? ", " : "") << fluid_->position()[worst][d];
    os << ") is " << rho[worst] / rho0_ << " rho0, above the sane limit 1 + " << density_limit_
       << ": the run went unstable or c0 = " << c0_
       << " m/s is too low for the flow; reduce /time/cfl or raise " << kPtr << "/c0";
    RunError e("sph/wcsph", fluid_->id()[worst], os.str());
    e.set = "fluid";
    throw e;
  }
  for (auto& b : bounds_) {
    if (b.moving) {  // the cells it reaches and its particles' accelerations, this step's
      std::fill(b.near.begin(), b.near.end(), std::uint8_t{0});
      sc.grid.mark_neighbourhoods(sc.cells(*b.set), b.near);
      wall_acceleration(*b.set, sc.gravity, b.a_wall);
    } else if (b.near.empty()) {  // fixed walls: once (they are binned once)
      sc.grid.mark_neighbourhoods(sc.cells(*b.set), b.near);
    }
    with_kernel<D>(kernel_, h_, [&](const auto& kernel) { wall_pressure(sc, kernel, b); });
  }
}

template <int D>
template <class Kernel>
void WcSph<D>::wall_pressure(Scene<D>& sc, const Kernel& kernel, Boundary& b) {
  const std::size_t nw = b.set->size();
  b.p_rho2.resize(nw);
  b.mass.resize(nw);
  b.rho->resize(nw);
  const auto& xw = b.set->position();
  const auto& xf = fluid_->position();
  const auto& rho = fluid_->density();
  const auto& p = *pressure_;
  auto& pw = *b.pressure;
  auto& rhow = *b.rho;
  const auto& cells = sc.cells(*fluid_);
  const double support = kernel.support();
  const double vol = std::pow(dx_, D);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nw, 512), [&](const auto& r) {
    for (std::size_t w = r.begin(); w != r.end(); ++w) {
      double sum_w = 0, sum_pw = 0;
      V sum_rx = V::Zero();
      sc.grid.for_each_neighbour(xw[w], cells, xf, support, [&](Index f, const V& dx, double r2) {
        const double W = kernel.W(std::sqrt(r2));
        sum_w += W;
        sum_pw += p[f] * W;
        sum_rx += rho[f] * W * dx;  // dx = x_w - x_f
      });
      // Adami et al. (2012), Eq. 27, with the wall particle's acceleration a_w (0 for the fixed
      // walls); no suction at the wall.
      V ga = g_;
      if (b.moving) ga -= b.a_wall[w];
      const double pressure = sum_w > 0 ? std::max(0.0, (sum_pw + ga.dot(sum_rx)) / sum_w) : 0.0;
      pw[w] = pressure;
      rhow[w] = density_at(pressure);
      b.p_rho2[w] = pressure / (rhow[w] * rhow[w]);
      b.mass[w] = rhow[w] * vol;
    }
  });
}

template <int D>
void WcSph<D>::compute(Scene<D>& sc) {
  with_kernel<D>(kernel_, h_, [&](const auto& kernel) { interact(sc, kernel); });
}

template <int D>
template <class Kernel>
void WcSph<D>::interact(Scene<D>& sc, const Kernel& kernel) {
  const std::size_t n = fluid_->size();
  const auto& cells = sc.cells(*fluid_);
  auto& acc = *acc_;
  auto& drho = *drho_;
  const double support = kernel.support();
  const auto& xf = fluid_->position();
  const auto& vf = fluid_->velocity();
  const auto& rho = fluid_->density();
  const auto& mass = fluid_->mass();
  const auto& p = *pressure_;
  const double eta2 = 0.01 * h_ * h_;
  const double visc4 = 4.0 * nu_;
  const double diff = 2.0 * delta_ * h_ * c0_;
  const bool fourtakas = diffusion_ == Diffusion::Fourtakas;
  const bool diffuse = diffusion_ != Diffusion::None && delta_ > 0;
  const double hydro = 1.0 / (c0_ * c0_);  // rho^H_ab = hydro * rho0 * (g . x_ab)
  const double h = h_;
  const double close2 = 0.25 * dx_ * dx_;
  const double alpha = alpha_;
  const V g = g_;

  // Blocks of ranks, fixed by the particles' cells alone (so the blocks, and with them every sum,
  // do not depend on the thread count). A block's buffer covers its ranks and those its half
  // stencils reach beyond it: the next row of cells in 2D, the next plane of cells in 3D. 2D:
  // blocks of kBlock ranks (a row is short). 3D: blocks of whole cell planes (at least kBlock
  // ranks), so a buffer is its block and at most one plane more, about 2 n in all; with kBlock
  // ranks every block's buffer would reach a plane ahead, n^(5/3) in all.
  constexpr std::size_t kBlock = 512;
  block_start_.assign(1, 0);
  if constexpr (D == 2) {
    for (std::size_t e = kBlock; e < n; e += kBlock)
      block_start_.push_back(e);
  } else {
    const std::size_t plane = sc.grid.plane_cells();
    for (std::size_t c = plane; c < sc.grid.cell_count(); c += plane) {
      const std::size_t e = cells.cell_start[c];  // the first rank of the plane starting at c
      if (e >= n) break;
      if (e - block_start_.back() >= kBlock) block_start_.push_back(e);
    }
  }
  block_start_.push_back(n);
  const std::size_t nb = n ? block_start_.size() - 1 : 0;
  reach_.resize(nb);
  offset_.resize(nb + 1);
  reach_max_.resize(nb);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 16), [&](const auto& r) {
    for (std::size_t b = r.begin(); b != r.end(); ++b) {
      const std::size_t s = block_start_[b], e = block_start_[b + 1];
      reach_[b] =
          std::max<std::size_t>(e, sc.grid.forward_reach(cells.cell[cells.sorted[s]],
                                                         cells.cell[cells.sorted[e - 1]], cells));
    }
  });
  offset_[0] = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    offset_[b + 1] = offset_[b] + (reach_[b] - block_start_[b]) + kRowPad;
    reach_max_[b] = std::max(reach_[b], b ? reach_max_[b - 1] : 0);
  }
  for (int d = 0; d < D; ++d)
    sum_f_[d].resize(offset_[nb]);
  sum_dr_.resize(offset_[nb]);
  sum_close_.resize(offset_[nb]);
  if (n)
    buffer_max_ = std::max(
        buffer_max_, static_cast<double>(offset_[nb] - nb * kRowPad) / static_cast<double>(n));

  // Pass 1: each pair once, in rank order inside each block: the fluid-fluid pairs in the vector
  // loop (pair_rows.hpp), then each particle's fluid-wall pairs.
  RowConstants kc{};
  kc.h = h;
  kc.alpha_k = kernel.normalisation();
  kc.rc2 = support * support;
  kc.close2 = close2;
  kc.two_rho0 = 2.0 * rho0_;
  kc.eta2 = eta2;
  kc.visc4 = visc4;
  kc.diff = diffuse ? diff : 0.0;
  kc.hydro_g = fourtakas ? hydro * rho0_ * g[D - 1] : 0.0;
  kc.alpha = alpha;
  kc.wendland = kernel_ == KernelKind::WendlandC2;
  // One fluid-wall pair, dx = x_f - x_w: adds the fluid particle's acceleration and density rate
  // (vw the wall particle's velocity; 0 for the fixed walls). The same function gives a moving
  // wall's reaction below, so the two are equal and opposite (to round-off: the fluid side sums its
  // pair terms before it multiplies by the mass, the body multiplies each).
  auto wall_term = [&](const V& vi, double rhoi, double pi, double ci, const V& vw, double mw,
                       double rhow, double pw_rho2, double F, const V& dx, double r2, V& a,
                       double& dr, double& mu_max) {
    const V u = vi - vw;
    const double vr = u.dot(dx);
    dr += mw * vr * F;
    double pij = std::max(pi, 0.0) + pw_rho2;  // no suction at walls
    if (vr < 0) {
      const double mu = h * vr / (r2 + eta2);
      mu_max = std::max(mu_max, -mu);
      pij -= alpha * 0.5 * (ci + c0_) * mu / (0.5 * (rhoi + rhow));
    }
    a -= (mw * pij * F) * dx;
    a += (mw * visc4 * F * r2 / ((rhoi + rhow) * (r2 + eta2))) * u;
  };
  const double mu_all = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, nb, 1), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double mu_max) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
          const std::size_t s = block_start_[b], e = block_start_[b + 1];
          // The buffers are zero here: pass 2 clears each entry as it reads it, every entry is
          // read once, and the padding only ever receives exact zeros (no clearing pass).
          RowSums out{};
          for (int d = 0; d < D; ++d)
            out.f[d] = sum_f_[d].data() + offset_[b];
          out.dr = sum_dr_.data() + offset_[b];
          out.close = sum_close_.data() + offset_[b];
          mu_max = std::max(mu_max, pair_rows<D>(sc.grid, cells, rows_, s, e, out, kc));
          for (std::size_t i = s; i < e; ++i) {
            const std::size_t slot = cells.sorted[i];
            const std::size_t cell = cells.cell[slot];
            bool near = false;
            for (const auto& bd : bounds_)
              near = near || bd.near[cell];
            if (!near) continue;  // no wall pair
            const V xi = xf[slot], vi = vf[slot];
            const double rhoi = rho[slot], pi = p[slot] / (rhoi * rhoi);
            const double ci = sound_speed(rhoi / rho0_);
            V a = V::Zero();
            double dr = 0;
            for (const auto& bd : bounds_) {
              if (!bd.near[cell]) continue;
              const auto& xw = bd.set->position();
              const auto& vw = bd.set->velocity();
              const auto& wrho = *bd.rho;
              sc.grid.for_each_neighbour(
                  xi, sc.cells(*bd.set), xw, support, [&](Index wl, const V& dx, double r2) {
                    wall_term(vi, rhoi, pi, ci, bd.moving ? vw[wl] : V::Zero(), bd.mass[wl],
                              wrho[wl], bd.p_rho2[wl], kernel.F(std::sqrt(r2)), dx, r2, a, dr,
                              mu_max);
                  });
            }
            for (int d = 0; d < D; ++d)
              out.f[d][i - s] += mass[slot] * a[d];
            out.dr[i - s] += static_cast<float>(dr);
          }
        }
        return mu_max;
      },
      [](double a, double b) { return std::max(a, b); });

  // Pass 2: each particle's block sum plus the earlier blocks' overlaps, in block order.
  // Takes entry k of the buffers and leaves it zero for the next step's pass 1.
  auto sum_at = [&](std::size_t k) {
    Sum t;
    for (int d = 0; d < D; ++d) {
      t.a[d] = sum_f_[d][k];  // the force until divided by the mass below
      sum_f_[d][k] = 0.0;
    }
    t.dr = sum_dr_[k];
    t.close = sum_close_[k] > 0.0f;
    sum_dr_[k] = sum_close_[k] = 0.0f;
    return t;
  };
  const auto& sorted = cells.sorted;
  const Maxima mx = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, nb, 1), Maxima{},
      [&](const tbb::blocked_range<std::size_t>& r, Maxima local) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
          const std::size_t s = block_start_[b], e = block_start_[b + 1];
          std::size_t first = b;  // the earliest block whose buffer reaches into this one
          while (first > 0 && reach_max_[first - 1] > s)
            --first;
          // The padding after this block's buffer receives only exact zeros from pass 1; cleared
          // here all the same, so that a non-finite value (a run going unstable) cannot outlive
          // the step in an entry no one reads.
          for (std::size_t k = offset_[b + 1] - kRowPad; k < offset_[b + 1]; ++k)
            sum_at(k);
          for (std::size_t i = s; i < e; ++i) {
            Sum t = sum_at(offset_[b] + (i - s));
            for (std::size_t o = first; o < b; ++o)
              if (reach_[o] > i) {
                const Sum u = sum_at(offset_[o] + (i - block_start_[o]));
                t.a += u.a;
                t.dr += u.dr;
                t.close |= u.close;
              }
            const std::size_t slot = sorted[i];
            t.a *= 1.0 / mass[slot];
            acc[slot] = t.a;
            drho[slot] = t.dr;
            // Squared norms here, their roots once below (the same maxima, fewer roots).
            local.a = std::max(local.a, (t.a + g).squaredNorm());
            local.paired += t.close;
            if (!std::isfinite(t.dr) || !t.a.allFinite()) local.a = INFINITY;
          }
        }
        return local;
      },
      [](Maxima a, const Maxima& b) {
        a.join(b);
        return a;
      });
  // The moving walls' reactions: each wall particle sums, over its fluid neighbours, minus the
  // force wall_term gave them (so momentum is exchanged to round-off), in the grid's fixed order.
  for (auto& bd : bounds_) {
    if (!bd.moving) continue;
    const auto& xw = bd.set->position();
    const auto& vw = bd.set->velocity();
    const auto& mb = bd.set->mass();
    auto& out = *bd.force;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, bd.set->size(), 256), [&](const auto& r) {
      for (std::size_t w = r.begin(); w != r.end(); ++w) {
        V f = V::Zero();
        double unused_mu = 0;
        sc.grid.for_each_neighbour(
            xw[w], cells, xf, support, [&](Index fl, const V& dxw, double r2) {
              const double rhof = rho[fl];
              V a = V::Zero();
              double dr = 0;
              wall_term(vf[fl], rhof, p[fl] / (rhof * rhof), sound_speed(rhof / rho0_), vw[w],
                        bd.mass[w], (*bd.rho)[w], bd.p_rho2[w], kernel.F(std::sqrt(r2)), V(-dxw),
                        r2, a, dr, unused_mu);
              f -= mass[fl] * a;
            });
        out[w] = f / mb[w];
      }
    });
  }
  mu_max_ = mu_all;
  a_max_ = std::sqrt(mx.a);
  const double paired = n ? static_cast<double>(mx.paired) / static_cast<double>(n) : 0.0;
  paired_max_ = std::max(paired_max_, paired);
  if (!std::isfinite(a_max_)) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (!acc[i].allFinite() || !std::isfinite(drho[i])) {
        bad = i;
        break;
      }
    RunError e("sph/wcsph", fluid_->id()[bad],
               "non-finite acceleration or density rate: the run went unstable; reduce "
               "/time/cfl");
    e.set = "fluid";
    throw e;
  }
  if (paired > max_paired_) {
    std::ostringstream os;
    os << 100 * paired << " % of the fluid particles have a fluid neighbour closer than dx/2 "
       << "(above " << kPtr << "/max_paired_fraction = " << max_paired_
       << "): the pairing instability"
       << (kernel_ == KernelKind::CubicSpline ? " of the cubic spline kernel" : "")
       << " (docs/stability.md); use /kernel = \"wendland_c2\""
       << (kernel_ == KernelKind::WendlandC2 ? " with a larger /h_over_dx" : "");
    RunError e("sph/wcsph", -1, os.str());
    e.set = "fluid";
    throw e;
  }
}

template <int D>
void WcSph<D>::dt_limits(std::vector<DtLimit>& out) const {
  out.push_back({"sph/wcsph acoustic", h_ / (c_max_ + mu_max_)});
  if (a_max_ > 0) out.push_back({"sph/wcsph force", std::sqrt(h_ / a_max_)});
  if (nu_ > 0) out.push_back({"sph/wcsph viscous", 0.125 * h_ * h_ / nu_, false});
}

template <int D>
double WcSph<D>::stored_energy(const Scene<D>&) const {
  // Compressional energy of the Tait fluid, e(rho) = int_rho0^rho P/s^2 ds, per particle mass.
  const auto& rho = fluid_->density();
  const auto& m = fluid_->mass();
  const double g1 = gamma_ - 1.0;
  const double e0 = B_ * (1.0 / (rho0_ * g1) + 1.0 / rho0_);
  return deterministic_sum(fluid_->size(), [&](std::size_t i) {
    const double r = rho[i];
    const double e = B_ * (std::pow(r / rho0_, gamma_) / (r * g1) + 1.0 / r) - e0;
    return m[i] * e;
  });
}

template <int D>
Json WcSph<D>::info() const {
  Json info = {{"c0_m_per_s", c0_},
               {"B_Pa", B_},
               {"rho0", rho0_},
               {"fluid_height_m", H_},
               {"expected_max_velocity_m_per_s", v_expected_},
               {"h_m", h_},
               {"kernel", kernel_name(kernel_)},
               {"vector_target", vector_target()},
               {"max_mach", mach_max_},
               {"max_paired_fraction", paired_max_},
               {"scatter_buffer_per_particle", buffer_max_},
               {"density_diffusion", diffusion_ == Diffusion::None      ? "none"
                                     : diffusion_ == Diffusion::Molteni ? "molteni"
                                                                        : "fourtakas"}};
  if (!checkpoint_target_.empty() && checkpoint_target_ != vector_target())
    info["checkpoint_vector_target"] = checkpoint_target_;  // resumed on another set
  return info;
}

template <int D>
Json WcSph<D>::save_state() const {
  return {{"c0", c0_},
          {"B", B_},
          {"H", H_},
          {"v_expected", v_expected_},
          {"c_max", c_max_},
          {"mu_max", mu_max_},
          {"a_max", a_max_},
          {"mach_max", mach_max_},
          {"paired_max", paired_max_},
          {"buffer_max", buffer_max_},
          {"vector_target", vector_target()}};
}

template <int D>
void WcSph<D>::load_state(const Json& s) {
  c0_ = s.at("c0").get<double>();
  B_ = s.at("B").get<double>();
  H_ = s.at("H").get<double>();
  v_expected_ = s.at("v_expected").get<double>();
  c_max_ = s.at("c_max").get<double>();
  mu_max_ = s.at("mu_max").get<double>();
  a_max_ = s.at("a_max").get<double>();
  // Run diagnostics, absent from checkpoints written before they existed.
  mach_max_ = s.value("mach_max", 0.0);
  paired_max_ = s.value("paired_max", 0.0);
  buffer_max_ = s.value("buffer_max", 0.0);
  // A run resumed on another instruction set continues correctly but not bit for bit: the
  // summary then names the checkpoint's set beside this machine's.
  checkpoint_target_ = s.value("vector_target", std::string(vector_target()));
}

template class WcSph<2>;
template class WcSph<3>;

}  // namespace upm::sph
