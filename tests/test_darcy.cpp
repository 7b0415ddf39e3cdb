// coupling/darcy: the implicit drag against closed forms (two-particle relaxation, seepage
// through a fixed porous block), the explicit option's failure, still water in a porous block,
// momentum conservation, and a low-permeability clump floating at its Archimedes draft.
#include <gtest/gtest.h>

#include <functional>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include "engine/kernels.hpp"
#include "engine/simulation.hpp"
#include "modules/coupling/darcy.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

using schema::Json;
constexpr double g = 9.81;

// A constant acceleration on the fluid: stands for the pressure gradient of a head gradient
// (a seepage channel: -grad p / rho = g i along x, hydrostatic along y). Test only.
template <int D>
class BodyForce final : public Module<D> {
 public:
  static Json parameters(int dim) {
    return schema::object("test-only body force on the fluid",
                          {{"acceleration", schema::vector(dim, {.doc = "a", .unit = "m/s^2"})}});
  }
  BodyForce(const Json& p, const Json&) {
    for (int d = 0; d < D; ++d)
      a_[d] = p["acceleration"][d].get<double>();
  }
  std::string key() const override { return "test/body_force"; }
  void setup(Scene<D>& sc) override {
    fluid_ = sc.find("fluid");
    acc_ = &fluid_->template add<Vec<D>>("body_force", false);
    fluid_->acceleration_sources.push_back(acc_);
  }
  void compute(Scene<D>&) override { std::fill(acc_->begin(), acc_->end(), a_); }
  std::vector<std::string> writes() const override { return {"fluid/body_force"}; }

 private:
  Vec<D> a_ = Vec<D>::Zero();
  ParticleSet<D>* fluid_ = nullptr;
  std::vector<Vec<D>>* acc_ = nullptr;
};

const Registry& registry() {
  static const Registry r = [] {
    Registry reg = registry_with_test_modules();
    reg.push_back(make_module_info<BodyForce>("test/body_force", "test-only body force"));
    return reg;
  }();
  return r;
}

Json base_scene(double dx, Json domain_min, Json domain_max, double end, double dt_max) {
  return {{"dimension", 2},
          {"spacing", dx},
          {"h_over_dx", 1.3},
          {"gravity", {0.0, -g}},
          {"domain", {{"min", domain_min}, {"max", domain_max}}},
          {"time", {{"end", end}, {"dt_max", dt_max}}},
          {"output", {{"interval", end}}},
          {"sets", Json::object()},
          {"modules", Json::object()}};
}

TEST(DarcyTheta, LimitsAndExactness) {
  using Dc = coupling::Darcy<2>;
  EXPECT_NEAR(Dc::theta(1e-8), 0.5, 1e-9);
  EXPECT_NEAR(Dc::theta(1e-3 * (1 - 1e-12)), Dc::theta(1e-3 * (1 + 1e-12)), 1e-12);
  EXPECT_NEAR(Dc::theta(1e4), 1.0 - 1e-4, 1e-12);
  // The theta-update of one pair, R(z) = (1 - (1 - theta) z) / (1 + theta z), is e^-z.
  for (double z : {1e-4, 0.01, 0.1, 1.0, 10.0, 100.0}) {
    const double t = Dc::theta(z);
    EXPECT_NEAR((1 - (1 - t) * z) / (1 + t * z), std::exp(-z), 1e-14) << z;
    EXPECT_GE(t, 0.5);
    EXPECT_LT(t, 1.0);
  }
}

// One fluid and one solid particle at the same point, relative velocity v0: the relative
// velocity relaxes as v0 exp(-lambda t), lambda = beta V_P W(0) (1 + m_F / m_P), the centre of
// mass falls freely.
struct Relaxation {
  double worst_rel = 0, worst_momentum = 0;
  std::string error;
};

Relaxation relax(double beta_dt, const std::string& scheme) {
  const double dx = 0.01, dt = 1e-4, v0 = 1e-3, rho_s = 2100;
  const double K = g * dt / beta_dt;
  Json doc = base_scene(dx, {-1.0, -1.0}, {1.0, 1.0}, 1.0, dt);
  doc["kernel"] = "cubic_spline";  // lambda below takes its W(0)
  doc["sets"]["fluid"] = {{"density", 1000.0},
                          {"points", {{{"position", {0.0, 0.0}}, {"velocity", {v0, 0.0}}}}}};
  doc["sets"]["grains"] = {{"density", rho_s}, {"points", {{{"position", {0.0, 0.0}}}}}};
  doc["modules"]["coupling"]["darcy"] = {{"permeability", K}, {"scheme", scheme}};
  const double beta = g / K;
  const double mf = 1000 * dx * dx, mp = rho_s * dx * dx;
  const double lambda = beta * dx * dx * CubicSpline<2>(1.3 * dx).W(0) * (1 + mf / mp);
  doc["time"]["end"] = std::max(8.0 / lambda, 40 * dt) + 0.5 * dt;
  doc["output"]["interval"] = doc["time"]["end"];
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  Relaxation out;
  sim.after_step = [&](const Scene<2>& sc) {
    const auto& f = *sc.find("fluid");
    const auto& p = *sc.find("grains");
    const Vec<2> rel = f.velocity()[0] - p.velocity()[0];
    const double exact = v0 * std::exp(-lambda * sc.time);
    out.worst_rel = std::max(out.worst_rel, (rel - Vec<2>(exact, 0)).norm() / v0);
    const Vec<2> mom = mf * f.velocity()[0] + mp * p.velocity()[0];
    const Vec<2> expect = Vec<2>(mf * v0, -(mf + mp) * g * sc.time);
    out.worst_momentum = std::max(out.worst_momentum, (mom - expect).norm() / (mf * v0));
  };
  try {
    sim.run();
  } catch (const RunError& e) {
    out.error = e.what();
  }
  return out;
}

TEST(DarcyRelaxation, ImplicitMatchesTheExponentialAtAnyBetaDt) {
  for (double bdt : {0.1, 10.0, 100.0}) {
    const Relaxation r = relax(bdt, "implicit");
    std::printf("implicit beta dt %g: max |v_rel - exact| / v0 = %.3g, momentum error %.3g\n", bdt,
                r.worst_rel, r.worst_momentum);
    EXPECT_TRUE(r.error.empty()) << r.error;
    // The particles drift apart by at most v0 / lambda (< 3e-6 m = 2e-4 h), which changes W by
    // 1.5 q^2 < 1e-7 of itself: the bound on the comparison.
    EXPECT_LT(r.worst_rel, 1e-6) << "beta dt = " << bdt;
    // Momentum (less the free fall) to round-off, relative to the initial momentum.
    EXPECT_LT(r.worst_momentum, 1e-9) << "beta dt = " << bdt;
  }
}

