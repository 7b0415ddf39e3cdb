#include "modules/coupling/darcy.hpp"

#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <sstream>

#include <Eigen/Geometry>

#include "engine/errors.hpp"
#include "engine/integrator.hpp"
#include "engine/kernels.hpp"
#include "engine/reduce.hpp"
#include "engine/scene.hpp"

namespace upm::coupling {

using schema::Json;

namespace {

constexpr const char* kPtr = "/modules/coupling/darcy";
constexpr const char* kKey = "coupling/darcy";
// With displacement: the least fluid fraction Ergun's superficial speed takes (grains pressed
// closer than their packing, where 1 - (1 - n) S_F would fall towards 0).
constexpr double kMinFluidFraction = 0.05;

template <int D>
Rot<D> torque(const Vec<D>& r, const Vec<D>& f) {  // r x f
  if constexpr (D == 2)
    return Rot<D>(r.x() * f.y() - r.y() * f.x());
  else
    return r.cross(f);
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v;
  return os.str();
}

}  // namespace

template <int D>
double Darcy<D>::theta(double z) {
  if (z < 1e-3) return 0.5 + z / 12.0 - z * z * z / 720.0;
  return 1.0 / (-std::expm1(-z)) - 1.0 / z;
}

template <int D>
double Darcy<D>::local_ergun_rate(double eps, double speed) const {
  // The pair rate whose sum over a fluid particle's pairs, rate m_F S_F, makes its drag per unit
  // volume eps times Ergun's pressure drop a(eps) U + b(eps) |U| U, U = eps |v_F - v_P|, for the
  // water's mass eps rho_F per unit volume (in steady seepage the water, eps of the volume, takes
  // eps of the pressure gradient, which the drag balances: Gidaspow's beta): rate = eps (a(eps) +
  // b(eps) eps |v|) / (rho_F S_F), with 1 - eps = (1 - n) S_F taken out of a and b so that it
  // holds down to a fluid particle at the edge of the support.
  return solid_share_ *
         (150.0 * ergun_mu_ * (1.0 - eps) / (eps * eps * ergun_d_ * ergun_d_) +
          1.75 * rho_fluid_ * speed / (eps * ergun_d_)) /
         rho_fluid_;
}

template <int D>
Json Darcy<D>::parameters(int) {
  return schema::object(
      "Darcy drag between the fluid and every solid set (Eq. 9-16), one pair force per "
      "fluid-solid neighbour pair",
      {{"law", schema::string("drag law: darcy (the paper's, linear: rate beta = g eta / K) or "
                              "ergun (Ergun 1952, for coarse grains: rate (a + b |v_rel|) / rho_F "
                              "with a and b from grain_diameter and porosity)",
                              "darcy", {"darcy", "ergun"})},
       {"permeability",
        schema::number({.doc = "law darcy: hydraulic conductivity K of the solids (Darcy: v = K "
                               "i); required there",
                        .unit = "m/s",
                        .gt = 0.0})},
       {"eta", schema::number({.doc = "law darcy: dimensionless factor of the drag rate beta = "
                                      "g eta / K",
                               .def = 1.0,
                               .gt = 0.0})},
       {"grain_diameter",
        schema::number(
            {.doc = "law ergun: the grains' diameter D; required there", .unit = "m", .gt = 0.0})},
       {"porosity", schema::number({.doc = "the pore fraction n of the solid's volume; law "
                                           "ergun: required (its a and b); law darcy: only "
                                           "with buoyancy (the grains' share 1 - n of the "
                                           "volume the pressure pushes on; 0 if not given)",
                                    .gt = 0.0,
                                    .lt = 1.0})},
       {"fluid_viscosity",
        schema::number({.doc = "law ergun: the water's kinematic viscosity nu (mu = rho_F nu)",
                        .unit = "m^2/s",
                        .def = 1e-6,
                        .gt = 0.0})},
       {"scheme", schema::string("drag time integration: implicit (stable at any beta dt) or "
                                 "explicit (for comparison; stable while beta dt (1 + rho_F / "
                                 "rho_P) < 2)",
                                 "implicit", {"implicit", "explicit"})},
       {"buoyancy",
        schema::boolean("add the water's pressure on the solids, V_P rho_F (a_F - g) (grad p "
                        "less the drag's share; saturated porous bodies only, on the solid "
                        "alone; the paper has none); V_P is the solid's bulk volume m / rho, "
                        "times 1 - porosity where it is given",
                        false)},
       {"displacement",
        schema::boolean("the grains displace the water (not in the paper): each solid "
                        "particle's own volume, 1 - porosity of m / rho, enters the water's "
                        "continuity and pressure sums on the drag's kernel, so grains moving "
                        "into the water push it away and the water's pressure acts on each "
                        "grain with its reaction on the water (replaces buoyancy; needs "
                        "porosity and sph/wcsph)",
                        false)},
       {"solver",
        schema::string("implicit solve: direct (where one rigid body is the only coupled solid, "
                       "the diagonal fluid block is eliminated exactly and the body's few "
                       "unknowns solved by Cholesky; conjugate gradients where free grains or "
                       "several bodies are coupled) or pcg (always conjugate gradients, to "
                       "tolerance)",
                       "direct", {"direct", "pcg"})},
       {"tolerance", schema::number({.doc = "relative residual of the implicit solve",
                                     .def = 1e-10,
                                     .gt = 0.0,
                                     .lt = 1.0})},
       {"max_iterations",
        schema::integer({.doc = "iteration limit of the implicit solve (the run stops above it)",
                         .def = 2000,
                         .min = 1})}});
}

template <int D>
Darcy<D>::Darcy(const Json& p, const Json& scene) {
  ergun_ = p["law"] == "ergun";
  const std::string law = ergun_ ? "ergun" : "darcy";
  const bool buoyancy = p["buoyancy"].get<bool>();
  for (const char* key : {"permeability", "grain_diameter", "porosity"}) {
    const bool needed = (std::string(key) == "permeability") != ergun_;
    if (!ergun_ && std::string(key) == "porosity" && (buoyancy || p["displacement"].get<bool>()))
      continue;  // optional there (displacement checks it below)
    if (needed && !p.contains(key))
      throw ConfigError(std::string(kPtr) + "/" + key,
                        "required with /modules/coupling/darcy/law = \"" + law + "\"");
    if (!needed && p.contains(key))
      throw ConfigError(
          std::string(kPtr) + "/" + key,
          std::string("is not used by law \"") + law + "\"" +
              (ergun_ ? ": the ergun law derives its rate from grain_diameter and "
                        "porosity"
                      : ": set law = \"ergun\" to use the grains' size (porosity alone is taken "
                        "with buoyancy or displacement = true)"));
  }
  displacement_ = p["displacement"].get<bool>();
  if (displacement_ && buoyancy)
    throw ConfigError(std::string(kPtr) + "/buoyancy",
                      "displacement = true carries the water's pressure on the grains with its "
                      "reaction on the water; buoyancy would count it twice: set it false");
  if (displacement_ && !p.contains("porosity"))
    throw ConfigError(std::string(kPtr) + "/porosity",
                      "required with displacement = true: the grains' own volume is 1 - porosity "
                      "of their bulk volume");
  if (displacement_ && !(scene.contains("modules") && scene["modules"].contains("sph")))
    throw ConfigError(std::string(kPtr) + "/displacement",
                      "the displacement needs the water's pressure: enable /modules/sph/wcsph");
  eta_ = p["eta"].get<double>();
  wall_volume_ = std::pow(scene["spacing"].get<double>(), D);  // sph/wcsph's wall particles'
  if (p.contains("porosity")) solid_share_ = 1 - p["porosity"].get<double>();
  if (!scene["sets"].contains("fluid"))
    throw ConfigError(kPtr, "coupling/darcy needs a 'fluid' set (/sets/fluid)");
  rho_fluid_ = scene["sets"]["fluid"]["density"].get<double>();
  if (ergun_) {
    // Ergun (1952): -dp/dx = a U + b U^2, U the superficial velocity,
    //   a = 150 mu (1 - n)^2 / (n^3 D^2),  b = 1.75 rho (1 - n) / (n^3 D).
    const double d = p["grain_diameter"].get<double>(), n = p["porosity"].get<double>();
    const double mu = rho_fluid_ * p["fluid_viscosity"].get<double>();
    ergun_mu_ = mu;
    ergun_d_ = d;
    ergun_a_ = 150.0 * mu * (1 - n) * (1 - n) / (n * n * n * d * d);
    ergun_b_ = 1.75 * rho_fluid_ * (1 - n) / (n * n * n * d);
  }
  implicit_ = p["scheme"] == "implicit";
  buoyancy_ = p["buoyancy"].get<bool>();
  direct_ = p["solver"] == "direct";
  tol_ = p["tolerance"].get<double>();
  max_iter_ = p["max_iterations"].get<int>();
  // The sets the water sees as walls (/modules/sph/wcsph/solid_walls) are not porous: no drag.
  if (scene.contains("modules") && scene["modules"].contains("sph") &&
      scene["modules"]["sph"].contains("wcsph") &&
      scene["modules"]["sph"]["wcsph"].contains("solid_walls"))
    for (const auto& w : scene["modules"]["sph"]["wcsph"]["solid_walls"])
      walls_to_water_.push_back(w.get<std::string>());
  auto coupled = [&](const SetName& s) {
    return s.kind == SetKind::Solid && scene["sets"].contains(s.name) &&
           std::find(walls_to_water_.begin(), walls_to_water_.end(), s.name) ==
               walls_to_water_.end();
  };
  // The drag's kernel resolves the coarser of the water and the grains: h / dx of the largest
  // spacing among the fluid and the solid sets (a solid set may have its own, coarser pitch).
  double coarsest = scene["spacing"].get<double>();
  for (const auto& s : set_names())
    if (coupled(s)) coarsest = std::max(coarsest, set_spacing(scene, s.name));
  h_ = coarsest * scene["h_over_dx"].get<double>();
  own_grid_ = coarsest > scene["spacing"].get<double>();
  double g = 0;
  for (int d = 0; d < D; ++d)
    g += std::pow(scene["gravity"][d].get<double>(), 2);
  g = std::sqrt(g);
  if (!(g > 0) && !ergun_)
    throw ConfigError("/gravity", "coupling/darcy needs gravity: the drag rate is g eta / K");
  // The linear rate: Darcy's g eta / K, or Ergun's viscous term a / rho_F (the equivalent K).
  if (ergun_) {
    beta_ = ergun_a_ / rho_fluid_;
    K_ = g / beta_;
  } else {
    K_ = p["permeability"].get<double>();
    beta_ = g * eta_ / K_;
  }
  bool solid = false;
  for (const auto& s : set_names())
    solid = solid || coupled(s);
  if (!solid)
    throw ConfigError(kPtr,
                      "coupling/darcy needs a solid set (slide, box or grains) that is not a "
                      "wall to the water (/modules/sph/wcsph/solid_walls)");
  if (buoyancy_ && !(scene.contains("modules") && scene["modules"].contains("sph")))
    throw ConfigError(std::string(kPtr) + "/buoyancy",
                      "the buoyancy term needs the fluid's accelerations: enable "
                      "/modules/sph/wcsph");
  kernel_ = kernel_kind(scene);
}

template <int D>
void Darcy<D>::setup(Scene<D>& sc) {
  fluid_ = sc.find("fluid");
  fraction_ = &fluid_->template add<double>("solid_fraction", true);
  fluid_acc_ = &fluid_->template add<V>("darcy_acceleration", false);
  if (!implicit_ || displacement_) fluid_->acceleration_sources.push_back(fluid_acc_);
  if (displacement_) {
    fluid_->add_integrated("density", "displacement_drho");
    disp_drho_ = &fluid_->template get<double>("displacement_drho");
  }
  if (implicit_) {
    fluid_v_prev_ = &fluid_->template add<V>("velocity_prev", false);
    fluid_drag_ = &fluid_->template add<V>("drag_acceleration", false);
    fluid_->drift_sources.push_back(fluid_drag_);
  }
  for (auto& s : sc.sets) {
    if (s->kind() != SetKind::Solid) continue;
    if (std::find(walls_to_water_.begin(), walls_to_water_.end(), s->name()) !=
        walls_to_water_.end())
      continue;
    Solid S;
    S.set = s.get();
    S.acc = &s->template add<V>("darcy_acceleration", false);
    if (!implicit_ || buoyancy_ || displacement_) s->acceleration_sources.push_back(S.acc);
    if (displacement_) S.pore_p = &s->template add<double>("pore_pressure", true);
    S.rigid = s->rigid.enabled;
    if (implicit_) {
      S.v_prev = &s->template add<V>("velocity_prev", false);
      if (!S.rigid) {
        S.drag = &s->template add<V>("drag_acceleration", false);
        s->drift_sources.push_back(S.drag);
      }
    }
    for (int d = 0; d < D; ++d)
      S.free_axis[d] = !S.rigid || s->rigid.translate[d];
    S.spin = S.rigid && s->rigid.rotate;
    solids_.push_back(std::move(S));
  }
  if (own_grid_) {
    grid_.setup(sc.domain_lo, sc.domain_hi, 2.0 * h_);
    solid_bins_.resize(solids_.size());
  }
  if (displacement_) initial_fluid_fraction(sc);
}

template <int D>
void Darcy<D>::initial_fluid_fraction(Scene<D>& sc) {
  // Water that starts among the grains fills only their pores: each fluid particle in their
  // kernel's reach holds the fraction eps = 1 - (1 - n) S_F of its cell, so the water and the
  // grains start filling the space once, at rest. That includes the band a kernel wide around
  // them, where S_F is their smoothed edge: water placed beside a pile gives up that share. The
  // masses are scaled here, and sph/wcsph, where it is set up after this module (the order of
  // /modules), takes the fraction into the masses it sets.
  auto& eps = fluid_->template add<double>("initial_fluid_fraction", false);
  eps.assign(fluid_->size(), 1.0);
  const NeighbourGrid<D>& G = grid(sc);
  std::vector<Binned> bins(solids_.size());
  for (std::size_t k = 0; k < solids_.size(); ++k)
    G.bin(solids_[k].set->position(), solids_[k].set->id(), bins[k]);
  with_kernel<D>(kernel_, h_, [&](const auto& W) {
    const auto& x = fluid_->position();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, x.size(), 1024), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        double s_f = 0;
        for (std::size_t k = 0; k < solids_.size(); ++k) {
          ParticleSet<D>& s = *solids_[k].set;
          G.for_each_neighbour(x[i], bins[k], s.position(), W.support(),
                               [&](Index j, const V&, double r2) {
                                 s_f += s.mass()[j] / s.density()[j] * W.W(std::sqrt(r2));
                               });
        }
        eps[i] = std::max(1.0 - solid_share_ * s_f, kMinFluidFraction);
        fluid_->mass()[i] *= eps[i];
      }
    });
  });
}

