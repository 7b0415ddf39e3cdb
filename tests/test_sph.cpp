// sph/wcsph: kernels (2D, 3D), the hydrostatic tank, a reduced dam break against Martin & Moyce,
// a small 3D dam break, and thread-count independence.
#include <gtest/gtest.h>
#include <hwy/targets.h>
#include <oneapi/tbb/global_control.h>

#include <random>

#include "dam_break.hpp"
#include "engine/geometry.hpp"
#include "engine/kernels.hpp"
#include "modules/sph/pair_rows.hpp"
#include "modules/sph/wcsph.hpp"

namespace upm::test {
namespace {

using schema::Json;

// Lattice sums with h = 8 dx approximate the integrals to better than 1e-4.
template <int D, class K>
void check_kernel() {
  const double h = 0.1, dx = h / 8;
  const K k(h);
  const int n = static_cast<int>(std::ceil(2 * h / dx)) + 1;
  double sum = 0;
  Vec<D> grad = Vec<D>::Zero(), first_moment = Vec<D>::Zero();
  std::array<int, D> i{};
  const long total = static_cast<long>(std::pow(2 * n + 1, D));
  for (long c = 0; c < total; ++c) {
    long rem = c;
    Vec<D> x;
    for (int d = 0; d < D; ++d) {
      i[d] = static_cast<int>(rem % (2 * n + 1)) - n;
      rem /= 2 * n + 1;
      x[d] = (i[d] + 0.25) * dx;  // off-centre lattice: symmetry is not built in
    }
    const double r = x.norm();
    sum += k.W(r) * std::pow(dx, D);
    grad += k.F(r) * x * std::pow(dx, D);
    first_moment += k.W(r) * x * std::pow(dx, D);
  }
  EXPECT_NEAR(sum, 1.0, 2e-4);       // normalisation (Eq. 4's alpha_D)
  EXPECT_LT(grad.norm(), 1e-3 / h);  // the gradient integrates to zero
  EXPECT_NEAR(first_moment.norm(), 0.0, 1e-3 * h);
  // F(r) r is dW/dr; compact support 2h; W continuous at q = 1.
  for (double q = 0.05; q < 2.0; q += 0.05) {
    const double r = q * h, e = 1e-7 * h;
    EXPECT_NEAR(k.F(r) * r, (k.W(r + e) - k.W(r - e)) / (2 * e), 1e-5 * k.W(0) / h) << q;
    EXPECT_LE(k.F(r), 0.0);
  }
  EXPECT_EQ(k.W(2 * h), 0.0);
  EXPECT_EQ(k.F(2.0001 * h), 0.0);
  EXPECT_NEAR(k.W(h * (1 - 1e-9)), k.W(h * (1 + 1e-9)), 1e-6 * k.W(0));
}

TEST(Kernel, CubicSpline2D) {
  check_kernel<2, CubicSpline<2>>();
}
TEST(Kernel, CubicSpline3D) {
  check_kernel<3, CubicSpline<3>>();
}
TEST(Kernel, WendlandC2_2D) {
  check_kernel<2, WendlandC2<2>>();
}
TEST(Kernel, WendlandC2_3D) {
  check_kernel<3, WendlandC2<3>>();
}

TEST(Kernel, PaperNormalisation) {
  const double h = 0.3;
  EXPECT_DOUBLE_EQ(CubicSpline<2>(h).W(0), 10.0 / (7.0 * M_PI * h * h));
  EXPECT_DOUBLE_EQ(CubicSpline<3>(h).W(0), 1.0 / (M_PI * h * h * h));
}

TEST(Hydrostatic, PressureMatchesRhoGDepthAfterSettling) {
  const Json doc = load_shipped("hydrostatic.json");
  const Registry& reg = modules::registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  std::vector<double> ke;
  sim.after_step = [&](const Scene<2>& sc) {
    const auto& f = *sc.find("fluid");
    double e = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      e += 0.5 * f.mass()[i] * f.velocity()[i].squaredNorm();
    ke.push_back(e);
  };
  sim.run();
  const auto& f = *sim.scene().find("fluid");
  const auto& p = f.get<double>("pressure");
  const double H = 0.3, rho0 = 1000, g = 9.81, width = 0.5;
  double err = 0;
  int count = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Vec<2>& x = f.position()[i];
    // No particle escapes the tank (inner box [0, 0.5] x [0, 0.6]).
    EXPECT_TRUE(x.x() > 0 && x.x() < width && x.y() > 0 && x.y() < 0.6) << f.id()[i];
    if (x.y() < 0.25 * H) {
      err += std::abs(p[i] - rho0 * g * (H - x.y()));
      ++count;
    }
  }
  ASSERT_GT(count, 100);
  const double rel = err / count / (rho0 * g * H);
  RecordProperty("bottom_quarter_pressure_error", std::to_string(rel));
  std::cout << "hydrostatic: mean |p - rho0 g depth| in the bottom quarter = " << rel
            << " rho0 g H\n";
  EXPECT_LT(rel, 0.02);  // the criterion: 2 % of rho0 g H
  // Kinetic energy decays: the last tenth of the run holds less than the peak, by far.
  const double peak = *std::max_element(ke.begin(), ke.end());
  const double late = *std::max_element(ke.end() - ke.size() / 10, ke.end());
  EXPECT_GT(peak, 0.0);
  EXPECT_LT(late, 0.5 * peak);
}

// The shipped dam break at half its resolution (a/20): the same tolerances as the validation.
TEST(DamBreak, ReducedResolutionAgainstMartinMoyce) {
  const auto r = run_dam_break({"/spacing=0.0028575"});  // a/20
  std::cout << "dam break a/20: front RMS " << r.front_rms << " (shift dT = " << r.front_shift
            << "), residual height RMS " << r.residual_rms << ", " << r.fluid
            << " fluid particles, " << r.wall_s << " s\n";
  EXPECT_LT(r.front_rms, 0.10);
  EXPECT_LE(std::abs(r.front_shift), 0.3);
  EXPECT_LT(r.residual_rms, 0.10);
}

// At a/30 (1 800 fluid particles) the pair loop's fixed blocks of ranks are four, so sums cross
// block boundaries; memory reorders every step and every 25 steps give the same results too.
TEST(DamBreak, ThreadCountDoesNotChangeResults) {
  auto run = [](int threads, int reorder = 25) {
    Json doc = load_shipped("dam_break.json");
    apply_override(doc, "/spacing=0.001905");
    apply_override(doc, "/time/end=0.06");
    apply_override(doc, "/neighbours/reorder_interval=" + std::to_string(reorder));
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
    const Registry& reg = modules::registry();
    Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
    sim.run();
    const auto& f = *sim.scene().find("fluid");
    std::map<Id, Vec<2>> x;
    for (std::size_t i = 0; i < f.size(); ++i)
      x[f.id()[i]] = f.position()[i];
    return x;
  };
  const auto one = run(1);
  for (const auto& other : {run(2), run(3), run(2, 1)}) {
    ASSERT_EQ(one.size(), other.size());
    for (const auto& [id, x] : one)
      ASSERT_EQ(x, other.at(id)) << "particle " << id;
  }
}

// Fluid-fluid forces act pairwise, equal and opposite: two blocks meeting head-on, with no walls
// and no gravity, keep their total momentum to round-off while each block's own is reversed.
TEST(Momentum, CollidingBlocksConserveIt) {
  Json doc = load_shipped("ballistic.json");
  apply_override(doc, "/gravity=[0,0]");
  apply_override(doc, "/spacing=0.01");
  apply_override(doc, "/time/end=0.1");
  apply_override(doc, "/domain={\"min\":[-4,-4],\"max\":[5,4]}");
  apply_override(doc,
                 "/sets/fluid/blocks=[{\"min\":[0,0],\"max\":[0.3,0.2],\"velocity\":[2,0]},"
                 "{\"min\":[0.32,0.02],\"max\":[0.62,0.22],\"velocity\":[-2,0.5]}]");
  apply_override(doc, "/modules={\"sph\":{\"wcsph\":{\"c0\":40}}}");
  const Registry& reg = modules::registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  const auto& f = *sim.scene().find("fluid");
  auto momentum = [&](bool left_only) {
    Vec<2> p = Vec<2>::Zero();
    double scale = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (!left_only || f.id()[i] < static_cast<Id>(f.size() / 2)) {
        p += f.mass()[i] * f.velocity()[i];
        scale += f.mass()[i] * f.velocity()[i].norm();
      }
    return std::pair{p, scale};
  };
  const auto [p0, scale] = momentum(false);
  const Vec<2> left0 = momentum(true).first;
  sim.run();
  const Vec<2> p1 = momentum(false).first;
  const Vec<2> left1 = momentum(true).first;
  std::cout << "colliding blocks: |p1 - p0| / sum m|v| = " << (p1 - p0).norm() / scale
            << ", left block's x momentum " << left0[0] << " -> " << left1[0] << "\n";
  EXPECT_LT((p1 - p0).norm(), 1e-12 * scale);
  EXPECT_LT(left1[0], 0.5 * left0[0]);  // the blocks did collide
}

// 3D: the pair loop's blocks are whole cell planes (so the scatter buffers stay near 2 n; with
// blocks of a fixed rank count they reach a plane ahead each, n^(5/3) in all). Two blocks of
// water meeting head-on across many planes, no walls, no gravity: total momentum to round-off,
// the same positions bit for bit on 1, 2 and 3 threads, and the buffers within 2.5 n.
TEST(Momentum, CollidingBlocks3DConserveItOnAnyThreadCount) {
  auto run = [](int threads) {
    Json doc = load_shipped("ballistic.json");
    apply_override(doc, "/dimension=3");
    apply_override(doc, "/gravity=[0,0,0]");
    apply_override(doc, "/spacing=0.01");
    apply_override(doc, "/time/end=0.03");
    apply_override(doc, "/domain={\"min\":[-1,-1,-1],\"max\":[1.6,1,1]}");
    apply_override(doc,
                   "/sets/fluid/blocks=[{\"min\":[0,0,0],\"max\":[0.2,0.1,0.1],"
                   "\"velocity\":[1,0,0]},{\"min\":[0.21,0.01,0.02],\"max\":[0.41,0.11,0.12],"
                   "\"velocity\":[-1,0.25,0]}]");
    // Free blocks without gravity draw their surface particles together (tension at a free
    // surface, 3D more than 2D); the pairing guard is for accuracy, this test is for the sums.
    apply_override(doc, "/modules={\"sph\":{\"wcsph\":{\"c0\":40,\"max_paired_fraction\":0.9}}}");
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
    const Registry& reg = modules::registry();
    Simulation<3> sim(build_scene<3>(resolve_config(doc, reg), reg), {});
    const auto& f = *sim.scene().find("fluid");
    auto momentum = [&] {
      Vec<3> p = Vec<3>::Zero();
      double scale = 0;
      for (std::size_t i = 0; i < f.size(); ++i) {
        p += f.mass()[i] * f.velocity()[i];
        scale += f.mass()[i] * f.velocity()[i].norm();
      }
      return std::pair{p, scale};
    };
    const auto [p0, scale] = momentum();
    const RunReport rep = sim.run();
    std::map<Id, Vec<3>> x;
    for (std::size_t i = 0; i < f.size(); ++i)
      x[f.id()[i]] = f.position()[i];
    const double buffer =
        rep.summary["modules"]["sph/wcsph"]["scatter_buffer_per_particle"].get<double>();
    return std::tuple{x, (momentum().first - p0).norm() / scale, buffer};
  };
  const auto [one, error, buffer] = run(1);
  std::cout << "3D colliding blocks: |p1 - p0| / sum m|v| = " << error << ", buffers " << buffer
            << " n\n";
  EXPECT_LT(error, 1e-12);
  EXPECT_LE(buffer, 2.5);
  for (const int threads : {2, 3}) {
    const auto other = std::get<0>(run(threads));
    ASSERT_EQ(one.size(), other.size());
    for (const auto& [id, x] : one)
      ASSERT_EQ(x, other.at(id)) << "particle " << id << ", " << threads << " threads";
  }
}

// The vector pair loop (float pair terms, modules/sph/pair_rows.hpp) against the equations of
// wcsph.hpp summed over all pairs in double: a jittered block of water with random velocities and
// compressions, walls absent, gravity on (Fourtakas' hydrostatic term), both kernels, 2D and 3D.
// Each particle's acceleration and density rate must agree to 1e-5 of the sum of the magnitudes
// of its pair terms: float rounds each term to about 1e-7 over some twenty operations, so a
// correct loop stays near 1e-6; a wrong or missing term, a pair counted twice or lost, a sign or
// a reaction scattered to the wrong particle is of the order of one term (1e-2 and more).
template <int D>
void check_pairs_against_brute_force(const std::string& kernel) {
  Json doc = load_shipped("ballistic.json");
  apply_override(doc, "/dimension=" + std::to_string(D));
  apply_override(doc, D == 2 ? "/gravity=[0,-9.81]" : "/gravity=[0,0,-9.81]");
  apply_override(doc, "/spacing=0.01");
  apply_override(doc, "/kernel=\"" + kernel + "\"");
  apply_override(doc, D == 2 ? "/domain={\"min\":[-1,-1],\"max\":[1,1]}"
                             : "/domain={\"min\":[-1,-1,-1],\"max\":[1,1,1]}");
  apply_override(doc, D == 2 ? "/sets/fluid/blocks=[{\"min\":[0,0],\"max\":[0.3,0.2]}]"
                             : "/sets/fluid/blocks=[{\"min\":[0,0,0],\"max\":[0.12,0.1,0.08]}]");
  apply_override(doc, "/modules={\"sph\":{\"wcsph\":{\"c0\":20,\"max_paired_fraction\":1}}}");
  const Registry& reg = modules::registry();
  auto sc = build_scene<D>(resolve_config(doc, reg), reg);
  auto& f = *sc->find("fluid");
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double dx = 0.01;
  for (std::size_t i = 0; i < f.size(); ++i) {
    for (int d = 0; d < D; ++d) {
      f.position()[i][d] += 0.25 * dx * u(rng);
      f.velocity()[i][d] = 0.5 * u(rng);
    }
    f.density()[i] = 1000.0 * (1.0 + 0.01 * (1.0 + u(rng)));  // 0-2 % compressed
  }
  sc->rebuild_neighbours();
  Module<D>* sph = nullptr;
  for (auto& m : sc->modules)
    if (m->key() == "sph/wcsph") sph = m.get();
  ASSERT_NE(sph, nullptr);
  sph->prepass(*sc);
  sph->compute(*sc);
  const auto& acc = f.template get<Vec<D>>("sph_acceleration");
  const auto& drho = f.template get<double>("drho");
  // The same state evaluated again gives the same bits: nothing of one evaluation is left in the
  // loop's buffers for the next (pass 2 clears them as it reads them).
  const std::vector<Vec<D>> acc1 = acc;
  const std::vector<double> drho1 = drho;
  sph->prepass(*sc);
  sph->compute(*sc);
  ASSERT_EQ(acc1, acc);
  ASSERT_EQ(drho1, drho);
  const auto& p = f.template get<double>("pressure");
  const auto& x = f.position();
  const auto& v = f.velocity();
  const auto& rho = f.density();
  const auto& m = f.mass();
  // The defaults of sph/wcsph (docs/config.md) and the scene's h.
  const double h = 1.3 * dx, eta2 = 0.01 * h * h, alpha = 0.01, nu = 1e-6, delta = 0.1;
  const double c0 = static_cast<sph::WcSph<D>*>(sph)->c0(), rho0 = 1000.0;
  Vec<D> g = Vec<D>::Zero();
  g[D - 1] = -9.81;
  double worst_a = 0, worst_dr = 0;
  with_kernel<D>(kernel_kind(sc->config), h, [&](const auto& k) {
    for (std::size_t i = 0; i < f.size(); ++i) {
      Vec<D> a = Vec<D>::Zero();
      double dr = 0, scale_a = 0, scale_dr = 0;
      for (std::size_t j = 0; j < f.size(); ++j) {
        const Vec<D> xij = x[i] - x[j];
        const double r2 = xij.squaredNorm();
        if (j == i || r2 >= 4 * h * h) continue;
        const double F = k.F(std::sqrt(r2));
        const Vec<D> vij = v[i] - v[j];
        const double vr = vij.dot(xij);
        double pij = p[i] / (rho[i] * rho[i]) + p[j] / (rho[j] * rho[j]);
        if (vr < 0) {
          const double ci = c0 * std::pow(rho[i] / rho0, 3), cj = c0 * std::pow(rho[j] / rho0, 3);
          const double mu = h * vr / (r2 + eta2);
          pij -= alpha * 0.5 * (ci + cj) * mu / (0.5 * (rho[i] + rho[j]));
        }
        const Vec<D> w = -pij * F * xij + 4 * nu * F * r2 / ((rho[i] + rho[j]) * (r2 + eta2)) * vij;
        a += m[j] * w;
        scale_a += m[j] * (pij * F * xij).norm() + m[j] * w.norm();
        const double psi = (rho[i] - rho[j]) - rho0 * g.dot(xij) / (c0 * c0);
        const double t = 2 * delta * h * c0 * psi * F * r2 / (r2 + eta2);
        dr += m[j] * vr * F + m[j] / rho[j] * t;
        scale_dr += std::abs(m[j] * vr * F) + std::abs(m[j] / rho[j] * t);
      }
      if (scale_a > 0) worst_a = std::max(worst_a, (acc[i] - a).norm() / scale_a);
      if (scale_dr > 0) worst_dr = std::max(worst_dr, std::abs(drho[i] - dr) / scale_dr);
    }
  });
  std::cout << D << "D " << kernel << " on " << sph::vector_target() << ", " << f.size()
            << " particles: largest error " << worst_a << " (acceleration), " << worst_dr
            << " (density rate) of the terms' sum\n";
  EXPECT_LT(worst_a, 1e-5);
  EXPECT_LT(worst_dr, 1e-5);
}

// On every instruction set this CPU and build have (AVX-512, AVX2, SSE4, ..., the emulated
// 128-bit baseline), not only the best one the program picks.
template <int D>
void check_pairs_on_every_target() {
  for (const std::int64_t target : hwy::SupportedAndGeneratedTargets()) {
    hwy::SetSupportedTargetsForTest(target);
    check_pairs_against_brute_force<D>("wendland_c2");
    check_pairs_against_brute_force<D>("cubic_spline");
  }
  hwy::SetSupportedTargetsForTest(0);  // back to the best
}
TEST(SphPairLoop, MatchesDoubleBruteForce2D) {
  check_pairs_on_every_target<2>();
}
TEST(SphPairLoop, MatchesDoubleBruteForce3D) {
  check_pairs_on_every_target<3>();
}

TEST(DamBreak, Small3DRunsStable) {
  Json doc = load_shipped("dam_break.json");
  const double a = 0.05715, dx = a / 10;
  apply_override(doc, "/dimension=3");
  apply_override(doc, "/spacing=" + std::to_string(dx));
  apply_override(doc, "/gravity=[0,0,-9.81]");
  apply_override(doc, "/time/end=0.1");
  apply_override(doc, "/domain={\"min\":[-0.03,-0.03,-0.03],\"max\":[0.33,0.06,0.2]}");
  apply_override(doc, "/sets/fluid/blocks/0={\"min\":[0,0,0],\"max\":[" + std::to_string(a) +
                          ",0.02857,0.1143]}");
  apply_override(doc, "/sets/walls/tanks/0={\"min\":[0,0,0],\"max\":[0.3,0.02857,0.17]}");
  const Registry& reg = modules::registry();
  Simulation<3> sim(build_scene<3>(resolve_config(doc, reg), reg), {});
  const auto report = sim.run();
  const auto& f = *sim.scene().find("fluid");
  double front = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Vec<3>& x = f.position()[i];
    front = std::max(front, x.x());
    // Not past the first wall layer (half a spacing outside the inner box).
    const double m = 0.5 * dx;
    EXPECT_TRUE(x.x() > -m && x.x() < 0.3 + m && x.y() > -m && x.y() < 0.02857 + m && x.z() > -m)
        << "particle " << f.id()[i] << " escaped to " << x.transpose();
  }
  EXPECT_GT(front / a, 2.0);  // the column collapsed and the surge ran out
  const auto& b = report.summary["budget"];
  EXPECT_GT(b["dissipated"].get<double>(), 0.0);  // energy is lost, not created
  EXPECT_LT(b["end"]["total"].get<double>(), b["start"]["total"].get<double>());
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// A dam break into a polyline basin: a step with two convex corners, a ramp and two concave
// corners. No fluid particle may end up on the solid side of the line.
Json polyline_scene() {
  return Json::parse(R"({
    "spacing": 0.005,
    "domain": {"min": [-0.05, -0.05], "max": [0.66, 1.6]},
    "time": {"end": 0.6},
    "output": {"interval": 0.1},
    "sets": {
      "fluid": {"density": 1000, "blocks": [{"min": [0, 0], "max": [0.12, 0.24]}]},
      "walls": {"density": 1000, "polylines": [{"points": [[0, 1.5], [0, 0], [0.25, 0],
          [0.25, 0.04], [0.32, 0.04], [0.32, 0], [0.45, 0], [0.6, 0.1], [0.6, 1.5]]}]}
    },
    "modules": {"sph": {"wcsph": {}}}
  })");
}