TEST(DarcyRelaxation, ExplicitIsFirstOrderAndStoppedWhereUnstable) {
  const Relaxation ok = relax(0.1, "explicit");
  std::printf("explicit beta dt 0.1: max |v_rel - exact| / v0 = %.3g\n", ok.worst_rel);
  EXPECT_TRUE(ok.error.empty()) << ok.error;
  EXPECT_LT(ok.worst_rel, 0.05);  // first order: a few per cent at lambda dt = 0.04
  EXPECT_GT(ok.worst_rel, 1e-4);  // and visibly not exact
  const Relaxation bad = relax(10.0, "explicit");
  EXPECT_NE(bad.error.find("explicit Darcy drag unstable"), std::string::npos) << bad.error;
  EXPECT_NE(bad.error.find("implicit"), std::string::npos) << bad.error;
}

// Ergun's law (law = "ergun"): the drag parameters for a case whose steady state has rate x dt =
// z (dt = 1e-4 s) and the quadratic term equal to the linear one there (b v = a at v = 0.1 m/s),
// by choosing D and the viscosity (n = 0.4): a = rho z / (2 dt Lambda), b = a / v.
struct ErgunCase {
  double a, b, d, nu;
  Json darcy() const {
    return {{"law", "ergun"}, {"grain_diameter", d}, {"porosity", 0.4}, {"fluid_viscosity", nu}};
  }
};

ErgunCase ergun_case(double a, double v) {
  const double n = 0.4, rho = 1000;
  ErgunCase c{a, a / v, 0, 0};
  c.d = 1.75 * rho * (1 - n) / (n * n * n * c.b);
  c.nu = a * n * n * n * c.d * c.d / (150.0 * (1 - n) * (1 - n)) / rho;
  return c;
}

// The engine's a and b are Ergun's from D, n and nu.
TEST(DarcyErgun, CoefficientsFromGrainSizeAndPorosity) {
  Json doc = base_scene(0.01, {-1.0, -1.0}, {1.0, 1.0}, 1e-4, 1e-4);
  doc["sets"]["fluid"] = {{"density", 1000.0}, {"points", {{{"position", {0.0, 0.0}}}}}};
  doc["sets"]["grains"] = {{"density", 2500.0}, {"points", {{{"position", {0.0, 0.0}}}}}};
  doc["modules"]["coupling"]["darcy"] = {
      {"law", "ergun"}, {"grain_diameter", 0.01}, {"porosity", 0.4}};
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  const Json info = sim.run().summary["modules"]["coupling/darcy"];
  const double mu = 1e-3, n = 0.4, d = 0.01;
  EXPECT_NEAR(info["ergun_a_Pa_s_per_m2"].get<double>(),
              150 * mu * (1 - n) * (1 - n) / (n * n * n * d * d), 1e-9 * 8437.5);
  EXPECT_NEAR(info["ergun_b_Pa_s2_per_m3"].get<double>(), 1.75 * 1000 * (1 - n) / (n * n * n * d),
              1e-6);
  EXPECT_EQ(info["law"], "ergun");
  // The law's keys: a permeability with ergun, or a diameter with darcy, is refused.
  doc["modules"]["coupling"]["darcy"]["permeability"] = 0.01;
  EXPECT_THROW(build_scene<2>(resolve_config(doc, reg), reg), ConfigError);
  doc["modules"]["coupling"]["darcy"] = {{"permeability", 0.01}, {"porosity", 0.4}};
  EXPECT_THROW(build_scene<2>(resolve_config(doc, reg), reg), ConfigError);
  doc["modules"]["coupling"]["darcy"]["buoyancy"] = true;  // there it sets the grains' share
  doc["modules"]["sph"]["wcsph"] = Json::object();         // (the buoyancy's pressure)
  EXPECT_NO_THROW(build_scene<2>(resolve_config(doc, reg), reg));
  erase_key(doc["modules"], "sph");
  doc["modules"]["coupling"]["darcy"] = {{"law", "ergun"}, {"porosity", 0.4}};
  EXPECT_THROW(build_scene<2>(resolve_config(doc, reg), reg), ConfigError);
}

// A pair without gravity (Ergun's rate does not need it), the fluid particle pushed by a body
// force A: the relative velocity reaches Ergun's terminal speed, (a + b v) Lambda v = A with
// Lambda = V_P W(0) (1 + m_F / m_P) / rho_F, at rate x dt = 0.1, 10 and 1000; momentum to
// round-off.
TEST(DarcyErgun, PairReachesTheForchheimerTerminalSpeedAtAnyRate) {
  const double dx = 0.01, dt = 1e-4, rho_s = 2500, v = 1e-4;
  const double mf = 1000 * dx * dx, mp = rho_s * dx * dx;
  const double lambda_geo =
      dx * dx * WendlandC2<2>(1.3 * dx).W(0) * (1 + mf / mp) / 1000.0;  // Lambda
  for (double z : {0.1, 10.0, 1000.0}) {
    // b v = a at v: rate (a + b v) Lambda = 2 a Lambda = z / dt.
    const ErgunCase c = ergun_case(z / (2 * dt * lambda_geo), v);
    const double A = 2 * c.a * lambda_geo * v;  // the driving acceleration at that speed
    Json doc = base_scene(dx, {-1.0, -1.0}, {1.0, 1.0}, 1e-4, dt);
    doc["gravity"] = {0.0, 0.0};
    doc["sets"]["fluid"] = {{"density", 1000.0}, {"points", {{{"position", {0.0, 0.0}}}}}};
    doc["sets"]["grains"] = {{"density", rho_s}, {"points", {{{"position", {0.0, 0.0}}}}}};
    doc["modules"]["coupling"]["darcy"] = c.darcy();
    doc["modules"]["test"]["body_force"] = {{"acceleration", {A, 0.0}}};
    const double end = std::max(20.0 * dt / std::min(z, 1.0), 60 * dt);
    doc["time"]["end"] = end;
    doc["output"]["interval"] = end;
    const Registry& reg = registry();
    Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
    double worst_momentum = 0;
    sim.after_step = [&](const Scene<2>& sc) {
      const Vec<2> mom =
          mf * sc.find("fluid")->velocity()[0] + mp * sc.find("grains")->velocity()[0];
      const Vec<2> expect(mf * A * sc.time, 0.0);
      worst_momentum = std::max(worst_momentum, (mom - expect).norm() / (mf * A * end));
    };
    sim.run();
    const Vec<2> rel =
        sim.scene().find("fluid")->velocity()[0] - sim.scene().find("grains")->velocity()[0];
    std::printf("ergun pair, rate dt %g: |v_rel| %.9g (Ergun %.9g), momentum error %.3g\n", z,
                rel.norm(), v, worst_momentum);
    // The transient has decayed to e^-20; the particles drift v t < 1e-6 m apart (q < 1e-4, W
    // changes by 1e-8 of itself).
    EXPECT_NEAR(rel.norm(), v, 1e-6 * v) << "rate dt " << z;
    EXPECT_NEAR(rel.y(), 0.0, 1e-12 * v);
    EXPECT_LT(worst_momentum, 1e-9) << "rate dt " << z;
  }
}