template <int D>
std::vector<std::string> Darcy<D>::writes() const {
  std::vector<std::string> w = {"fluid/solid_fraction", "fluid/darcy_acceleration"};
  if (displacement_) w.push_back("fluid/displacement_drho");
  for (const auto& S : solids_) {
    w.push_back(S.set->name() + "/darcy_acceleration");
    if (displacement_) w.push_back(S.set->name() + "/pore_pressure");
  }
  return w;
}

template <int D>
template <class Kernel>
void Darcy<D>::build_pairs(Scene<D>& sc, const Kernel& W) {
  const std::size_t n = fluid_->size();
  const auto& x = fluid_->position();
  const auto& m = fluid_->mass();
  const double rc = 2.0 * h_;
  f_start_.assign(n + 1, 0);
  // Only fluid particles in cells next to a solid can have pairs: the others skip both scans.
  const NeighbourGrid<D>& G = grid(sc);
  near_solid_.assign(G.cell_count(), 0);
  for (const auto& S : solids_)
    G.mark_neighbourhoods(*S.cells, near_solid_);
  const auto& fcell = fluid_cells_->cell;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (!near_solid_[fcell[i]]) continue;  // f_start_[i + 1] stays 0
      Index count = 0;
      for (const auto& S : solids_)
        G.for_each_neighbour(x[i], *S.cells, S.set->position(), rc,
                             [&](Index, const V&, double) { ++count; });
      f_start_[i + 1] = count;
    }
  });
  for (std::size_t i = 0; i < n; ++i)
    f_start_[i + 1] += f_start_[i];
  pairs_.resize(f_start_[n]);
  pairs_max_ = std::max<long long>(pairs_max_, static_cast<long long>(pairs_.size()));
  auto& S_F = *fraction_;
  // Ergun's rate at each pair's relative speed at the start of the step (the last step's result;
  // with the explicit scheme the current velocities): held over the step, so the solve stays
  // linear and keeps its exactness and stability at any rate.
  const auto& vf_rate = implicit_ ? *fluid_v_prev_ : fluid_->velocity();
  const double inv_rho = 1.0 / rho_fluid_;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (!near_solid_[fcell[i]]) {
        S_F[i] = 0;
        continue;
      }
      Index next = f_start_[i];
      double sum = 0;
      // With displacement the water fills the fraction eps = 1 - (1 - n) S_F of the space:
      // the drag on it is eps times the bed's pressure drop (Darcy's or Ergun's, on the
      // superficial speed eps |v_F - v_P|, Ergun's with the local porosity eps). Without it the
      // water fills all the space, and the bed's porosity n is Ergun's.
      for (std::uint32_t k = 0; k < solids_.size(); ++k) {
        ParticleSet<D>& s = *solids_[k].set;
        const auto& ms = s.mass();
        const auto& rho = s.density();
        const auto& vs_rate = implicit_ ? *solids_[k].v_prev : s.velocity();
        G.for_each_neighbour(
            x[i], *solids_[k].cells, s.position(), rc, [&](Index j, const V&, double r2) {
              const double vol = ms[j] / rho[j];
              const double w = W.W(std::sqrt(r2));
              sum += vol * w;
              if (displacement_) {  // the rate needs eps, from the whole sum: set below
                pairs_[next++] = {static_cast<Index>(i), j, k, w, vol};
                return;
              }
              const double speed = (vf_rate[i] - vs_rate[j]).norm();
              const double rate = ergun_ ? (ergun_a_ + ergun_b_ * speed) * inv_rho : beta_;
              pairs_[next++] = {static_cast<Index>(i), j, k, rate * m[i] * vol * w, 0.0};
            });
      }
      S_F[i] = sum;
      if (!displacement_) continue;
      const double eps = std::max(1.0 - solid_share_ * sum, kMinFluidFraction);
      for (Index p = f_start_[i]; p < next; ++p) {
        Pair& pr = pairs_[p];  // c holds W and theta the solid's volume until here
        const ParticleSet<D>& s = *solids_[pr.k].set;
        const auto& vs_rate = implicit_ ? *solids_[pr.k].v_prev : s.velocity();
        const double rate =
            ergun_ ? local_ergun_rate(eps, (vf_rate[i] - vs_rate[pr.j]).norm()) : beta_ * eps;
        pr.c = rate * m[i] * pr.theta * pr.c;
        pr.theta = 0.0;
      }
    }
  });
  // Canonical orders, (cell, id) from the neighbour grid, so that no sum depends on the memory
  // order of the particles (which reorders and resumes change).
  f_coupled_.clear();
  for (const Index i : fluid_cells_->sorted)
    if (f_start_[i + 1] > f_start_[i]) f_coupled_.push_back(i);
  // The transpose, per solid set: each solid particle's pairs in canonical fluid order.
  for (std::uint32_t k = 0; k < solids_.size(); ++k) {
    Solid& S = solids_[k];
    const std::size_t ns = S.set->size();
    S.start.assign(ns + 1, 0);
    for (const Index i : f_coupled_)
      for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p)
        if (pairs_[p].k == k) ++S.start[pairs_[p].j + 1];
    for (std::size_t j = 0; j < ns; ++j)
      S.start[j + 1] += S.start[j];
    S.pairs.resize(S.start[ns]);
    std::vector<Index> fill(S.start.begin(), S.start.end() - 1);
    for (const Index i : f_coupled_)
      for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p)
        if (pairs_[p].k == k) S.pairs[fill[pairs_[p].j]++] = p;
    S.coupled.clear();
    S.body_pairs.clear();
    S.c_total = 0;
    for (const Index j : S.cells->sorted) {
      if (S.start[j + 1] == S.start[j]) continue;
      S.coupled.push_back(j);
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
        S.body_pairs.push_back(S.pairs[t]);
        S.c_total += pairs_[S.pairs[t]].c;
      }
    }
  }
}