Polyline basin_line(const Json& doc) {
  std::vector<Vec<2>> pts;
  for (const auto& p : doc["sets"]["walls"]["polylines"][0]["points"])
    pts.emplace_back(p[0].get<double>(), p[1].get<double>());
  return Polyline(pts, true);
}

TEST(PolylineWalls, NoLeakThroughCornersOrSlopes) {
  const Json doc = polyline_scene();
  const Registry& reg = modules::registry();
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  const Polyline line = basin_line(doc);
  // Walls cover the convex corners of the step.
  const auto& w = *sim.scene().find("walls");
  for (const Vec<2>& corner : {Vec<2>(0.25, 0.04), Vec<2>(0.32, 0.04)}) {
    int near = 0;
    for (const auto& x : w.position())
      near += (x - corner).norm() < 0.008;
    EXPECT_GE(near, 2) << corner.transpose();
  }
  // A particle centre may graze the line by a fraction of a spacing at a corner (the wall surface
  // is resolved to its particles, half a spacing inside); leaking is getting past the first wall
  // layer, at half a spacing depth.
  double max_x = 0, max_depth = -1;
  sim.after_step = [&](const Scene<2>& sc) {
    const auto& f = *sc.find("fluid");
    for (const auto& x : f.position()) {
      const auto c = line.closest(x);
      if (!c.beyond_end) max_depth = std::max(max_depth, c.depth);
      max_x = std::max(max_x, x.x());
    }
  };
  sim.run();
  const double dx = doc["spacing"].get<double>();
  std::cout << "polyline basin: deepest fluid particle " << max_depth / dx << " dx into the wall\n";
  EXPECT_LT(max_depth, 0.5 * dx);
  EXPECT_GT(max_x, 0.45);  // the surge passed the step and reached the ramp
}