// Seepage: fluid particles inside a fixed porous block (a rigid set that may not move), driven by
// a head gradient i along x (the body force g i; gravity balanced, as by the hydrostatic pressure).
// Darcy's law in the pair form: v = K i / (eta S_F), S_F = sum_P V_P W_FP.
struct Seepage {
  double worst = 0;  // max relative deviation from K i / (eta S) over the interior particles
  double vx_mean = 0, s_mean = 0, s_min = INFINITY, s_max = 0;
  std::string error;
};

// The seepage run with the drag parameters `darcy` and head gradient i; each interior fluid
// particle's velocity against expected(S_F). box_spacing > 0: the block's own, coarser lattice.
Seepage seep_with(const Json& darcy, double i, double dt,
                  const std::function<double(double)>& expected, double box_spacing = 0,
                  bool sph = false, double gravity = g) {
  const double dx = 0.01, dt_ref = 1e-4;
  Json doc = base_scene(dx, {-0.1, -0.1}, {0.5, 0.5}, 300 * dt_ref, dt);
  doc["kernel"] = "cubic_spline";  // its lattice sum S_F at h/dx = 1.3 is 1 within 1 % (below)
  doc["sets"]["box"] = {{"density", 2100.0},
                        {"blocks", {{{"min", {0.0, 0.0}}, {"max", {0.4, 0.4}}}}},
                        {"rigid", {{"translation", "none"}, {"rotation", false}}}};
  // On the coarser lattice the fluid block is shifted half its pitch, so that its particles sit
  // both on the block's sites and halfway between them (where a kernel shorter than the block's
  // pitch would read S_F 0.82 to 1.18).
  const double shift = box_spacing > 0 ? 0.5 * dx : 0.0;
  if (box_spacing > 0) doc["sets"]["box"]["spacing"] = box_spacing;
  doc["sets"]["fluid"] = {
      {"density", 1000.0},
      {"blocks", {{{"min", {0.1 + shift, 0.1 + shift}}, {"max", {0.2 + shift, 0.3 + shift}}}}}};
  doc["modules"]["coupling"]["darcy"] = darcy;
  doc["gravity"] = {0.0, -gravity};
  doc["modules"]["test"]["body_force"] = {{"acceleration", {g * i, gravity}}};
  if (sph) doc["modules"]["sph"]["wcsph"] = Json::object();  // the water's pressure (0 here)
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  Seepage out;
  try {
    sim.run();
  } catch (const RunError& e) {
    out.error = e.what();
    return out;
  }
  const auto& f = *sim.scene().find("fluid");
  const auto& S = f.get<double>("solid_fraction");
  int n = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const Vec<2> v = f.velocity()[k];
    const double expect = expected(S[k]);
    out.worst = std::max(out.worst, (v - Vec<2>(expect, 0)).norm() / expect);
    out.vx_mean += v.x();
    out.s_mean += S[k];
    out.s_min = std::min(out.s_min, S[k]);
    out.s_max = std::max(out.s_max, S[k]);
    ++n;
  }
  out.vx_mean /= n;
  out.s_mean /= n;
  return out;
}

Seepage seep(double beta_dt, double dt, const std::string& scheme, double eta = 1.0) {
  const double i = 0.5, dt_ref = 1e-4;
  const double K = g * eta * dt_ref / beta_dt;
  return seep_with({{"permeability", K}, {"eta", eta}, {"scheme", scheme}}, i, dt,
                   [&](double S) { return K * i / (eta * S); });
}

// Seepage through the fixed block under Ergun's law: each particle at the Forchheimer speed of its
// S_F, b S v^2 + a S v = rho g i, at rate x dt = 0.1, 10 and 1000 (the quadratic term as large as
// the linear one there).
TEST(DarcySeepage, SteadyVelocityIsForchheimersAtAnyRate) {
  const double dt = 1e-4, v = 0.1, rho = 1000;
  for (double z : {0.1, 10.0, 1000.0}) {
    const ErgunCase c = ergun_case(rho * z / (2 * dt), v);  // rate 2 a / rho = z / dt at S = 1
    const double i = 2 * c.a * v / (rho * g);
    const Seepage a = seep_with(c.darcy(), i, dt, [&](double S) {
      return (-c.a * S + std::sqrt(c.a * c.a * S * S + 4 * c.b * S * rho * g * i)) / (2 * c.b * S);
    });
    ASSERT_TRUE(a.error.empty()) << a.error;
    std::printf("ergun seepage rate dt %g: max deviation from Forchheimer %.3g, mean v %.4g\n", z,
                a.worst, a.vx_mean);
    EXPECT_LT(a.worst, 1e-3) << "rate dt " << z;
  }
}

TEST(DarcySeepage, SteadyVelocityIsDarcysLawAtAnyBetaDt) {
  for (double bdt : {0.1, 10.0, 100.0}) {
    const Seepage a = seep(bdt, 1e-4, "implicit");
    ASSERT_TRUE(a.error.empty()) << a.error;
    std::printf("seepage beta dt %g: max deviation from K i / (eta S) %.3g, mean S %.4f\n", bdt,
                a.worst, a.s_mean);
    EXPECT_LT(a.worst, 0.01) << "beta dt = " << bdt;  // the required 1 %
    EXPECT_NEAR(a.s_mean, 1.0, 0.01);  // inside a lattice of solids, S_F ~ 1: v ~ K i
    // Independent of dt: a quarter of the step gives the same steady velocity.
    const Seepage b = seep(bdt, 0.25e-4, "implicit");
    ASSERT_TRUE(b.error.empty()) << b.error;
    EXPECT_NEAR(b.vx_mean, a.vx_mean, 1e-3 * a.vx_mean) << "beta dt = " << bdt;
  }
  const Seepage e2 = seep(10.0, 1e-4, "implicit", 2.0);  // eta halves the velocity at equal beta
  EXPECT_LT(e2.worst, 0.01);
}

TEST(DarcySeepage, ExplicitDivergesAtBetaDt10AndIsStopped) {
  const Seepage ok = seep(0.1, 1e-4, "explicit");
  ASSERT_TRUE(ok.error.empty()) << ok.error;
  EXPECT_LT(ok.worst, 0.01);
  const Seepage bad = seep(10.0, 1e-4, "explicit");
  EXPECT_NE(bad.error.find("explicit Darcy drag unstable"), std::string::npos) << bad.error;
}