template <int D>
void Darcy<D>::explicit_forces(double dt) {
  const auto& vf = fluid_->velocity();
  const auto& mf = fluid_->mass();
  auto& af = *fluid_acc_;
  // Stability of the explicit update: dt (sum c / m_F + sum c / m_P) < 2 on every pair bounds the
  // largest eigenvalue of the drag operator by 2 / dt.
  std::vector<double> zf(fluid_->size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 512), [&](const auto& r) {
    for (std::size_t q = r.begin(); q != r.end(); ++q) {
      const Index i = f_coupled_[q];
      V a = V::Zero();
      double csum = 0;
      for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
        const Pair& pr = pairs_[p];
        a -= pr.c * (vf[i] - solids_[pr.k].set->velocity()[pr.j]);
        csum += pr.c;
      }
      af[i] += a / mf[i];
      zf[i] = dt * csum / mf[i];
    }
  });
  double worst = 0;
  Index worst_f = 0;
  for (auto& S : solids_) {
    const auto& vs = S.set->velocity();
    const auto& ms = S.set->mass();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S.coupled.size(), 256),
                      [&](const auto& r) {
                        for (std::size_t q = r.begin(); q != r.end(); ++q) {
                          const Index j = S.coupled[q];
                          V a = V::Zero();
                          for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
                            const Pair& pr = pairs_[S.pairs[t]];
                            a += pr.c * (vf[pr.f] - vs[j]);
                          }
                          (*S.acc)[j] += a / ms[j];
                        }
                      });
    if (dt == 0.0) continue;  // the evaluation at t = 0: forces only, no stability check
    const double body = S.rigid ? S.set->rigid.mass : 0.0;
    for (const Index j : S.coupled) {
      double csum = 0;
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t)
        csum += pairs_[S.pairs[t]].c;
      const double zp = dt * (S.rigid ? S.c_total / body : csum / ms[j]);
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
        const Pair& pr = pairs_[S.pairs[t]];
        const double z = zf[pr.f] + zp;
        if (z > worst) worst = z, worst_f = pr.f;
      }
    }
  }
  z_max_ = std::max(z_max_, worst);
  if (worst > 2.0)
    throw RunError(kKey, fluid_->id()[worst_f],
                   "explicit Darcy drag unstable: dt (sum c/m_F + sum c/m_P) = " + fmt(worst) +
                       " > 2 at this fluid particle (beta dt = " + fmt(beta_ * dt) + "); use " +
                       std::string(kPtr) + "/scheme = \"implicit\" or set /time/dt_max below " +
                       fmt(1.8 * dt / worst) + " s");
}