TEST(PolylineWalls, OtherSetsAreClippedAgainstTheLine) {
  Json doc = polyline_scene();
  doc["sets"]["fluid"]["blocks"][0] = Json::parse(R"({"min": [0, 0], "max": [0.6, 0.1]})");
  const Registry& reg = modules::registry();
  auto sc = build_scene<2>(resolve_config(doc, reg), reg);
  const Polyline line = basin_line(doc);
  const auto& f = *sc->find("fluid");
  ASSERT_GT(f.size(), 1000u);
  for (const auto& x : f.position())
    EXPECT_LT(line.closest(x).depth, -0.49 * 0.005) << x.transpose();
}

TEST(PolylineWalls, PolylinesAre2DOnly) {
  Json doc = load_shipped("dam_break.json");
  apply_override(doc, "/dimension=3");
  apply_override(doc, "/gravity=[0,0,-9.81]");
  apply_override(doc, "/domain={\"min\":[-1,-1,-1],\"max\":[1,1,1]}");
  apply_override(doc, "/sets/fluid/blocks/0={\"min\":[0,0,0],\"max\":[0.1,0.1,0.1]}");
  apply_override(doc, "/sets/walls/tanks=[]");
  apply_override(doc, "/sets/walls/polylines=[{\"points\":[[0,0,0],[1,0,0]]}]");
  try {
    const Registry& reg = modules::registry();
    build_scene<3>(resolve_config(doc, reg), reg);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where(), "/sets/walls/polylines/0");
  }
}