// The hydrostatic tank with a fixed porous block in it: the block adds no flow of its own (the
// drag can only damp); compared with the same tank without it.
double still_water_peak_speed(bool block) {
  Json doc = load_shipped("hydrostatic.json");
  doc["time"]["end"] = 0.5;
  doc["output"]["interval"] = 0.5;
  if (block) {
    doc["sets"]["box"] = {{"density", 2100.0},
                          {"blocks", {{{"min", {0.15, 0.05}}, {"max", {0.35, 0.2}}}}},
                          {"rigid", {{"translation", "none"}, {"rotation", false}}}};
    doc["modules"]["coupling"]["darcy"] = {{"permeability", 1e-3}};
  }
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  double peak = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < 0.1) return;  // the start-up transient of the tank itself
    for (const auto& v : sc.find("fluid")->velocity())
      peak = std::max(peak, v.norm());
  };
  sim.run();
  return peak;
}

TEST(DarcyStillWater, FixedPorousBlockMakesNoSpuriousFlow) {
  const double without = still_water_peak_speed(false);
  const double with = still_water_peak_speed(true);
  std::printf("still water peak speed after 0.1 s: %.3g m/s without the block, %.3g with\n",
              without, with);
  // The tank's own settling noise (a few per cent of sqrt(g H) at the surface) is the scale.
  EXPECT_LT(with, 1.2 * without);
}

// Buoyancy with the ergun law: fixed porous blocks (bulk density 1500 kg/m^3, porosity 0.4), the
// water's particles sharing their space. The pressure pushes on the grains' own volume, (1 - n) of
// the block's, so a block under still water weighs -M g + (1 - n) V rho_F g, 0.6 of its weight with
// these numbers (0.33 with the bulk volume; 0.66 measured with the pair form's reaction on the
// water, which then seeps down through the block): in mid-water and resting on the floor (where
// the kernel reaches into the wall and an SPH pressure-gradient sum over the fluid alone pushed it
// into the floor). A dry block beside the wall, above the water, gets none.
// A block on a lattice twice the water's pitch (/sets/box/spacing): the drag's kernel takes
// h / dx of the coarser lattice, so the fluid inside sees the block's solid fraction as evenly as
// on a shared lattice (with the water's h = 1.3 dx, less than the block's pitch, S_F would swing
// between its particles), and every particle still seeps at Darcy's speed for its S_F.
TEST(DarcyCoarseGrains, KernelSpansTheCoarserLatticeAndSeepageIsDarcys) {
  const double i = 0.5, K = g * 1e-4 / 10.0;  // beta dt = 10
  const Seepage a = seep_with(
      {{"permeability", K}}, i, 1e-4, [&](double S) { return K * i / S; }, 0.02);
  ASSERT_TRUE(a.error.empty()) << a.error;
  std::printf(
      "seepage through a block at twice the water's pitch: max deviation %.3g, S_F %.4f "
      "(%.4f - %.4f)\n",
      a.worst, a.s_mean, a.s_min, a.s_max);
  EXPECT_LT(a.worst, 0.01);          // Darcy's law per particle, 1 % as on the shared lattice
  EXPECT_NEAR(a.s_mean, 1.0, 0.01);  // the lattice sum of the coarser lattice
  EXPECT_LT(a.s_max - a.s_min, 0.02);
}

// A porous block of bulk density 1500 kg/m^3 held in place (a rigid body locked on every axis).
Json fixed_block(double x0, double y0, double x1, double y1) {
  return Json{{"density", 1500.0},
              {"blocks", {{{"min", {x0, y0}}, {"max", {x1, y1}}}}},
              {"rigid", {{"translation", "none"}, {"rotation", false}}}};
}

TEST(DarcyBuoyancy, ErgunPushesOnTheGrainsOwnVolume) {
  Json doc = load_shipped("hydrostatic.json");
  doc["time"]["end"] = 0.4;
  doc["output"]["interval"] = 0.4;
  doc["modules"]["sph"]["wcsph"]["still_water_level"] = 0.3;
  doc["sets"]["box"] = fixed_block(0.15, 0.05, 0.35, 0.2);  // mid-water
  doc["sets"]["slide"] = fixed_block(0.38, 0.0, 0.5, 0.1);  // on the floor, against the right wall
  doc["sets"]["grains"] = fixed_block(0.0, 0.4, 0.1, 0.5);  // dry, against the left wall
  doc["modules"]["coupling"]["darcy"] = {
      {"law", "ergun"}, {"grain_diameter", 0.01}, {"porosity", 0.4}, {"buoyancy", true}};
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  std::map<std::string, double> force, weight;
  int samples = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < 0.2) return;  // the tank's start-up
    for (const char* set : {"box", "slide", "grains"}) {
      const auto& b = sc.find(set)->rigid;
      force[set] += b.F.y();
      weight[set] = b.mass * g;
    }
    ++samples;
  };
  sim.run();
  for (const char* set : {"box", "slide", "grains"}) {
    const double f = force[set] / samples, w = weight[set];
    const double expected = std::string(set) == "grains" ? -w : -w + 0.6 * (w / 1500.0) * 1000.0;
    std::printf("porous block '%s': vertical force %.3f N/m, expected %.3f (weight %.3f)\n", set, f,
                expected, w);
    EXPECT_NEAR(f, expected, 0.01 * std::abs(expected)) << set;  // the kernel sums: 1 %
  }
}

// Total momentum and mass of every set.
template <int D>
std::pair<Vec<D>, double> total_momentum(const Scene<D>& sc) {
  Vec<D> p = Vec<D>::Zero();
  double m = 0;
  for (const auto& s : sc.sets)
    for (std::size_t i = 0; i < s->size(); ++i) {
      p += s->mass()[i] * s->velocity()[i];
      m += s->mass()[i];
    }
  return {p, m};
}

// A free coupled run (no walls): SPH water, loose grains and a spinning rigid box moving
// through it. Total momentum less the gravity impulse is conserved to round-off. Also with the
// box still out of the water (no pairs of its own while the grains have theirs).
// grain_spacing > 0: the grains on their own, coarser lattice (the drag in its own grid).
Json coupled_scene(bool box_in_water, double grain_spacing) {
  Json doc = base_scene(0.01, {-0.5, -0.5}, {0.7, 0.5}, 0.02, 1e-3);
  doc["sets"]["fluid"] = {{"density", 1000.0},
                          {"blocks", {{{"min", {0.0, 0.0}}, {"max", {0.2, 0.2}}}}}};
  doc["sets"]["grains"] = {
      {"density", 2100.0},
      {"blocks", {{{"min", {-0.03, 0.03}}, {"max", {0.05, 0.09}}, {"velocity", {1.0, 0.0}}}}}};
  if (grain_spacing > 0) doc["sets"]["grains"]["spacing"] = grain_spacing;
  const double x0 = box_in_water ? 0.12 : 0.35;
  doc["sets"]["box"] = {
      {"density", 816.0},
      {"blocks", {{{"min", {x0, 0.1}}, {"max", {x0 + 0.12, 0.16}}, {"velocity", {-1.0, 0.5}}}}},
      {"rigid", {{"translation", "free"}, {"rotation", true}}}};
  doc["modules"]["sph"]["wcsph"] = Json::object();
  doc["modules"]["coupling"]["darcy"] = {{"permeability", 1e-4}};
  return doc;
}