template <int D>
template <class Kernel>
void Darcy<D>::buoyancy(Scene<D>& sc, const Kernel& W) {
  // B_P = V_P rho_F phi (a_F - g) on P alone: the pressure gradient on the grains' volume less
  // their share of the drag, which the pair drag already carries (-grad p = rho_F (g - a_F) - D
  // per unit volume from the fluid's momentum balance), so that a bed under steady seepage gets
  // the head drop once and still water pushes it up by its Archimedes weight. a_F is the
  // kernel-weighted mean of the fluid neighbours' total acceleration in the last step (their
  // `acceleration`, with gravity, plus the implicit drag's `drag_acceleration`); phi, the fluid's
  // share of the support outside the walls (sum_F V_F W / (1 - sum_w V_w W), at most 1), is 1
  // under water, 0 in air and between at the surface. Wall particles count only in phi, so a
  // grain on the floor keeps its full buoyancy and a dry grain beside a wall gets none.
  const auto& xf = fluid_->position();
  const auto& mf = fluid_->mass();
  const auto& rhof = fluid_->density();
  const auto& af = fluid_->acceleration();
  const std::vector<V>* df = implicit_ ? fluid_drag_ : nullptr;
  ParticleSet<D>* walls = sc.find("walls");
  const double support = W.support();
  for (auto& S : solids_) {
    ParticleSet<D>& s = *S.set;
    const auto& xs = s.position();
    const auto& ms = s.mass();
    const auto& rhos = s.density();
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, S.coupled.size(), 256), [&](const auto& r) {
          for (std::size_t q = r.begin(); q != r.end(); ++q) {
            const Index j = S.coupled[q];
            V acc = V::Zero();
            double fluid = 0, wall = 0;
            for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
              const Pair& pr = pairs_[S.pairs[t]];
              const double w = (mf[pr.f] / rhof[pr.f]) * W.W((xs[j] - xf[pr.f]).norm());
              fluid += w;
              acc += w * (df ? V(af[pr.f] + (*df)[pr.f]) : af[pr.f]);
            }
            if (!(fluid > 0)) continue;
            if (walls)
              grid(sc).for_each_neighbour(xs[j], *wall_cells_, walls->position(), support,
                                          [&](Index wl, const V&, double r2) {
                                            wall += walls->mass()[wl] / walls->density()[wl] *
                                                    W.W(std::sqrt(r2));
                                          });
            const double phi = std::min(1.0, fluid / std::max(1.0 - wall, 1e-12));
            const double vol = solid_share_ * ms[j] / rhos[j];
            (*S.acc)[j] += (vol * rho_fluid_ * phi / ms[j]) * (acc / fluid - sc.gravity);
          }
        });
  }
}

template <int D>
template <class Kernel>
void Darcy<D>::displacement(Scene<D>& sc, const Kernel& W) {
  // The grains as particles of the mixture in the water's sums (the header): their pore pressure
  // first, then the water's continuity and pressure terms from its pairs, the grains' reaction
  // from the same pairs taken from their side (the same function, so equal and opposite to
  // round-off, and each sum in a fixed order), and the pressure among the grains of a free set.
  if (!fluid_pressure_) fluid_pressure_ = &fluid_->template get<double>("pressure");
  const auto& xf = fluid_->position();
  const auto& vf = fluid_->velocity();
  const auto& mf = fluid_->mass();
  const auto& rhof = fluid_->density();
  const auto& pf = *fluid_pressure_;
  auto& af = *fluid_acc_;
  auto& drho = *disp_drho_;
  std::fill(drho.begin(), drho.end(), 0.0);
  for (auto& S : solids_) {
    auto& pp = *S.pore_p;
    std::fill(pp.begin(), pp.end(), 0.0);
    const auto& xs = S.set->position();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S.coupled.size(), 256),
                      [&](const auto& r) {
                        for (std::size_t q = r.begin(); q != r.end(); ++q) {
                          const Index j = S.coupled[q];
                          double wsum = 0, psum = 0;
                          for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
                            const Index f = pairs_[S.pairs[t]].f;
                            const double w = mf[f] / rhof[f] * W.W((xs[j] - xf[f]).norm());
                            wsum += w;
                            psum += w * pf[f];
                          }
                          if (wsum > 0) pp[j] = psum / wsum;
                        }
                      });
  }
  // The pair term: on the water, -V_F V_s (p_F + P_P) grad_F W; its continuity rate.
  auto pair = [&](Index f, const Solid& S, Index j, V& force, double& rate) {
    ParticleSet<D>& s = *S.set;
    const V r = xf[f] - s.position()[j];
    const V grad = W.F(r.norm()) * r;  // grad_F W_FP
    const double vs = solid_share_ * s.mass()[j] / s.density()[j];
    force = -(mf[f] / rhof[f]) * vs * (pf[f] + (*S.pore_p)[j]) * grad;
    rate = rhof[f] * vs * (vf[f] - s.velocity()[j]).dot(grad);
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 512), [&](const auto& r) {
    for (std::size_t q = r.begin(); q != r.end(); ++q) {
      const Index i = f_coupled_[q];
      V a = V::Zero();
      double dr = 0;
      for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
        V force;
        double rate;
        pair(i, solids_[pairs_[p].k], pairs_[p].j, force, rate);
        a += force;
        dr += rate;
      }
      af[i] += a / mf[i];
      drho[i] = dr;
    }
  });
  const double support = W.support();
  ParticleSet<D>* walls = sc.find("walls");
  const std::vector<double>* wall_p = walls ? &walls->template get<double>("pressure") : nullptr;
  for (auto& S : solids_) {
    const auto& xs = S.set->position();
    const auto& ms = S.set->mass();
    const auto& rhos = S.set->density();
    const auto& pp = *S.pore_p;
    // Every particle of the set: one without water in reach can still take the pressure of a
    // neighbour that has some, and must, for the pair's reaction.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S.set->size(), 256), [&](const auto& r) {
      for (std::size_t q = r.begin(); q != r.end(); ++q) {
        const Index j = static_cast<Index>(q);
        V f = V::Zero();
        for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
          V force;
          double rate;
          pair(pairs_[S.pairs[t]].f, S, j, force, rate);
          f -= force;
        }
        // The walls' pressure (Adami's, from the SPH pre-pass) on a grain beside them, as the
        // water gets it: without it the sums over the water alone, cut off by the wall, push
        // a submerged grain into the wall by 2 p grad eps. The walls take no reaction.
        if (walls && pp[j] > 0)
          grid(sc).for_each_neighbour(xs[j], *wall_cells_, walls->position(), support,
                                      [&](Index w, const V& d, double r2) {
                                        f -= solid_share_ * ms[j] / rhos[j] * wall_volume_ *
                                             (pp[j] + (*wall_p)[w]) * W.F(std::sqrt(r2)) * d;
                                      });
        // Among the grains of a free set (a rigid body's internal forces cancel).
        if (!S.rigid) {
          const double vj = solid_share_ * ms[j] / rhos[j];
          grid(sc).for_each_neighbour(xs[j], *S.cells, xs, support,
                                      [&](Index l, const V& d, double r2) {
                                        if (l == j || !(pp[j] + pp[l] > 0)) return;
                                        const double vl = solid_share_ * ms[l] / rhos[l];
                                        f -= vj * vl * (pp[j] + pp[l]) * W.F(std::sqrt(r2)) * d;
                                      });
        }
        (*S.acc)[j] += f / ms[j];
      }
    });
  }
}