TEST(SphConfig, WallLayersMustCoverTheKernel) {
  Json doc = load_shipped("dam_break.json");
  apply_override(doc, "/sets/walls/layers=2");
  try {
    resolve_config(doc, modules::registry());
    build_scene<2>(resolve_config(doc, modules::registry()), modules::registry());
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where(), "/sets/walls/layers");
  }
}

// The float pair terms hold for spacings of 1e-6 to 1e4 m; outside, the scene is refused.
TEST(SphConfig, SpacingOutsideTheFloatRangeIsRefused) {
  for (const double dx : {1e-7, 2e4}) {
    Json doc = load_shipped("ballistic.json");
    const std::string l = Json(100 * dx).dump(), b = Json(10 * dx).dump();
    apply_override(doc, "/spacing=" + Json(dx).dump());
    apply_override(doc, "/domain={\"min\":[-" + l + ",-" + l + "],\"max\":[" + l + "," + l + "]}");
    apply_override(doc, "/sets/fluid/blocks=[{\"min\":[0,0],\"max\":[" + b + "," + b + "]}]");
    apply_override(doc, "/modules={\"sph\":{\"wcsph\":{\"c0\":20}}}");
    try {
      build_scene<2>(resolve_config(doc, modules::registry()), modules::registry());
      FAIL() << dx;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.where(), "/spacing") << dx;
      EXPECT_NE(std::string(e.what()).find("float"), std::string::npos) << e.what();
    }
  }
}