double momentum_error(bool box_in_water, Json* info_out, double grain_spacing = 0) {
  const Json doc = coupled_scene(box_in_water, grain_spacing);
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  const auto [p0, mass] = total_momentum(sim.scene());
  double worst = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    const Vec<2> expect = p0 + mass * sc.time * sc.gravity;
    worst = std::max(worst, (total_momentum(sc).first - expect).norm() / p0.norm());
  };
  const RunReport rep = sim.run();
  if (info_out) *info_out = rep.summary["modules"]["coupling/darcy"];
  return worst;
}

TEST(DarcyMomentum, FreeCoupledRunConservesMomentum) {
  Json info;
  const double worst = momentum_error(true, &info);
  std::printf(
      "momentum error %.3g of |p0|; max pair rate dt %.3g; CG iterations mean %.3g max %s\n", worst,
      info["max_pair_rate_dt"].get<double>(), info["mean_iterations"].get<double>(),
      info["max_iterations"].dump().c_str());
  EXPECT_GT(info["max_pair_rate_dt"].get<double>(), 2.0);  // beyond the explicit limit
  EXPECT_LT(worst, 1e-10);
  EXPECT_LT(momentum_error(false, nullptr), 1e-10);       // a rigid body outside the water
  EXPECT_LT(momentum_error(true, nullptr, 0.02), 1e-10);  // grains twice the water's pitch
}

// The exact rigid-body solve against conjugate gradients: a box moving through water, the
// permeability set for the largest pair rate x dt near 0.1, 10 and 1000; in 2D free and spinning,
// and as a piston (vertical only, not spinning, with a sideways velocity it keeps); in 3D free and
// spinning. The direct solve takes no iterations, conserves momentum to round-off and gives the
// velocities PCG converges to (its tolerance 1e-13 here: within 1e-8 of the speeds).
struct BoxRun {
  std::vector<double> fluid_v, box;  // fluid velocities by id; the box's V and Omega
  double momentum_error = 0, rate_dt = 0, iterations = 0;
  long long direct = 0;
};

template <int D>
BoxRun box_through_water(double K, const std::string& solver, const std::string& translation,
                         bool rotation) {
  const double dx = D == 2 ? 0.01 : 0.02;
  auto vec = [](std::initializer_list<double> two, double z) {
    Json a = Json::array();
    for (double c : two)
      a.push_back(c);
    if (D == 3) a.insert(a.begin() + 1, z);  // (x, y, z): the 2D pair's second value is z
    return a;
  };
  Json doc = base_scene(dx, vec({-0.5, -0.5}, -0.3), vec({0.7, 0.5}, 0.3), 0.02, 1e-3);
  doc["dimension"] = D;
  doc["gravity"] = vec({0.0, -g}, 0.0);
  doc["sets"]["fluid"] = {
      {"density", 1000.0},
      {"blocks", {{{"min", vec({0.0, 0.0}, 0.0)}, {"max", vec({0.2, 0.2}, 0.2)}}}}};
  doc["sets"]["box"] = {{"density", 816.0},
                        {"blocks",
                         {{{"min", vec({0.12, 0.1}, 0.06)},
                           {"max", vec({0.24, 0.16}, 0.12)},
                           {"velocity", vec({-1.0, 0.5}, 0.3)}}}},
                        {"rigid", {{"translation", translation}, {"rotation", rotation}}}};
  doc["modules"]["sph"]["wcsph"] = Json::object();
  doc["modules"]["coupling"]["darcy"] = {
      {"permeability", K}, {"solver", solver}, {"tolerance", 1e-13}};
  const Registry& reg = registry();
  Simulation<D> sim(build_scene<D>(resolve_config(doc, reg), reg), {});
  const auto [p0, mass] = total_momentum(sim.scene());
  BoxRun out;
  sim.after_step = [&](const Scene<D>& sc) {
    const Vec<D> expect = p0 + mass * sc.time * sc.gravity;
    out.momentum_error =
        std::max(out.momentum_error, (total_momentum(sc).first - expect).norm() / p0.norm());
  };
  const RunReport rep = sim.run();
  const Json& info = rep.summary["modules"]["coupling/darcy"];
  out.rate_dt = info["max_pair_rate_dt"].get<double>();
  out.iterations = info["mean_iterations"].get<double>();
  out.direct = info["direct_solves"].get<long long>();
  const auto& f = *sim.scene().find("fluid");
  std::vector<std::pair<Id, Vec<D>>> byid;
  for (std::size_t i = 0; i < f.size(); ++i)
    byid.emplace_back(f.id()[i], f.velocity()[i]);
  std::sort(byid.begin(), byid.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [id, v] : byid)
    for (int d = 0; d < D; ++d)
      out.fluid_v.push_back(v[d]);
  const auto& b = sim.scene().find("box")->rigid;
  for (int d = 0; d < D; ++d)
    out.box.push_back(b.V[d]);
  for (int d = 0; d < b.Omega.size(); ++d)
    out.box.push_back(b.Omega[d]);
  return out;
}

template <int D>
void direct_against_pcg(const std::string& translation, bool rotation) {
  for (const double K : {2.4e-2, 2.4e-4, 2.4e-6}) {  // rate x dt about 0.1, 10, 1000 (2D)
    const BoxRun d = box_through_water<D>(K, "direct", translation, rotation),
                 c = box_through_water<D>(K, "pcg", translation, rotation);
    double db = 0, scale = 0, df = 0, vmax = 0;
    for (std::size_t k = 0; k < c.box.size(); ++k) {
      db = std::max(db, std::abs(d.box[k] - c.box[k]));
      scale = std::max(scale, std::abs(c.box[k]));
    }
    for (std::size_t k = 0; k < c.fluid_v.size(); ++k) {
      df = std::max(df, std::abs(d.fluid_v[k] - c.fluid_v[k]));
      vmax = std::max(vmax, std::abs(c.fluid_v[k]));
    }
    std::printf(
        "%dD %s%s, K %g: pair rate dt %.3g; PCG %.3g iterations per step, direct %.3g (%lld "
        "solves); box V, Omega differ by %.2g, fluid by %.2g of the largest; momentum %.2g / "
        "%.2g\n",
        D, translation.c_str(), rotation ? " spinning" : "", K, d.rate_dt, c.iterations,
        d.iterations, d.direct, db / scale, df / vmax, d.momentum_error, c.momentum_error);
    EXPECT_GT(d.direct, 0);
    EXPECT_EQ(d.iterations, 0.0);
    EXPECT_EQ(c.direct, 0);
    EXPECT_LT(db, 1e-8 * scale);
    EXPECT_LT(df, 1e-8 * vmax);
    // A body held on an axis takes the constraint's force: momentum holds for a free one only.
    if (translation == "free") {
      EXPECT_LT(d.momentum_error, 1e-10);
    }
  }
}