template <int D>
void Darcy<D>::compute(Scene<D>& sc) {
  // The bins the pair search reads: the scene's, or with the drag's own grid its own, rebuilt
  // here (the scene has binned every set already: no particle is outside the grid).
  ParticleSet<D>* walls = sc.find("walls");
  fluid_cells_ = &sc.cells(*fluid_);
  for (auto& S : solids_)
    S.cells = &sc.cells(*S.set);
  wall_cells_ = walls ? &sc.cells(*walls) : nullptr;
  if (own_grid_) {
    grid_.bin(fluid_->position(), fluid_->id(), fluid_bins_);
    fluid_cells_ = &fluid_bins_;
    for (std::size_t k = 0; k < solids_.size(); ++k) {
      grid_.bin(solids_[k].set->position(), solids_[k].set->id(), solid_bins_[k]);
      solids_[k].cells = &solid_bins_[k];
    }
    if ((buoyancy_ || displacement_) && walls) {
      grid_.bin(walls->position(), walls->id(), wall_bins_);
      wall_cells_ = &wall_bins_;
    }
  }
  with_kernel<D>(kernel_, h_, [&](const auto& kernel) { build_pairs(sc, kernel); });
  if (!implicit_ || displacement_) std::fill(fluid_acc_->begin(), fluid_acc_->end(), V::Zero());
  if (!implicit_ || buoyancy_ || displacement_)
    for (auto& S : solids_)
      std::fill(S.acc->begin(), S.acc->end(), V::Zero());
  if (!implicit_) explicit_forces(sc.dt);
  if (buoyancy_) {
    with_kernel<D>(kernel_, h_, [&](const auto& kernel) { buoyancy(sc, kernel); });
  }
  if (displacement_) {
    with_kernel<D>(kernel_, h_, [&](const auto& kernel) { displacement(sc, kernel); });
  }
}

// ---- The implicit solve -------------------------------------------------------------------

template <int D>
Vec<D> Darcy<D>::solid_velocity(const Solid& S, Index j, int s) const {
  if (!S.rigid) return S.v[s][j];
  return S.bv[s] + LeapfrogKDK<D>::spin_cross(S.bw[s], S.set->position()[j] - S.set->rigid.X);
}

template <int D>
void Darcy<D>::apply(double dt, int src, int dst) {
  const auto& mf = fluid_->mass();
  auto& xf = fv_[src];
  auto& yf = fv_[dst];
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 512), [&](const auto& r) {
    for (std::size_t q = r.begin(); q != r.end(); ++q) {
      const Index i = f_coupled_[q];
      V y = mf[i] * xf[i];
      for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
        const Pair& pr = pairs_[p];
        y += dt * pr.theta * pr.c * (xf[i] - solid_velocity(solids_[pr.k], pr.j, src));
      }
      yf[i] = y;
    }
  });
  for (auto& S : solids_) {
    if (S.coupled.empty()) continue;
    if (!S.rigid) {
      const auto& ms = S.set->mass();
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S.coupled.size(), 256),
                        [&](const auto& r) {
                          for (std::size_t q = r.begin(); q != r.end(); ++q) {
                            const Index j = S.coupled[q];
                            V y = ms[j] * S.v[src][j];
                            for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
                              const Pair& pr = pairs_[S.pairs[t]];
                              y -= dt * pr.theta * pr.c * (xf[pr.f] - S.v[src][j]);
                            }
                            S.v[dst][j] = y;
                          }
                        });
      continue;
    }
    const RigidBody<D>& b = S.set->rigid;
    const auto& xs = S.set->position();
    using FT = Eigen::Matrix<double, D + R::RowsAtCompileTime, 1>;
    const FT ft = deterministic_accumulate(S.body_pairs.size(), FT(FT::Zero()), [&](std::size_t t) {
      const Pair& pr = pairs_[S.body_pairs[t]];
      const V f = pr.theta * pr.c * (xf[pr.f] - solid_velocity(S, pr.j, src));
      FT out;
      out << f, torque<D>(xs[pr.j] - b.X, f);
      return out;
    });
    S.bv[dst] = b.mass * S.bv[src] - dt * ft.template head<D>();
    S.bw[dst] = S.inertia * S.bw[src] - dt * ft.template tail<R::RowsAtCompileTime>();
  }
  mask(dst);
}

template <int D>
void Darcy<D>::mask(int s) {
  for (auto& S : solids_) {
    if (!S.rigid) continue;
    for (int d = 0; d < D; ++d)
      if (!S.free_axis[d]) S.bv[s][d] = 0.0;
    if (!S.spin) S.bw[s].setZero();
  }
}

template <int D>
double Darcy<D>::dot(int a, int b) const {
  double sum = deterministic_sum(f_coupled_.size(), [&](std::size_t q) {
    const Index i = f_coupled_[q];
    return fv_[a][i].dot(fv_[b][i]);
  });
  for (const auto& S : solids_) {
    if (S.coupled.empty()) continue;
    if (S.rigid)
      sum += S.bv[a].dot(S.bv[b]) + S.bw[a].dot(S.bw[b]);
    else
      sum += deterministic_sum(S.coupled.size(), [&](std::size_t q) {
        const Index j = S.coupled[q];
        return S.v[a][j].dot(S.v[b][j]);
      });
  }
  return sum;
}