// A fixed /time/dt: every step takes it (the output times fall on whole steps here), and a fixed
// step above the guard times the acoustic limit stops at once, naming the module and the remedy.
TEST(FixedStep, EveryStepTakesItAndTheGuardStopsAnUnstableOne) {
  const Registry& reg = modules::registry();
  auto make = [&](const std::string& dt) {
    Json doc = load_shipped("dam_break.json");
    apply_override(doc, "/spacing=0.0028575");  // a/20: h / c0 = 2.5e-4 s
    apply_override(doc, "/time/end=0.02");
    apply_override(doc, "/time/dt=" + dt);
    return build_scene<2>(resolve_config(doc, reg), reg);
  };
  Simulation<2> ok(make("5e-5"), {});  // 0.2 h / c0
  const Json s = ok.run().summary;
  EXPECT_NEAR(s["dt_s"]["max"].get<double>(), 5e-5, 1e-15);  // landing on an output time
  EXPECT_NEAR(s["dt_s"]["min"].get<double>(), 5e-5, 1e-9);
  EXPECT_NEAR(s["steps"].get<double>(), 400, 4);
  EXPECT_EQ(s["dt_s"]["binding_steps"]["/time/dt"].get<long long>(), s["steps"].get<long long>());

  Simulation<2> bad(make("1.5e-4"), {});  // 0.6 h / c0: above the guard (0.4 x the limit)
  try {
    bad.run();
    FAIL() << "a fixed step twice the acoustic limit ran";
  } catch (const RunError& e) {
    EXPECT_EQ(e.module(), "sph/wcsph");
    EXPECT_EQ(e.step, 1);
    EXPECT_NE(std::string(e.what()).find("/time/dt_guard"), std::string::npos) << e.what();
  }
}