TEST(DarcyRigidSolve, DirectMatchesPcgWithNoIterationsAtAnyRate) {
  direct_against_pcg<2>("free", true);
}

TEST(DarcyRigidSolve, LockedAxesKeepTheirVelocity) {
  direct_against_pcg<2>("vertical", false);
}

TEST(DarcyRigidSolve, DirectMatchesPcgIn3D) {
  direct_against_pcg<3>("free", true);
}

// A low-permeability clump lighter than water (816 kg/m^3, 40 dx tall, K = 1e-5 m/s) floats at
// its Archimedes draft 0.816 H with the drag alone (no buoyancy term). It starts in water at rest
// around it, its bottom on the lattice row nearest the Archimedes draft below a 0.5 m still-water
// level (the pressure initialised from that level under it too); over 2 s it must neither sink
// (water seeping in, or the drag failing to carry the pressure) nor rise.
struct Floating {
  double draft_mean = 0, draft_expected = 0, draft_start = 0, final_speed = 0;
};

Floating float_clump(double dx, double end) {
  const double H = 40 * dx, W = 20 * dx, level = 0.5, width = 1.0, rho_c = 816.0;
  const double draft = rho_c / 1000.0 * H;
  const double bottom0 = dx * std::round((level - draft) / dx);
  Json doc = base_scene(dx, {-0.05, -0.05}, {width + 0.05, 1.0}, end, 1e-3);
  doc["output"]["interval"] = end;
  const double x0 = 0.5 * width - 0.5 * W, x1 = x0 + W;
  doc["sets"]["fluid"] = {{"density", 1000.0},
                          {"blocks",
                           {{{"min", {0.0, 0.0}}, {"max", {x0, level}}},
                            {{"min", {x1, 0.0}}, {"max", {width, level}}},
                            {{"min", {x0, 0.0}}, {"max", {x1, bottom0}}}}}};
  doc["sets"]["walls"] = {{"density", 1000.0},
                          {"tanks", {{{"min", {0.0, 0.0}}, {"max", {width, 0.95}}}}}};
  doc["sets"]["box"] = {{"density", rho_c},
                        {"blocks", {{{"min", {x0, bottom0}}, {"max", {x1, bottom0 + H}}}}},
                        {"rigid", {{"translation", "vertical"}, {"rotation", false}}}};
  doc["modules"]["sph"]["wcsph"] = {{"still_water_level", level}};
  doc["modules"]["coupling"]["darcy"] = {{"permeability", 1e-5}};
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  Floating out;
  out.draft_expected = draft;
  out.draft_start = level - bottom0;
  int samples = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < end - 1.0) return;  // the last second
    const auto& b = sc.find("box")->rigid;
    const double bottom = b.X.y() - 0.5 * H;
    // The water level away from the clump: the mean top of the outer columns.
    const auto& f = *sc.find("fluid");
    std::map<long, double> top;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double x = f.position()[i].x();
      if (x > 0.1 * width && x < 0.3 * width) {
        auto& t = top[std::lround(x / dx)];
        t = std::max(t, f.position()[i].y() + 0.5 * dx);
      }
    }
    double surface = 0;
    for (const auto& [c, t] : top)
      surface += t;
    surface /= static_cast<double>(top.size());
    out.draft_mean += surface - bottom;
    ++samples;
    out.final_speed = std::abs(b.V.y());
  };
  sim.run();
  out.draft_mean /= samples;
  return out;
}

TEST(DarcyFloating, LowPermeabilityClumpFloatsAtItsArchimedesDraft) {
  const Floating f = float_clump(0.01, 2.0);
  std::printf(
      "floating clump: start %.4f m, mean draft %.4f m, Archimedes %.4f m (%.2f %%), final "
      "speed %.3g m/s\n",
      f.draft_start, f.draft_mean, f.draft_expected,
      100 * (f.draft_mean - f.draft_expected) / f.draft_expected, f.final_speed);
  EXPECT_NEAR(f.draft_mean, f.draft_expected, 0.05 * f.draft_expected);  // the required 5 %
}

// The drag's sums run in (cell, id) order: memory reorders (and so resumes) do not change a bit.
// Also with grains on a coarser lattice, whose drag bins into its own grid.
TEST(DarcyDeterminism, ReorderIntervalDoesNotChangeResults) {
  for (const double grain_spacing : {0.0, 0.02}) {
    auto run = [grain_spacing](int interval) {
      Json doc = coupled_scene(true, grain_spacing);
      doc["neighbours"] = {{"reorder_interval", interval}};
      const Registry& reg = registry();
      Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
      sim.run();
      std::map<std::pair<std::string, Id>, Vec<2>> v;
      for (const auto& s : sim.scene().sets)
        for (std::size_t i = 0; i < s->size(); ++i)
          v[{s->name(), s->id()[i]}] = s->velocity()[i];
      return v;
    };
    const auto a = run(1), b = run(1000);
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [key, v] : a)
      ASSERT_EQ(v, b.at(key)) << key.first << " " << key.second << " grains at " << grain_spacing;
  }
}

// Displacement: the grains' own volume in the water's continuity and pressure sums.
// Every pair force has its reaction: the free coupled run (water, loose grains on the water's and
// on a coarser lattice, a spinning rigid box) keeps its momentum to round-off with it.
TEST(DarcyDisplacement, PressurePairsConserveMomentum) {
  for (const double grain_spacing : {0.0, 0.02}) {
    Json doc = coupled_scene(true, grain_spacing);
    doc["modules"]["coupling"]["darcy"]["displacement"] = true;
    doc["modules"]["coupling"]["darcy"]["porosity"] = 0.4;
    const Registry& reg = registry();
    Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
    const auto [p0, mass] = total_momentum(sim.scene());
    double worst = 0, pore = 0;
    sim.after_step = [&](const Scene<2>& sc) {
      const Vec<2> expect = p0 + mass * sc.time * sc.gravity;
      worst = std::max(worst, (total_momentum(sc).first - expect).norm() / p0.norm());
      for (const double p : sc.find("grains")->get<double>("pore_pressure"))
        pore = std::max(pore, p);
    };
    sim.run();
    std::printf(
        "displacement, grains at %g: momentum error %.3g of |p0|, pore pressure up to %.0f Pa\n",
        grain_spacing, worst, pore);
    EXPECT_GT(pore, 100.0);  // the pressure pairs act
    EXPECT_LT(worst, 1e-10);
  }
}