template <int D>
void Darcy<D>::axpy(int y, double alpha, int x) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 2048),
                    [&](const auto& r) {
                      for (std::size_t q = r.begin(); q != r.end(); ++q)
                        fv_[y][f_coupled_[q]] += alpha * fv_[x][f_coupled_[q]];
                    });
  for (auto& S : solids_) {
    if (S.rigid) {
      S.bv[y] += alpha * S.bv[x];
      S.bw[y] += alpha * S.bw[x];
    } else {
      for (const Index j : S.coupled)
        S.v[y][j] += alpha * S.v[x][j];
    }
  }
}

template <int D>
void Darcy<D>::xpay(int y, double beta, int x) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 2048),
                    [&](const auto& r) {
                      for (std::size_t q = r.begin(); q != r.end(); ++q) {
                        const Index i = f_coupled_[q];
                        fv_[y][i] = beta == 0.0 ? fv_[x][i] : V(fv_[x][i] + beta * fv_[y][i]);
                      }
                    });
  for (auto& S : solids_) {
    if (S.rigid) {
      S.bv[y] = beta == 0.0 ? S.bv[x] : V(S.bv[x] + beta * S.bv[y]);
      S.bw[y] = beta == 0.0 ? S.bw[x] : R(S.bw[x] + beta * S.bw[y]);
    } else {
      for (const Index j : S.coupled)
        S.v[y][j] = beta == 0.0 ? S.v[x][j] : V(S.v[x][j] + beta * S.v[y][j]);
    }
  }
}

template <int D>
void Darcy<D>::precondition(int src, int dst) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 2048),
                    [&](const auto& r) {
                      for (std::size_t q = r.begin(); q != r.end(); ++q) {
                        const Index i = f_coupled_[q];
                        fv_[dst][i] = fv_[src][i] / fdiag_[i];
                      }
                    });
  for (auto& S : solids_) {
    if (S.rigid) {
      S.bv[dst] = S.bv[src].cwiseQuotient(S.bdiag);
      S.bw[dst] = S.bw[src].cwiseQuotient(S.wdiag);
    } else {
      for (const Index j : S.coupled)
        S.v[dst][j] = S.v[src][j] / S.diag[j];
    }
  }
  mask(dst);
}

template <int D>
void Darcy<D>::copy_prev() {
  std::copy(fluid_->velocity().begin(), fluid_->velocity().end(), fluid_v_prev_->begin());
  for (auto& S : solids_)
    std::copy(S.set->velocity().begin(), S.set->velocity().end(), S.v_prev->begin());
}

// v* = v - dt/2 d_n: the drift's share of the last drag comes off before the new solve.
template <int D>
void Darcy<D>::remove_drift_drag(double dt) {
  auto strip = [dt](std::vector<V>& v, std::vector<V>& d) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, v.size(), 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        v[i] -= 0.5 * dt * d[i];
        d[i] = V::Zero();
      }
    });
  };
  strip(fluid_->velocity(), *fluid_drag_);
  for (auto& S : solids_) {
    if (!S.rigid) {
      strip(S.set->velocity(), *S.drag);
      continue;
    }
    RigidBody<D>& b = S.set->rigid;
    b.V -= 0.5 * dt * S.body_drag;
    if constexpr (D == 2) {
      b.Omega -= 0.5 * dt * S.body_spin_drag;
    } else if (b.rotate) {
      b.L -= 0.5 * dt * S.body_spin_drag;
      b.Omega = LeapfrogKDK<D>::omega_from_L(b);
    }
    S.body_drag.setZero();
    S.body_spin_drag.setZero();
    auto& vs = S.set->velocity();
    const auto& xs = S.set->position();
    for (std::size_t j = 0; j < S.set->size(); ++j)
      vs[j] = b.V + LeapfrogKDK<D>::spin_cross(b.Omega, xs[j] - b.X);
  }
}

// Preconditioned conjugate gradients on (M + dt L_theta) x = b from x0 = v* (in slot X).
template <int D>
void Darcy<D>::solve_pcg(double dt) {
  apply(dt, X, Res);   // Res = A x0
  xpay(Res, -1.0, B);  // Res = b - A x0
  mask(Res);
  const double r0 = std::sqrt(dot(Res, Res));
  precondition(Res, Z);
  xpay(P, 0.0, Z);  // P = Z
  double rz = dot(Res, Z);
  int it = 0;
  double rn = r0;
  while (rn > tol_ * r0 && rn > 0.0) {
    if (it == max_iter_) {
      Index worst = f_coupled_.empty() ? 0 : f_coupled_[0];
      for (const Index i : f_coupled_)
        if (fv_[Res][i].norm() > fv_[Res][worst].norm()) worst = i;
      throw RunError(kKey, fluid_->id()[worst],
                     "implicit Darcy drag solve did not converge in " + std::to_string(max_iter_) +
                         " iterations (relative residual " + fmt(rn / r0) + "); raise " +
                         std::string(kPtr) + "/max_iterations or lower /time/dt_max");
    }
    apply(dt, P, Q);
    const double pq = dot(P, Q);
    if (!(pq > 0.0))
      throw RunError(kKey, -1,
                     "implicit Darcy drag solve broke down (p.Ap = " + fmt(pq) +
                         "): a velocity or a pair weight is not finite");
    const double alpha = rz / pq;
    axpy(X, alpha, P);
    axpy(Res, -alpha, Q);
    mask(Res);
    rn = std::sqrt(dot(Res, Res));
    precondition(Res, Z);
    const double rz_new = dot(Res, Z);
    xpay(P, rz_new / rz, Z);
    rz = rz_new;
    ++it;
  }
  iterations_ += it;
  max_iterations_seen_ = std::max<long long>(max_iterations_seen_, it);
}