// The pairing instability: the paper's cubic spline at h/dx = 1.3 pairs the particles of a tank at
// rest within about a second (measured: 55 % by 1.5 s, docs/stability.md) and the run-time guard
// stops it, naming the remedy; Wendland C2 (the default) keeps every particle apart.
TEST(Pairing, CubicSplineIsStoppedWendlandStaysApart) {
  const Registry& reg = modules::registry();
  auto make = [&](const std::string& kernel) {
    Json doc = load_shipped("hydrostatic.json");
    apply_override(doc, "/time/end=2");
    apply_override(doc, "/kernel=\"" + kernel + "\"");
    return build_scene<2>(resolve_config(doc, reg), reg);
  };
  Simulation<2> cubic(make("cubic_spline"), {});
  try {
    cubic.run();
    FAIL() << "the cubic spline ran 2 s in a still tank without pairing";
  } catch (const RunError& e) {
    EXPECT_EQ(e.module(), "sph/wcsph");
    EXPECT_NE(std::string(e.what()).find("pairing"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("wendland_c2"), std::string::npos) << e.what();
    EXPECT_GT(e.time, 0.2);  // not at the start: the lattice is regular then
  }
  Simulation<2> wendland(make("wendland_c2"), {});
  const Json s = wendland.run().summary;
  EXPECT_LT(s["modules"]["sph/wcsph"]["max_paired_fraction"].get<double>(), 0.01);
  EXPECT_LT(s["modules"]["sph/wcsph"]["max_mach"].get<double>(), 0.1);  // water at rest
}

// A speed of sound too low for the depth compresses the water at rest beyond the density limit:
// refused before the first step, with the c0 needed.
TEST(Pairing, SoundSpeedTooLowForTheDepthIsRefused) {
  Json doc = load_shipped("hydrostatic.json");  // 0.3 m deep: c0 must exceed 1.976 m/s
  apply_override(doc, "/modules/sph/wcsph/c0=1.5");
  const Registry& reg = modules::registry();
  try {
    build_scene<2>(resolve_config(doc, reg), reg);
    FAIL() << "c0 = 1.5 m/s accepted for 0.3 m of water";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where(), "/modules/sph/wcsph/c0");
    EXPECT_NE(std::string(e.what()).find("1.976"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace upm::test