// A porous block (bulk density 1500 kg/m^3, porosity 0.4, permeable: K = 1 m/s) lowered into the
// hydrostatic tank at 0.2 m/s, held on its path (translation none keeps its velocity). Once it is
// under water (from 0.55 s) the level beside it stands higher by the grains' own volume over the
// tank's width, (1 - n) 0.1 x 0.1 / 0.5 = 12 mm, with displacement; without it the water shares
// the block's space and the level stays. The level: the highest water particle of each column
// within 0.1 m of the walls, averaged over the columns and over 0.8 <= t <= 1.2 s, the same rule in
// both runs. It measures the density floor too: with the clipped pressure's floor at rho0 kept
// beside the grains, every expansion where the water leaves them was new volume (19.5 mm here).
// The water's vertical force on the block (printed) is the grains' Archimedes force and their
// share (1 - n) / n of the seepage drag's pressure drop across the block.
struct Lowered {
  double level = 0;  // mean level beside the block [m]
  double force = 0;  // mean vertical force of the water on the block [N/m]
  double expected_buoyancy = 0;
};

Lowered lowered_block(bool displacement) {
  Json doc = load_shipped("hydrostatic.json");
  doc["time"]["end"] = 1.2;
  doc["output"]["interval"] = 1.2;
  doc["sets"]["box"] = {
      {"density", 1500.0},
      {"blocks", {{{"min", {0.2, 0.31}}, {"max", {0.3, 0.41}}, {"velocity", {0.0, -0.2}}}}},
      {"rigid", {{"translation", "none"}, {"rotation", false}}}};
  doc["modules"]["coupling"]["darcy"] = {{"permeability", 1.0}};
  if (displacement) {
    doc["modules"]["coupling"]["darcy"]["displacement"] = true;
    doc["modules"]["coupling"]["darcy"]["porosity"] = 0.4;
  }
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  Lowered out;
  int samples = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < 0.8) return;
    std::map<int, double> top;
    const auto& x = sc.find("fluid")->position();
    for (const auto& xi : x) {
      if (xi.x() > 0.1 && xi.x() < 0.4) continue;
      const int col = static_cast<int>(std::floor(xi.x() / 0.01));
      top[col] = top.count(col) ? std::max(top[col], xi.y()) : xi.y();
    }
    double sum = 0;
    for (const auto& [col, z] : top)
      sum += z;
    out.level += sum / static_cast<double>(top.size());
    const auto& b = sc.find("box")->rigid;
    out.force += b.F.y();
    ++samples;
  };
  sim.run();
  out.level /= samples;
  out.force /= samples;
  out.expected_buoyancy = 0.6 * 0.01 * 1000.0 * g;
  return out;
}

TEST(DarcyDisplacement, LoweredBlockRaisesTheWaterByItsGrainsVolume) {
  const Lowered off = lowered_block(false), on = lowered_block(true);
  const double expected = 0.6 * 0.1 * 0.1 / 0.5;
  std::printf(
      "lowered porous block: level beside it %.4f m sharing, %.4f m displacing: rise %.2f mm "
      "(expected %.2f mm); water's vertical force on it %.2f / %.2f N/m (Archimedes on the grains "
      "%.2f N/m)\n",
      off.level, on.level, 1e3 * (on.level - off.level), 1e3 * expected, off.force, on.force,
      on.expected_buoyancy);
  // 10 %: an eighth of the spacing, the jitter of a level read from the highest particles
  // (+4.6 % measured).
  EXPECT_NEAR(on.level - off.level, expected, 0.1 * expected);
}

// Fixed porous blocks under still water with displacement (1500 kg/m^3, porosity 0.4, Ergun):
// the water starts in their space as well and moves out of it (the level rises by their grains'
// volume over the width), then the water's force on each is its grains' Archimedes force,
// -M g + (1 - n) V rho_F g, in mid-water and on the floor, where the walls' pressure
// holds the block up as it holds the water (without that term the sums over the water alone,
// cut off by the wall, pushed the block into the floor).
TEST(DarcyDisplacement, FixedBlocksFeelTheirGrainsArchimedesForce) {
  Json doc = load_shipped("hydrostatic.json");
  doc["time"]["end"] = 0.6;
  doc["output"]["interval"] = 0.6;
  doc["sets"]["box"] = fixed_block(0.15, 0.08, 0.25, 0.14);   // mid-water
  doc["sets"]["slide"] = fixed_block(0.32, 0.01, 0.4, 0.05);  // a spacing above the floor
  doc["modules"]["coupling"]["darcy"] = {
      {"law", "ergun"}, {"grain_diameter", 0.01}, {"porosity", 0.4}, {"displacement", true}};
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  std::map<std::string, double> force, weight;
  int samples = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < 0.3) return;  // the water leaving the blocks' space, the tank's start-up
    for (const char* set : {"box", "slide"}) {
      const auto& b = sc.find(set)->rigid;
      force[set] += b.F.y();
      weight[set] = b.mass * g;
    }
    ++samples;
  };
  sim.run();
  for (const char* set : {"box", "slide"}) {
    const double lift = force[set] / samples + weight[set];
    const double expected = 0.6 * (weight[set] / 1500.0) * 1000.0;
    std::printf(
        "displacing block '%s': the water's lift %.3f N/m, its grains' Archimedes force "
        "%.3f N/m\n",
        set, lift, expected);
    // 10 %: a spacing above the floor the grains' kernel (support 2.6 dx) reaches past the
    // walls' three layers (-2.7 % measured, as in mid-water). Without the walls' term: -55 %.
    EXPECT_NEAR(lift, expected, 0.1 * expected) << set;
  }
}

// Seepage with displacement: the water fills eps = 1 - (1 - n) S_F of the block and takes eps of
// the head gradient, which the drag balances, so the superficial speed eps v is Darcy's K i / S_F
// (the pair form's S_F, as without displacement; S_F = 1 in the block), and Ergun's (a(eps) U +
// b(eps) U^2 = rho g i with the local porosity; 1 mm grains, where the quadratic term is a tenth of
// the linear one), at rate x dt 10 (Darcy's). The water starts in
// the block's cells, at eps of its mass, at rest and without pressure, so the drag alone acts
// (the head gradient stands for the pressure's).
TEST(DarcyDisplacement, SeepageIsDarcysAndErgunsOnTheSuperficialSpeed) {
  // Gravity 1e-6 m/s^2 (balanced), so that the water starts at 2e-4 Pa, not hydrostatic: its
  // release would stir the block at centimetres per second. K sets Darcy's rate gs / K.
  const double gs = 1e-6, i = 0.5, n = 0.4, K = gs * 1e-4 / 10.0;
  auto eps = [&](double S) { return 1.0 - (1.0 - n) * S; };
  const Seepage d = seep_with(
      {{"permeability", K}, {"porosity", n}, {"displacement", true}}, i, 1e-4,
      [&](double S) { return g * i * K / (gs * eps(S) * S); },  // the pair form's S_F, as without
      0, true, gs);
  ASSERT_TRUE(d.error.empty()) << d.error;
  std::printf("displacing seepage, darcy: max deviation %.3g, mean v %.4g\n", d.worst, d.vx_mean);
  EXPECT_LT(d.worst, 1e-3);
  const double D = 0.001, mu = 1e-3, rho = 1000;  // 1 mm: steady within the run (rate 340 /s)
  const Seepage e = seep_with(
      {{"law", "ergun"}, {"grain_diameter", D}, {"porosity", n}, {"displacement", true}}, i, 1e-4,
      [&](double S) {
        const double ep = eps(S), a = 150 * mu * (1 - ep) * (1 - ep) / (ep * ep * ep * D * D),
                     b = 1.75 * rho * (1 - ep) / (ep * ep * ep * D);
        const double U = (-a + std::sqrt(a * a + 4 * b * rho * g * i)) / (2 * b);
        return U / ep;
      },
      0, true, gs);
  ASSERT_TRUE(e.error.empty()) << e.error;
  std::printf("displacing seepage, ergun: max deviation %.3g, mean v %.4g\n", e.worst, e.vx_mean);
  EXPECT_LT(e.worst, 1e-3);
}