// The exact solve where the one coupled solid is a rigid body (solid k). A fluid particle's row
// reads d_i x_i - sum_p w_p J_p q = b_i (w_p = dt theta_p c_p, J_p q = V + Omega x r_p the solid
// particle's velocity), so x_i = (b_i + sum_p w_p J_p q) / d_i exactly. Put into the body's rows,
// M q + sum_p w_p J_p^T (J_p q - x_f(p)) = B, this leaves the Schur complement
// (M + sum_p w_p J_p^T J_p - sum_i g_i g_i^T / d_i) q = B + sum_i g_i b_i / d_i with
// g_i = sum_{p of i} w_p J_p^T: symmetric positive definite, D + R unknowns (3 in 2D, 6 in 3D).
// Locked axes (and the spin where the body may not rotate) are rows of the identity that keep
// their present value, as PCG (whose mask() zeroes their updates) does.
template <int D>
void Darcy<D>::solve_rigid(double dt, std::size_t k) {
  constexpr int nr = R::RowsAtCompileTime;
  constexpr int nb = D + nr;
  using Jac = Eigen::Matrix<double, D, nb>;
  using Mat = Eigen::Matrix<double, nb, nb>;
  using Vecq = Eigen::Matrix<double, nb, 1>;
  Solid& S = solids_[k];
  const RigidBody<D>& body = S.set->rigid;
  const auto& xs = S.set->position();
  auto jacobian = [&](Index j) {
    const V r = xs[j] - body.X;
    Jac J;
    J.template leftCols<D>().setIdentity();
    if constexpr (D == 2) {
      J(0, 2) = -r.y();
      J(1, 2) = r.x();
    } else {
      J.template rightCols<3>() << 0, r.z(), -r.y(), -r.z(), 0, r.x(), r.y(), -r.x(), 0;
    }
    return J;
  };
  Mat A = Mat::Zero();
  A.template topLeftCorner<D, D>().diagonal().setConstant(body.mass);
  A.template bottomRightCorner<nr, nr>() = S.inertia;
  Vecq rhs;
  rhs << S.bv[B], S.bw[B];
  for (const Index t : S.body_pairs) {
    const Pair& pr = pairs_[t];
    const Jac J = jacobian(pr.j);
    A += dt * pr.theta * pr.c * J.transpose() * J;
  }
  // The fluid's share, [-g g^T / d | g b / d] summed in a fixed order (any thread count).
  using Term = Eigen::Matrix<double, nb, nb + 1>;
  const Term sum =
      deterministic_accumulate(f_coupled_.size(), Term(Term::Zero()), [&](std::size_t q) {
        const Index i = f_coupled_[q];
        Eigen::Matrix<double, nb, D> g = Eigen::Matrix<double, nb, D>::Zero();
        for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
          const Pair& pr = pairs_[p];
          g += dt * pr.theta * pr.c * jacobian(pr.j).transpose();
        }
        Term t;
        t.template leftCols<nb>() = -(g * g.transpose()) / fdiag_[i];
        t.col(nb) = g * fv_[B][i] / fdiag_[i];
        return t;
      });
  A += sum.template leftCols<nb>();
  rhs += sum.col(nb);
  // A locked component keeps the value it has: a body may be given a velocity along an axis it
  // may not accelerate on (a piston).
  for (int d = 0; d < nb; ++d) {
    const bool locked = d < D ? !S.free_axis[d] : !S.spin;
    if (!locked) continue;
    const double value = d < D ? S.bv[X][d] : S.bw[X][d - D];
    rhs -= A.col(d) * value;
    A.row(d).setZero();
    A.col(d).setZero();
    A(d, d) = 1.0;
    rhs[d] = value;
  }
  const Vecq q = A.ldlt().solve(rhs);
  if (!q.allFinite())
    throw RunError(kKey, -1,
                   "direct Darcy drag solve failed (a velocity or a pair weight is not finite)");
  S.bv[X] = q.template head<D>();
  S.bw[X] = q.template tail<nr>();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 2048),
                    [&](const auto& r) {
                      for (std::size_t q_ = r.begin(); q_ != r.end(); ++q_) {
                        const Index i = f_coupled_[q_];
                        V y = fv_[B][i];
                        for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
                          const Pair& pr = pairs_[p];
                          y += dt * pr.theta * pr.c * solid_velocity(S, pr.j, X);
                        }
                        fv_[X][i] = y / fdiag_[i];
                      }
                    });
}

template <int D>
void Darcy<D>::velocity_solve(Scene<D>&, double dt) {
  if (dt > 0.0) remove_drift_drag(dt);
  if (dt == 0.0 || pairs_.empty()) {
    copy_prev();
    return;
  }
  const std::size_t nf = fluid_->size();
  auto& vf = fluid_->velocity();
  const auto& mf = fluid_->mass();
  const auto& vf_prev = *fluid_v_prev_;
  for (auto& a : fv_)
    a.resize(nf, V::Zero());
  fdiag_.resize(nf);
  fz_.resize(nf);

  // Rates z = dt sum c / m at both ends of every pair, then the pair weights theta(z_F + z_P).
  for (const Index i : f_coupled_) {
    double csum = 0;
    for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p)
      csum += pairs_[p].c;
    fz_[i] = dt * csum / mf[i];
  }
  for (auto& S : solids_) {
    ParticleSet<D>& s = *S.set;
    const std::size_t ns = s.size();
    for (auto& a : S.v)
      a.resize(ns, V::Zero());
    for (int k = 0; k < kSlots; ++k) {
      S.bv[k].setZero();
      S.bw[k].setZero();
    }
    S.bdiag.setOnes();
    S.wdiag.setOnes();
    S.inertia.setIdentity();
    S.diag.resize(ns);
    S.z.resize(ns);
    const RigidBody<D>& b = s.rigid;
    // z_P: the rate at which the solid's end of a pair follows; a body that cannot translate
    // (fixed, or spinning only) is taken as immovable here (theta stays >= 1/2: still stable).
    bool movable = true;
    if (S.rigid) {
      movable = false;
      for (int d = 0; d < D; ++d)
        movable = movable || S.free_axis[d];
    }
    for (const Index j : S.coupled) {
      double csum = 0;
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t)
        csum += pairs_[S.pairs[t]].c;
      S.z[j] = !movable ? 0.0 : dt * (S.rigid ? S.c_total / b.mass : csum / s.mass()[j]);
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
        Pair& pr = pairs_[S.pairs[t]];
        const double z = fz_[pr.f] + S.z[j];
        pr.theta = theta(z);
        z_max_ = std::max(z_max_, z);
      }
    }
  }

  // Diagonal preconditioner and the right-hand side b = M v* - dt L_{1-theta} v_n; x0 = v*.
  const auto& xs_of = [&](const Solid& S) -> const std::vector<V>& { return S.set->position(); };
  for (const Index i : f_coupled_) {
    double d = mf[i];
    V rhs = mf[i] * vf[i];
    for (Index p = f_start_[i]; p < f_start_[i + 1]; ++p) {
      const Pair& pr = pairs_[p];
      d += dt * pr.theta * pr.c;
      rhs -= dt * (1 - pr.theta) * pr.c * (vf_prev[i] - (*solids_[pr.k].v_prev)[pr.j]);
    }
    fdiag_[i] = d;
    fv_[B][i] = rhs;
    fv_[X][i] = vf[i];
  }
  for (auto& S : solids_) {
    ParticleSet<D>& s = *S.set;
    const auto& vs = s.velocity();
    const auto& vp = *S.v_prev;
    if (!S.rigid) {
      for (const Index j : S.coupled) {
        double d = s.mass()[j];
        V rhs = s.mass()[j] * vs[j];
        for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
          const Pair& pr = pairs_[S.pairs[t]];
          d += dt * pr.theta * pr.c;
          rhs += dt * (1 - pr.theta) * pr.c * (vf_prev[pr.f] - vp[j]);
        }
        S.diag[j] = d;
        S.v[B][j] = rhs;
        S.v[X][j] = vs[j];
      }
      continue;
    }
    const RigidBody<D>& b = s.rigid;
    S.inertia = LeapfrogKDK<D>::world_inertia(b);
    V bd = V::Constant(b.mass);
    R wd = S.inertia.diagonal();
    V fb = V::Zero();
    R tb = R::Zero();
    const auto& xs = xs_of(S);
    for (const Index j : S.coupled) {  // sequential: a fixed order, the body is small
      const V r = xs[j] - b.X;
      for (Index t = S.start[j]; t < S.start[j + 1]; ++t) {
        const Pair& pr = pairs_[S.pairs[t]];
        const double w = dt * pr.theta * pr.c;
        bd += V::Constant(w);
        if constexpr (D == 2)
          wd[0] += w * r.squaredNorm();
        else
          for (int d = 0; d < 3; ++d)
            wd[d] += w * (r.squaredNorm() - r[d] * r[d]);
        const V f = dt * (1 - pr.theta) * pr.c * (vf_prev[pr.f] - vp[j]);
        fb += f;
        tb += torque<D>(r, f);
      }
    }
    S.bdiag = bd;
    S.wdiag = wd;
    S.bv[X] = b.V;
    S.bw[X] = b.Omega;
    if (!S.spin) S.bw[X].setZero();
    S.bv[B] = b.mass * b.V + fb;
    S.bw[B] = S.inertia * S.bw[X] + tb;
  }

  // The direct solve where one rigid body is the only coupled solid; PCG otherwise (free
  // grains, or several bodies coupled through the fluid they share).
  std::size_t coupled = 0, body = 0;
  bool rigid_only = true;
  for (std::size_t k = 0; k < solids_.size(); ++k)
    if (!solids_[k].coupled.empty()) {
      ++coupled;
      body = k;
      rigid_only = rigid_only && solids_[k].rigid;
    }
  if (direct_ && coupled == 1 && rigid_only) {
    solve_rigid(dt, body);
    ++direct_solves_;
  } else {
    solve_pcg(dt);
  }
  ++solves_;

  // Momentum: the true residual's sum over the translational rows is the momentum the
  // truncated solve lost; give it back to the coupled fluid (a uniform shift of size ~tolerance,
  // divided by the rows' response to it), so the discrete momentum balance holds to round-off.
  apply(dt, X, Q);
  xpay(Q, -1.0, B);  // Q = b - A x
  mask(Q);
  V lost = deterministic_accumulate(f_coupled_.size(), V(V::Zero()),
                                    [&](std::size_t q) { return fv_[Q][f_coupled_[q]]; });
  V response = V::Constant(
      deterministic_sum(f_coupled_.size(), [&](std::size_t q) { return mf[f_coupled_[q]]; }));
  for (auto& S : solids_) {
    if (S.coupled.empty()) continue;  // not in the solve (its slots hold no residual)
    if (S.rigid) {
      lost += S.bv[Q];
      for (int d = 0; d < D; ++d)
        if (!S.free_axis[d])
          for (const Index t : S.body_pairs)
            response[d] += dt * pairs_[t].theta * pairs_[t].c;
    } else {
      lost += deterministic_accumulate(S.coupled.size(), V(V::Zero()),
                                       [&](std::size_t q) { return S.v[Q][S.coupled[q]]; });
    }
  }
  const V shift = lost.cwiseQuotient(response);

  // Write back: fluid and free solids; rigid bodies' V, Omega and their particles' velocities.
  std::atomic<bool> bad{false};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f_coupled_.size(), 2048),
                    [&](const auto& r) {
                      for (std::size_t q = r.begin(); q != r.end(); ++q) {
                        const Index i = f_coupled_[q];
                        const V v_new = fv_[X][i] + shift;
                        (*fluid_drag_)[i] = (v_new - vf[i]) / dt;
                        vf[i] = v_new;
                        if (!vf[i].allFinite()) bad = true;
                      }
                    });
  for (auto& S : solids_) {
    ParticleSet<D>& s = *S.set;
    auto& vs = s.velocity();
    if (!S.rigid) {
      for (const Index j : S.coupled) {
        (*S.drag)[j] = (S.v[X][j] - vs[j]) / dt;
        vs[j] = S.v[X][j];
        if (!vs[j].allFinite()) bad = true;
      }
      continue;
    }
    if (S.coupled.empty()) continue;
    RigidBody<D>& b = s.rigid;
    // The drag's share of the body's acceleration: in A (and Alpha, or T) for the drift, in F
    // for the trajectory.
    S.body_drag = (S.bv[X] - b.V) / dt;
    b.F += b.mass * S.body_drag;
    b.A += S.body_drag;
    b.V = S.bv[X];
    if (S.spin) {
      if constexpr (D == 2) {
        S.body_spin_drag = (S.bw[X] - b.Omega) / dt;
        b.Alpha += S.body_spin_drag;
        b.Omega = S.bw[X];
      } else {
        const R L_new = S.inertia * S.bw[X];
        S.body_spin_drag = (L_new - b.L) / dt;
        b.T += S.body_spin_drag;
        b.L = L_new;
        b.Omega = S.bw[X];
      }
    }
    const auto& xs = s.position();
    for (std::size_t j = 0; j < s.size(); ++j)
      vs[j] = b.V + LeapfrogKDK<D>::spin_cross(b.Omega, xs[j] - b.X);
    if (!b.V.allFinite()) bad = true;
  }
  if (bad) {
    Index worst = 0;
    for (const Index i : f_coupled_)
      if (!vf[i].allFinite()) {
        worst = i;
        break;
      }
    throw RunError(kKey, fluid_->id()[worst],
                   "implicit Darcy drag gave a non-finite velocity; check the permeability and "
                   "the coupled sets' masses");
  }
  copy_prev();
}

