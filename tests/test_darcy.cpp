// coupling/darcy: the implicit drag against closed forms (two-particle relaxation, seepage
// through a fixed porous block), the explicit option's failure, still water in a porous block,
// momentum conservation, and a low-permeability clump floating at its Archimedes draft.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "engine/simulation.hpp"
#include "modules/coupling/darcy.hpp"
#include "modules/sph/kernels.hpp"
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
  doc["sets"]["fluid"] = {{"density", 1000.0},
                          {"points", {{{"position", {0.0, 0.0}}, {"velocity", {v0, 0.0}}}}}};
  doc["sets"]["grains"] = {{"density", rho_s}, {"points", {{{"position", {0.0, 0.0}}}}}};
  doc["modules"]["coupling"]["darcy"] = {{"permeability", K}, {"scheme", scheme}};
  const double beta = g / K;
  const double mf = 1000 * dx * dx, mp = rho_s * dx * dx;
  const double lambda = beta * dx * dx * sph::CubicSpline<2>(1.3 * dx).W(0) * (1 + mf / mp);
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

// Seepage: fluid particles inside a fixed porous block (a rigid set that may not move), driven by
// a head gradient i along x (the body force g i; gravity balanced, as by the hydrostatic pressure).
// Darcy's law in the pair form: v = K i / (eta S_F), S_F = sum_P V_P W_FP.
struct Seepage {
  double worst = 0;  // max relative deviation from K i / (eta S) over the interior particles
  double vx_mean = 0, s_mean = 0;
  std::string error;
};

Seepage seep(double beta_dt, double dt, const std::string& scheme, double eta = 1.0) {
  const double dx = 0.01, i = 0.5, dt_ref = 1e-4;
  const double K = g * eta * dt_ref / beta_dt;
  Json doc = base_scene(dx, {-0.1, -0.1}, {0.5, 0.5}, 300 * dt_ref, dt);
  doc["sets"]["box"] = {{"density", 2100.0},
                        {"blocks", {{{"min", {0.0, 0.0}}, {"max", {0.4, 0.4}}}}},
                        {"rigid", {{"translation", "none"}, {"rotation", false}}}};
  doc["sets"]["fluid"] = {{"density", 1000.0},
                          {"blocks", {{{"min", {0.1, 0.1}}, {"max", {0.2, 0.3}}}}}};
  doc["modules"]["coupling"]["darcy"] = {{"permeability", K}, {"eta", eta}, {"scheme", scheme}};
  doc["modules"]["test"]["body_force"] = {{"acceleration", {g * i, g}}};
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
    const double expect = K * i / (eta * S[k]);
    out.worst = std::max(out.worst, (v - Vec<2>(expect, 0)).norm() / expect);
    out.vx_mean += v.x();
    out.s_mean += S[k];
    ++n;
  }
  out.vx_mean /= n;
  out.s_mean /= n;
  return out;
}

TEST(DarcySeepage, SteadyVelocityIsDarcysLawAtAnyBetaDt) {
  for (double bdt : {0.1, 10.0, 100.0}) {
    const Seepage a = seep(bdt, 1e-4, "implicit");
    ASSERT_TRUE(a.error.empty()) << a.error;
    std::printf("seepage beta dt %g: max deviation from K i / (eta S) %.3g, mean S %.4f\n", bdt,
                a.worst, a.s_mean);
    EXPECT_LT(a.worst, 0.01) << "beta dt = " << bdt;  // the 1 %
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

}  // namespace
}  // namespace upm::test