// Loose grains (a free DEM set, 1500 kg/m^3 bulk, porosity 0.4) resting on the floor of the still
// tank, with displacement: each grain inside the pile feels the water's pressure on its own volume,
// -V_s grad p = (1 - n) (m / rho) rho_F g upwards, 0.4 g per unit mass here (+3.6 % measured). That
// needs the pressure among the grains: without it they get 3.00 m/s^2, 24 % short.
TEST(DarcyDisplacement, LooseGrainsUnderWaterFeelArchimedesEach) {
  Json doc = load_shipped("hydrostatic.json");
  doc["time"]["end"] = 0.3;
  doc["output"]["interval"] = 0.3;
  doc["sets"]["grains"] = {{"density", 1500.0},
                           {"blocks", {{{"min", {0.1, 0.0}}, {"max", {0.4, 0.1}}}}}};
  auto pair = [](const char* a, const char* b) {
    return Json{{"sets", {a, b}}, {"friction", 0.445}, {"restitution", 0.5}};
  };
  Json dem = Json::object();
  dem["materials"]["grains"] = {{"youngs_modulus", 5.5e7}, {"poisson", 0.22}};
  dem["materials"]["walls"] = {{"rigid", true}};
  dem["interactions"] = Json::array({pair("grains", "grains"), pair("grains", "walls")});
  doc["modules"]["dem"]["hertz_mindlin"] = dem;
  doc["modules"]["coupling"]["darcy"] = {
      {"law", "ergun"}, {"grain_diameter", 0.01}, {"porosity", 0.4}, {"displacement", true}};
  const Registry& reg = registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  double sum = 0;
  int count = 0;
  sim.after_step = [&](const Scene<2>& sc) {
    if (sc.time < 0.2) return;
    const auto& s = *sc.find("grains");
    const auto& a = s.get<Vec<2>>("darcy_acceleration");
    for (std::size_t k = 0; k < s.size(); ++k) {
      const Vec<2>& x = s.position()[k];
      // Two and a half kernel supports in from the pile's sides and top, one from the floor.
      if (x.x() < 0.165 || x.x() > 0.335 || x.y() < 0.026 || x.y() > 0.035) continue;
      sum += a[k].y();
      ++count;
    }
  };
  sim.run();
  const double mean = sum / count, expected = 0.6 * 1000.0 / 1500.0 * g;
  std::printf(
      "loose grains under water: mean upward pressure acceleration inside the pile %.3f "
      "m/s^2 (%d samples), Archimedes on the grains %.3f\n",
      mean, count, expected);
  EXPECT_NEAR(mean, expected, 0.05 * expected);  // 5 %: the lattice sums of two kernels
}

// The water that starts among grains holds their pores' share of its cell whichever module sets
// up first (the order of /modules: sph/wcsph assigns the masses, coupling/darcy scales them).
TEST(DarcyDisplacement, StartingWaterHoldsThePoresInEitherModuleOrder) {
  auto masses = [](bool sph_first) {
    Json doc = load_shipped("hydrostatic.json");
    doc["sets"]["box"] = fixed_block(0.15, 0.08, 0.25, 0.14);
    const Json darcy = {
        {"law", "ergun"}, {"grain_diameter", 0.01}, {"porosity", 0.4}, {"displacement", true}};
    const Json sph = doc["modules"]["sph"];
    doc["modules"] = Json::object();
    if (sph_first) doc["modules"]["sph"] = sph;
    doc["modules"]["coupling"]["darcy"] = darcy;
    if (!sph_first) doc["modules"]["sph"] = sph;
    const Registry& reg = registry();
    auto sc = build_scene<2>(resolve_config(doc, reg), reg);
    auto& f = *sc->find("fluid");
    std::map<Id, double> m;
    for (std::size_t k = 0; k < f.size(); ++k)
      m[f.id()[k]] = f.mass()[k] / (f.density()[k] * 0.01 * 0.01);  // the share of its cell
    return m;
  };
  const auto a = masses(true), b = masses(false);
  ASSERT_EQ(a.size(), b.size());
  double least = 1;
  for (const auto& [id, share] : a) {
    EXPECT_EQ(share, b.at(id)) << id;
    least = std::min(least, share);
  }
  std::printf("starting water: the least share of its cell %.4f (inside the block, 1 - 0.6 S_F)\n",
              least);
  EXPECT_NEAR(least, 0.4, 0.02);  // S_F is the lattice sum there, 1 within 2 %
}

// What displacement refuses: buoyancy as well (the same pressure counted twice), no porosity (the
// grains' own volume), no SPH water (no pressure).
TEST(DarcyDisplacement, InconsistentOptionsAreNamed) {
  const Registry& reg = registry();
  auto error = [&](const Json& darcy, bool sph) {
    Json doc = coupled_scene(true, 0.0);
    doc["modules"]["coupling"]["darcy"] = darcy;
    if (!sph) erase_key(doc["modules"], "sph");
    try {
      build_scene<2>(resolve_config(doc, reg), reg);
    } catch (const ConfigError& e) {
      return e.where();
    }
    return std::string();
  };
  const Json base = {{"permeability", 1e-4}, {"porosity", 0.4}, {"displacement", true}};
  Json both = base;
  both["buoyancy"] = true;
  EXPECT_EQ(error(both, true), "/modules/coupling/darcy/buoyancy");
  Json no_porosity = base;
  erase_key(no_porosity, "porosity");
  EXPECT_EQ(error(no_porosity, true), "/modules/coupling/darcy/porosity");
  EXPECT_EQ(error(base, false), "/modules/coupling/darcy/displacement");
  EXPECT_EQ(error(base, true), "");
}
}  // namespace
}  // namespace upm::test