template <int D>
Json Darcy<D>::info() const {
  Json out = {{"law", ergun_ ? "ergun" : "darcy"},
              {"permeability_m_per_s", K_},
              {"eta", eta_},
              {"beta_per_s", beta_},
              {"scheme", implicit_ ? "implicit" : "explicit"},
              {"buoyancy", buoyancy_},
              {"displacement", displacement_},
              {"max_pair_rate_dt", z_max_},
              {"max_pairs", pairs_max_},
              {"solves", solves_},
              {"direct_solves", direct_solves_},
              {"mean_iterations",
               solves_ ? static_cast<double>(iterations_) / static_cast<double>(solves_) : 0.0},
              {"max_iterations", max_iterations_seen_}};
  if (ergun_) {
    out["ergun_a_Pa_s_per_m2"] = ergun_a_;
    out["ergun_b_Pa_s2_per_m3"] = ergun_b_;
  }
  return out;
}

template <int D>
Json Darcy<D>::save_state() const {
  Json bodies = Json::object();
  for (const auto& S : solids_)
    if (S.rigid) {
      Json a = Json::array(), w = Json::array();
      for (int d = 0; d < D; ++d)
        a.push_back(S.body_drag[d]);
      for (int d = 0; d < S.body_spin_drag.size(); ++d)
        w.push_back(S.body_spin_drag[d]);
      bodies[S.set->name()] = {{"drag", a}, {"spin_drag", w}};
    }
  return {{"bodies", bodies},
          {"solves", solves_},
          {"iterations", iterations_},
          {"max_iterations", max_iterations_seen_},
          {"z_max", z_max_},
          {"pairs_max", pairs_max_},
          {"direct_solves", direct_solves_}};
}

template <int D>
void Darcy<D>::load_state(const Json& s) {
  for (auto& S : solids_)
    if (S.rigid && s.at("bodies").contains(S.set->name())) {
      const Json& b = s["bodies"][S.set->name()];
      for (int d = 0; d < D; ++d)
        S.body_drag[d] = b.at("drag").at(d).get<double>();
      for (int d = 0; d < S.body_spin_drag.size(); ++d)
        S.body_spin_drag[d] = b.at("spin_drag").at(d).get<double>();
    }
  solves_ = s.at("solves").get<long long>();
  iterations_ = s.at("iterations").get<long long>();
  max_iterations_seen_ = s.at("max_iterations").get<long long>();
  z_max_ = s.at("z_max").get<double>();
  pairs_max_ = s.at("pairs_max").get<long long>();
  direct_solves_ = s.value("direct_solves", 0LL);  // absent in checkpoints from before the key
}

template class Darcy<2>;
template class Darcy<3>;

}  // namespace upm::coupling
