// dem/hertz_mindlin against Chung & Ooi (2011) tests 1-3 (tests/reference/), and the
// calibrated restitution.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "engine/simulation.hpp"
#include "modules/dem/hertz_mindlin.hpp"
#include "test_support.hpp"

namespace upm::test {
namespace {

using schema::Json;

struct Impact {
  double delta_max = 0, f_max = 0, contact_time = 0, rebound = 0;
  double momentum = 0, momentum_scale = 1;  // two unequal spheres: the total after, a scale
};

// One sphere (or two) in 3D, no gravity; `wall`: a rigid floor at z = 0 under the first sphere.
// R2 > 0: the second sphere has radius R2, in its own set ("slide", its own /sets/slide/spacing),
// and the two approach with zero total momentum.
Impact run_impact(double E, double nu, double rho, double R, double speed, bool wall,
                  double restitution, double R2 = 0) {
  const double gap = 0.02 * R;
  Json doc = {{"dimension", 3},
              {"spacing", 2 * R},
              {"gravity", {0.0, 0.0, 0.0}},
              {"domain", {{"min", {-20 * R, -20 * R, -20 * R}}, {"max", {20 * R, 20 * R, 20 * R}}}},
              {"output", {{"interval", 1.0}}},
              {"sets", Json::object()},
              {"modules",
               {{"dem",
                 {{"hertz_mindlin",
                   {{"materials",
                     {{"grains", {{"youngs_modulus", E}, {"poisson", nu}, {"mass", "sphere"}}},
                      {"walls", {{"rigid", true}}}}},
                    {"interactions", Json::array()}}}}}}}};
  Json points = Json::array();
  const double approach = wall ? speed : 0.5 * speed;
  double travel = 0;
  if (wall) {
    points.push_back({{"position", {0.0, 0.0, R + gap}}, {"velocity", {0.0, 0.0, -speed}}});
    doc["sets"]["walls"] = {
        {"density", 1000.0},
        {"tanks", {{{"min", {-10 * R, -10 * R, 0.0}}, {"max", {10 * R, 10 * R, 10 * R}}}}}};
    doc["modules"]["dem"]["hertz_mindlin"]["interactions"].push_back(
        {{"sets", {"grains", "walls"}}, {"friction", 0.0}, {"restitution", restitution}});
    travel = gap / speed;
  } else if (R2 > 0) {
    const double w1 = std::pow(R2, 3) / (std::pow(R, 3) + std::pow(R2, 3));  // m2 / (m1 + m2)
    points.push_back({{"position", {-R - gap, 0.0, 0.0}}, {"velocity", {w1 * speed, 0.0, 0.0}}});
    doc["sets"]["slide"] = {
        {"density", rho},
        {"spacing", 2 * R2},
        {"points",
         {{{"position", {R2 + gap, 0.0, 0.0}}, {"velocity", {(w1 - 1) * speed, 0.0, 0.0}}}}}};
    doc["modules"]["dem"]["hertz_mindlin"]["materials"]["slide"] = {
        {"youngs_modulus", E}, {"poisson", nu}, {"mass", "sphere"}};
    doc["modules"]["dem"]["hertz_mindlin"]["interactions"].push_back(
        {{"sets", {"grains", "slide"}}, {"friction", 0.0}, {"restitution", restitution}});
    doc["modules"]["dem"]["hertz_mindlin"]["interactions"].push_back(
        {{"sets", {"slide", "slide"}}, {"friction", 0.0}, {"restitution", restitution}});
    travel = 2 * gap / speed;
  } else {
    points.push_back({{"position", {-R - gap, 0.0, 0.0}}, {"velocity", {approach, 0.0, 0.0}}});
    points.push_back({{"position", {R + gap, 0.0, 0.0}}, {"velocity", {-approach, 0.0, 0.0}}});
    travel = 2 * gap / speed;
  }
  doc["modules"]["dem"]["hertz_mindlin"]["interactions"].push_back(
      {{"sets", {"grains", "grains"}}, {"friction", 0.0}, {"restitution", restitution}});
  doc["sets"]["grains"] = {{"density", rho}, {"points", points}};
  // End well after the contact: closed-form t_c plus the approach, twice over.
  const double m = rho * std::numbers::pi / 6 * std::pow(2 * R, 3);
  const double m2 = rho * std::numbers::pi / 6 * std::pow(2 * (R2 > 0 ? R2 : R), 3);
  const double m_star = wall ? m : m * m2 / (m + m2);
  const double E_star = wall ? E / (1 - nu * nu) : E / (2 * (1 - nu * nu));
  const double R_star = wall ? R : R * (R2 > 0 ? R2 : R) / (R + (R2 > 0 ? R2 : R));
  const double tc = 2.868 * std::pow(m_star * m_star / (R_star * E_star * E_star * speed), 0.2);
  doc["time"] = {{"end", 2 * (travel + tc)}, {"cfl", 0.004}, {"dt_max", tc / 2000}};

  const Registry& reg = modules::registry();
  Simulation<3> sim(build_scene<3>(resolve_config(doc, reg), reg), {});
  Impact out;
  double prev_delta = -1, prev_t = 0, t_in = -1, t_out = -1;
  sim.after_step = [&](const Scene<3>& sc) {
    const auto& g = *sc.find("grains");
    double delta;
    std::size_t k = 0;
    if (wall) {
      delta = R - g.position()[0].z();
    } else if (R2 > 0) {
      delta = R + R2 - (sc.find("slide")->position()[0] - g.position()[0]).norm();
    } else {
      delta = 2 * R - (g.position()[1] - g.position()[0]).norm();
      k = g.position()[0].x() < g.position()[1].x() ? 0 : 1;
    }
    const auto& acc = g.get<Vec<3>>("dem_acceleration");
    out.delta_max = std::max(out.delta_max, delta);
    out.f_max = std::max(out.f_max, g.mass()[k] * acc[k].norm());
    if (prev_delta <= 0 && delta > 0 && t_in < 0)
      t_in = prev_t + (sc.time - prev_t) * (-prev_delta) / (delta - prev_delta);
    if (prev_delta > 0 && delta <= 0 && t_in >= 0 && t_out < 0)
      t_out = prev_t + (sc.time - prev_t) * prev_delta / (prev_delta - delta);
    prev_delta = delta;
    prev_t = sc.time;
  };
  sim.run();
  const auto& g = *sim.scene().find("grains");
  out.contact_time = t_out - t_in;
  if (R2 > 0) {
    const auto& s = *sim.scene().find("slide");
    out.rebound = (s.velocity()[0].x() - g.velocity()[0].x()) / speed;
    out.momentum = g.mass()[0] * g.velocity()[0].x() + s.mass()[0] * s.velocity()[0].x();
    out.momentum_scale = g.mass()[0] * speed;
  } else {
    out.rebound =
        wall ? g.velocity()[0].z() / speed : (g.velocity()[1].x() - g.velocity()[0].x()) / speed;
  }
  return out;
}

TEST(ChungOoi, Tests1And2ElasticNormalImpact) {
  const auto rows = read_reference("chung_ooi_2011_normal_impact.csv");
  ASSERT_EQ(rows.size(), 4u);
  // Columns: test, material (text, read as NaN), E, nu, rho, R, v, delta_max um, F_max kN, t_c us.
  for (const auto& row : rows) {
    const int test = static_cast<int>(row[0]);
    const Impact r = run_impact(row[2], row[3], row[4], row[5], row[6], test == 2, 1.0);
    SCOPED_TRACE("test " + std::to_string(test) + ", E = " + std::to_string(row[2]));
    std::cout << "Chung & Ooi test " << test << " E " << row[2] << ": delta_max "
              << r.delta_max * 1e6 << " um (" << row[7] << "), F_max " << r.f_max / 1e3 << " kN ("
              << row[8] << "), t_c " << r.contact_time * 1e6 << " us (" << row[9] << "), rebound "
              << r.rebound << "\n";
    EXPECT_NEAR(r.delta_max * 1e6, row[7], 0.01 * row[7]);     // 1 %
    EXPECT_NEAR(r.f_max / 1e3, row[8], 0.01 * row[8]);         // 1 %
    EXPECT_NEAR(r.contact_time * 1e6, row[9], 0.02 * row[9]);  // 2 %
    EXPECT_NEAR(r.rebound, 1.0, 0.01);                         // elastic
  }
}

TEST(ChungOoi, Test3RestitutionEqualsInput) {
  // Aluminium oxide and cast iron, R = 2.5 mm, 3.9 m/s onto a rigid wall.
  const std::vector<std::array<double, 3>> materials = {{3.8e11, 0.23, 4000}, {1.0e11, 0.25, 7000}};
  for (const auto& mat : materials)
    for (const double e : {0.2, 0.4, 0.6, 0.8, 1.0}) {
      const Impact r = run_impact(mat[0], mat[1], mat[2], 0.0025, 3.9, true, e);
      std::cout << "Chung & Ooi test 3 E " << mat[0] << " e = " << e << ": measured " << r.rebound
                << "\n";
      EXPECT_NEAR(r.rebound, e, 0.01 * e) << "E " << mat[0] << " e " << e;
    }
}

// Spheres of unequal size (each set its own spacing): Hertz's law with the reduced radius R* =
// R1 R2 / (R1 + R2) and mass m* gives the closed-form contact time, and the restitution holds.
TEST(UnequalSpheres, ContactTimeFollowsTheReducedRadiusAndRestitutionHolds) {
  const double E = 7e10, nu = 0.3, rho = 2700, R = 0.005, v = 1.0;
  for (const double ratio : {2.0, 4.0}) {
    const double R2 = ratio * R;
    const double m1 = rho * std::numbers::pi / 6 * std::pow(2 * R, 3);
    const double m2 = rho * std::numbers::pi / 6 * std::pow(2 * R2, 3);
    const double m_star = m1 * m2 / (m1 + m2), R_star = R * R2 / (R + R2);
    const double E_star = E / (2 * (1 - nu * nu));
    const double tc = 2.868 * std::pow(m_star * m_star / (R_star * E_star * E_star * v), 0.2);
    const double delta = std::pow(15 * m_star * v * v / (16 * E_star * std::sqrt(R_star)), 0.4);
    for (const double e : {1.0, 0.5}) {
      SCOPED_TRACE("R2 / R1 = " + std::to_string(ratio) + ", e = " + std::to_string(e));
      const Impact r = run_impact(E, nu, rho, R, v, false, e, R2);
      std::cout << "unequal spheres R2/R1 " << ratio << " e " << e << ": t_c "
                << r.contact_time * 1e6 << " us (Hertz " << tc * 1e6 << "), delta_max "
                << r.delta_max * 1e6 << " um (" << delta * 1e6 << "), rebound " << r.rebound
                << "\n";
      if (e == 1.0) {
        EXPECT_NEAR(r.contact_time, tc, 0.02 * tc);     // 2 %, as Chung & Ooi's
        EXPECT_NEAR(r.delta_max, delta, 0.01 * delta);  // 1 %
      }
      EXPECT_NEAR(r.rebound, e, 0.01 * e);
      EXPECT_NEAR(r.momentum, 0.0, 1e-12 * r.momentum_scale);  // pair forces: round-off
    }
  }
}

TEST(Restitution, CalibrationInvertsTheClippedLaw) {
  for (const double e : {0.05, 0.2, 0.25, 0.5, 0.9, 0.99}) {
    const double beta = dem::beta_for_restitution(e);
    EXPECT_LT(beta, 0.0);
    EXPECT_NEAR(dem::restitution_for_beta(beta), e, 1e-6);
  }
  EXPECT_EQ(dem::beta_for_restitution(1.0), 0.0);
  EXPECT_NEAR(dem::restitution_for_beta(0.0), 1.0, 1e-6);
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// A DEM scene of single grains over a rigid floor (a tank from z = 0), friction mu, restitution e.
Json grain_scene(int dim, double R, double mu, double e, const Json& points, double end,
                 double gz) {
  const double L = 50 * R;
  Json lo = dim == 2 ? Json{-L, -L} : Json{-L, -L, -L};
  Json hi = dim == 2 ? Json{L, L} : Json{L, L, L};
  Json tlo = dim == 2 ? Json{-0.8 * L, 0.0} : Json{-0.8 * L, -0.8 * L, 0.0};
  Json thi = dim == 2 ? Json{0.8 * L, 0.8 * L} : Json{0.8 * L, 0.8 * L, 0.8 * L};
  Json g = dim == 2 ? Json{0.0, gz} : Json{0.0, 0.0, gz};
  return {{"dimension", dim},
          {"spacing", 2 * R},
          {"gravity", g},
          {"domain", {{"min", lo}, {"max", hi}}},
          {"time", {{"end", end}, {"cfl", 0.02}}},
          {"output", {{"interval", end}}},
          {"sets",
           {{"grains", {{"density", 2500.0}, {"points", points}}},
            {"walls", {{"density", 1000.0}, {"tanks", {{{"min", tlo}, {"max", thi}}}}}}}},
          {"modules",
           {{"dem",
             {{"hertz_mindlin",
               {{"materials",
                 {{"grains", {{"youngs_modulus", 1e8}, {"poisson", 0.3}}},
                  {"walls", {{"rigid", true}}}}},
                {"interactions",
                 {{{"sets", {"grains", "walls"}}, {"friction", mu}, {"restitution", e}},
                  {{"sets", {"grains", "grains"}}, {"friction", mu}, {"restitution", e}}}}}}}}}}};
}

// Least-squares slope of v(t) over t0 <= t <= t1.
inline double slope(const std::vector<std::pair<double, double>>& v, double t0, double t1) {
  double st = 0, sv = 0, stt = 0, stv = 0, n = 0;
  for (const auto& [t, y] : v)
    if (t >= t0 && t <= t1) st += t, sv += y, stt += t * t, stv += t * y, n += 1;
  return (n * stv - st * sv) / (n * stt - st * st);
}

template <int D>
std::unique_ptr<Simulation<D>> make_sim(const Json& doc) {
  const Registry& reg = modules::registry();
  return std::make_unique<Simulation<D>>(build_scene<D>(resolve_config(doc, reg), reg),
                                         RunOptions{});
}

// A set on its own, coarser lattice (/sets/grains/spacing three times /spacing, more than the
// water's neighbour cell of 2.6 spacings, so the contacts need the wider stencil): its particles
// are its pitch's cells (mass rho d^2 in 2D) and contact as grains of that diameter, each other at
// d and the floor at d / 2; a 2 x 4 stack on the floor comes to rest at those heights.
TEST(UnequalSpheres, CoarserSetFillsAtItsPitchAndRestsAtItsRadius) {
  const double R = 0.005, d = 6 * R;  // the scene's spacing 2 R, the grains' d
  Json doc = grain_scene(2, R, 0.3, 0.5, Json::array(), 0.3, -9.81);
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["spacing"] = d;
  doc["sets"]["grains"]["blocks"] = {{{"min", {-2 * d, 0.001}}, {"max", {2 * d, 0.001 + 2 * d}}}};
  auto sim = make_sim<2>(doc);
  const auto& g = *sim->scene().find("grains");
  ASSERT_EQ(g.size(), 8u);
  for (std::size_t i = 0; i < g.size(); ++i)
    EXPECT_DOUBLE_EQ(g.mass()[i], 2500.0 * d * d);
  sim->run();
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double z = g.position()[i].y();
    const double expect = z < d ? 0.5 * d : 1.5 * d;  // on the floor, or on a grain
    // The Hertz overlaps under this load are about 1e-3 of the radius.
    EXPECT_NEAR(z, expect, 0.01 * 0.5 * d) << "grain " << g.id()[i];
    EXPECT_LT(g.velocity()[i].norm(), 1e-3);
  }
}

// The scene is refused with a ConfigError that names the pointer.
template <int D>
void expect_refused(const Json& doc, const std::string& pointer, const std::string& what) {
  try {
    make_sim<D>(doc);
    ADD_FAILURE() << what << " was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(pointer), std::string::npos) << e.what();
  }
}

// Oblique impact on a wall in the gross-sliding range, against rigid-body impulse theory:
// v_n' = e v_n, v_t' = v_t - mu (1 + e) v_n, w' = (5/2) mu (1 + e) v_n / R (I = 2/5 m R^2).
TEST(ObliqueImpact, GrossSlidingMatchesImpulseTheory) {
  const double R = 0.005, v = 1.0, mu = 0.1, e = 0.5;
  for (const double deg : {45.0, 60.0, 75.0}) {  // sliding throughout: tan > 3.5 mu (1 + e)
    const double th = deg * std::numbers::pi / 180;
    const double vn = v * std::cos(th), vt = v * std::sin(th);
    Json pts = Json::array({{{"position", {0.0, 0.0, 1.01 * R}}, {"velocity", {vt, 0.0, -vn}}}});
    auto sim = make_sim<3>(grain_scene(3, R, mu, e, pts, 0.02 * R / vn + 2e-3, 0.0));
    sim->run();
    const auto& g = *sim->scene().find("grains");
    const Vec<3> v1 = g.velocity()[0];
    const double w1 = (*g.angular_velocity)[0].y();
    const double vt_expected = vt - mu * (1 + e) * vn, w_expected = 2.5 * mu * (1 + e) * vn / R;
    std::cout << "oblique " << deg << " deg: v_n' " << v1.z() << " (" << e * vn << "), v_t' "
              << v1.x() << " (" << vt_expected << "), spin " << w1 << " (" << w_expected
              << "), rebound angle " << std::atan2(v1.x(), v1.z()) * 180 / std::numbers::pi
              << " deg (" << std::atan2(vt_expected, e * vn) * 180 / std::numbers::pi << ")\n";
    EXPECT_NEAR(v1.z(), e * vn, 0.01 * e * vn);
    EXPECT_NEAR(v1.x(), vt_expected, 0.01 * vt_expected);  // tangential restitution
    EXPECT_NEAR(std::abs(w1), w_expected, 0.01 * w_expected);
    EXPECT_NEAR(std::atan2(v1.x(), v1.z()), std::atan2(vt_expected, e * vn), 0.01);
  }
}

// A spinning disk set down on a frictional floor ends rolling without slipping at
// v = w0 R I / (I + m R^2) = (2/7) w0 R for I = (2/5) m R^2.
TEST(SpinningDisk, EndsRollingAtTheRigidBodySpeed) {
  const double R = 0.01, w0 = 20.0, mu = 0.3, g = 9.81;
  Json pts = Json::array({{{"position", {0.0, 0.999 * R}}, {"velocity", {0.0, 0.0}}}});
  const double slip_time = (2.0 / 7.0) * w0 * R / (mu * g);
  auto sim = make_sim<2>(grain_scene(2, R, mu, 0.5, pts, 3 * slip_time + 0.05, -g));
  auto& grains = *sim->scene().find("grains");
  (*grains.angular_velocity)[0][0] = w0;
  sim->run();
  const double v = grains.velocity()[0].x(), w = (*grains.angular_velocity)[0][0];
  std::cout << "spinning disk: v " << v << " (" << -2.0 / 7.0 * w0 * R << "), w R " << w * R
            << "\n";
  EXPECT_NEAR(v, -2.0 / 7.0 * w0 * R, 0.01 * 2.0 / 7.0 * w0 * R);
  EXPECT_NEAR(v, -w * R, 0.01 * std::abs(v));  // rolling without slipping
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// A rigid block (clump of 10 x 4 grains) on a frictional floor, gravity tilted by the incline
// angle: sticks below atan(mu), slides above with a = g (sin a - mu cos a).
struct BlockResult {
  double displacement, acceleration, angle;
};

BlockResult block_on_incline(double deg, double mu) {
  const double R = 0.005, g = 9.81, a = deg * std::numbers::pi / 180;
  Json doc = grain_scene(2, R, mu, 0.5, Json::array(), 0.35, -g);
  doc["gravity"] = {g * std::sin(a), -g * std::cos(a)};
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["blocks"] = {{{"min", {-0.18, 0.0}}, {"max", {-0.08, 0.04}}}};
  doc["sets"]["grains"]["rigid"] = Json::object();
  doc["time"]["cfl"] = 0.05;
  auto sim = make_sim<2>(doc);
  std::vector<std::pair<double, double>> vx;
  double x0 = 0;
  sim->after_step = [&](const Scene<2>& sc) {
    const auto& b = sc.find("grains")->rigid;
    if (sc.step == 0) x0 = b.X.x();
    vx.emplace_back(sc.time, b.V.x());
  };
  sim->run();
  const auto& b = sim->scene().find("grains")->rigid;
  // v_x(t) after the contacts settle.
  return {b.X.x() - x0, slope(vx, 0.1, 1e9), b.angle};
}

TEST(BlockOnIncline, SticksBelowTheFrictionAngle) {
  const auto r = block_on_incline(20.0, 0.5);  // atan(0.5) = 26.6 deg
  std::cout << "block at 20 deg, mu 0.5: displacement " << r.displacement << " m, angle " << r.angle
            << " rad\n";
  EXPECT_LT(std::abs(r.displacement), 1e-4);  // elastic creep of the contacts only
  EXPECT_LT(std::abs(r.angle), 1e-3);
}

TEST(BlockOnIncline, SlidesAboveWithCoulombAcceleration) {
  for (const double deg : {35.0, 45.0}) {
    const auto r = block_on_incline(deg, 0.5);
    const double a = deg * std::numbers::pi / 180;
    const double expected = 9.81 * (std::sin(a) - 0.5 * std::cos(a));
    std::cout << "block at " << deg << " deg, mu 0.5: acceleration " << r.acceleration << " ("
              << expected << ")\n";
    EXPECT_NEAR(r.acceleration, expected, 0.01 * expected);
    EXPECT_LT(std::abs(r.angle), 1e-2);  // it slides flat, without tipping
  }
}

// A non-rotating clump falling 1.3 cm onto the floor: its contact limit is set by the grains
// of its bottom face (the only ones that can touch the floor; the side walls are out of its
// reach), not by its whole surface, and at the default cfl that step resolves the impact: the
// rebound speed agrees with a run at a ten times smaller step.
struct Drop {
  double dt, v_in, v_out;
};

Drop drop_block(double height, double cfl) {
  const double R = 0.005;
  Json doc = grain_scene(2, R, 0.3, 0.5, Json::array(), 0.09, -9.81);
  erase_key(doc["sets"]["grains"], "points");
  // A lattice whose origin is not the domain's (a block's corner off the multiples of dx).
  doc["sets"]["grains"]["blocks"] = {{{"min", {-0.097, 0.013}}, {"max", {0.103, 0.013 + height}}}};
  doc["sets"]["grains"]["rigid"] = {{"translation", "vertical"}, {"rotation", false}};
  doc["domain"]["max"][1] = 0.6;  // room for the tallest block
  doc["time"]["cfl"] = cfl;
  auto sim = make_sim<2>(doc);
  Drop r{0, 0, 0};
  sim->after_step = [&](const Scene<2>& sc) {
    const double v = sc.find("grains")->rigid.V.y();
    r.dt = std::max(r.dt, sc.dt);  // the last step may be shortened to end on time
    r.v_in = std::min(r.v_in, v);
    if (r.v_in < 0) r.v_out = std::max(r.v_out, v);
  };
  sim->run();
  return r;
}

TEST(ClumpContactLimit, ScalesByTheFaceThatCanTouch) {
  // 20 grains wide, 4 or 16 high: the same 20 bottom grains (and the tank's 4 vertices) can
  // touch, so the limit grows as sqrt(mass): a factor 2. Counting the whole surface (44 and 68
  // grains) would give 1.61.
  const Drop low = drop_block(0.04, 0.2), tall = drop_block(0.16, 0.2);
  std::cout << "dt " << low.dt << " / " << tall.dt << " s\n";
  EXPECT_NEAR(tall.dt / low.dt, 2.0, 1e-9);
  // Up to 48 grains high: mass per bottom spring 40 grains', about that of the Scott Russell box
  // (3 480 / 64): a heavier clump presses its springs deeper, where Hertz contacts are stiffer.
  for (const double height : {0.04, 0.16, 0.48}) {
    const Drop a = drop_block(height, 0.2), b = drop_block(height, 0.02);
    std::cout << "height " << height << " m: impact " << a.v_in << " m/s, rebound " << a.v_out
              << " (cfl 0.2) / " << b.v_out << " (cfl 0.02) m/s\n";
    EXPECT_LT(a.v_out, -a.v_in);  // no energy gained in the impact
    EXPECT_NEAR(a.v_out, b.v_out, 0.03 * b.v_out);
  }
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// A grain resting on the vertex between two collinear polyline segments carries one contact,
// like a grain on a segment's interior: the same equilibrium overlap.
TEST(DemWalls, VertexContactIsNotCountedTwice) {
  const double R = 0.005;
  auto settle = [&](double x) {
    Json doc = grain_scene(2, R, 0.3, 0.2, Json::array(), 0.3, -9.81);
    doc["sets"]["walls"] = {{"density", 1000.0},
                            {"polylines", {{{"points", {{-0.2, 0.0}, {0.0, 0.0}, {0.2, 0.0}}}}}}};
    doc["sets"]["grains"]["points"] = {{{"position", {x, R}}}};
    auto sim = make_sim<2>(doc);
    sim->run();
    return R - sim->scene().find("grains")->position()[0].y();
  };
  const double on_vertex = settle(0.0), on_face = settle(0.1);
  std::cout << "overlap on a vertex " << on_vertex << " m, on a face " << on_face << " m\n";
  EXPECT_GT(on_face, 0.0);
  EXPECT_NEAR(on_vertex, on_face, 1e-3 * on_face);
}

// configs/granular_collapse.json as shipped: stable, at rest at the end, inside the tank.
TEST(GranularCollapse, RunsStableToRest) {
  const Registry& reg = modules::registry();
  Simulation<2> sim(
      build_scene<2>(resolve_config(load_shipped("granular_collapse.json"), reg), reg), {});
  const auto report = sim.run();
  const auto& g = *sim.scene().find("grains");
  double runout = 0, top = 0;
  std::vector<double> xs;
  for (const auto& x : g.position()) {
    EXPECT_TRUE(x.x() > 0 && x.x() < 1.5 && x.y() > 0) << x.transpose();
    runout = std::max(runout, x.x() + 0.0025);
    top = std::max(top, x.y() + 0.0025);
    xs.push_back(x.x() + 0.0025);
  }
  std::sort(xs.begin(), xs.end());
  const double front99 = xs[xs.size() * 99 / 100];  // the deposit, without lone rolling grains
  std::cout << "granular collapse: 99 % of the grains within x = " << front99 << " m\n";
  const auto& b = report.summary["budget"];
  const double released =
      b["start"]["potential"].get<double>() - b["end"]["potential"].get<double>();
  std::cout << "granular collapse: run-out " << runout << " m (initial width 0.2 m, height 0.4 m), "
            << "final height " << top << " m, kinetic energy at the end "
            << b["end"]["kinetic"].get<double>() << " J/m of " << released
            << " J/m released, contacts per particle "
            << report.summary["contacts_per_particle"].get<double>() << "\n";
  EXPECT_GT(released, 0.0);
  EXPECT_LT(b["end"]["kinetic"].get<double>(), 1e-3 * released);  // at rest
  EXPECT_GT(runout, 0.3);                                         // it collapsed and spread
  EXPECT_LT(top, 0.4);
  EXPECT_GT(report.summary["contacts_per_particle"].get<double>(), 1.5);
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// The side walls of a narrow flume (2D): a grain sliding on a frictionless floor carries its
// weight on one contact, so the walls slow it at mu_w (r / W) g until it stops, and it stays
// stopped (without the cap it would chatter about zero at a dt, 1e-6 m/s); the same with DEM
// sub-steps; a rigid clump is not slowed; 3D scenes are refused (they have their own walls).
TEST(SideWalls, SlidingGrainDeceleratesAtTheWallRateAndStops) {
  const double R = 0.005, g = 9.81, mu_w = 0.5, W = 0.1, v0 = 0.2;
  Json pts = Json::array({{{"position", {-0.1, 0.9999 * R}}, {"velocity", {v0, 0.0}}}});
  const double a = mu_w * R / W * g, t_stop = v0 / a;
  for (const int substeps : {1, 4}) {
    Json doc = grain_scene(2, R, 0.0, 0.5, pts, t_stop + 0.1, -g);
    doc["modules"]["dem"]["hertz_mindlin"]["side_walls"] = {{"width", W}, {"friction", mu_w}};
    doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = substeps;
    auto sim = make_sim<2>(doc);
    std::vector<std::pair<double, double>> vx;
    sim->after_step = [&](const Scene<2>& sc) {
      vx.emplace_back(sc.time, sc.find("grains")->velocity()[0].x());
    };
    sim->run();
    const auto& grains = *sim->scene().find("grains");
    const double decel = -slope(vx, 0.2 * t_stop, 0.8 * t_stop);
    std::cout << "side walls, " << substeps << " sub-steps: deceleration " << decel << " (" << a
              << "), final speed " << grains.velocity()[0].x() << ", spin "
              << (*grains.angular_velocity)[0][0] << "\n";
    EXPECT_NEAR(decel, a, 0.01 * a);
    EXPECT_LT(std::abs(grains.velocity()[0].x()), 1e-12 * v0);  // along the floor
    EXPECT_EQ((*grains.angular_velocity)[0][0], 0.0);           // no torque from the side walls
  }

  // A clump sliding on the frictionless floor keeps its speed; a free grain beside it (the
  // slide) is slowed. Without the free grain the side walls would do nothing: refused.
  Json doc = grain_scene(2, R, 0.0, 0.5, Json::array(), 0.2, -g);
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["blocks"] = {
      {{"min", {-0.1, 0.0}}, {"max", {-0.06, 0.02}}, {"velocity", {v0, 0.0}}}};
  doc["sets"]["grains"]["rigid"] = {{"translation", "free"}, {"rotation", false}};
  doc["modules"]["dem"]["hertz_mindlin"]["side_walls"] = {{"width", W}, {"friction", mu_w}};
  expect_refused<2>(doc, "/modules/dem/hertz_mindlin/side_walls",
                    "side walls in a scene of rigid clumps only");
  auto& hm = doc["modules"]["dem"]["hertz_mindlin"];
  doc["sets"]["slide"] = {{"density", 2500.0},
                          {"points", {{{"position", {0.1, 0.9999 * R}}, {"velocity", {v0, 0.0}}}}}};
  hm["materials"]["slide"] = {{"youngs_modulus", 1e8}, {"poisson", 0.3}};
  hm["interactions"].push_back(
      {{"sets", {"slide", "walls"}}, {"friction", 0.0}, {"restitution", 0.5}});
  hm["interactions"].push_back(
      {{"sets", {"slide", "grains"}}, {"friction", 0.0}, {"restitution", 0.5}});
  hm["interactions"].push_back(
      {{"sets", {"slide", "slide"}}, {"friction", 0.0}, {"restitution", 0.5}});
  auto clump = make_sim<2>(doc);
  clump->run();
  EXPECT_NEAR(clump->scene().find("grains")->rigid.V.x(), v0, 1e-9 * v0);
  EXPECT_NEAR(clump->scene().find("slide")->velocity()[0].x(), v0 - a * 0.2, 0.02 * a * 0.2);

  Json doc3 = grain_scene(3, R, 0.0, 0.5, Json::array({{{"position", {0.0, 0.0, R}}}}), 0.1, -g);
  doc3["modules"]["dem"]["hertz_mindlin"]["side_walls"] = {{"width", W}, {"friction", mu_w}};
  expect_refused<3>(doc3, "/modules/dem/hertz_mindlin/side_walls", "side walls in 3D");
}

// Rolling resistance: a sphere rolling on a floor decelerates at (5/7) mu_r g (I = 2/5 m R^2)
// and comes to rest.
TEST(RollingFriction, DeceleratesAtTheConstantTorqueRate) {
  const double R = 0.005, g = 9.81, mu_r = 0.1, v0 = 0.2;
  Json pts = Json::array({{{"position", {-0.1, 0.9999 * R}}, {"velocity", {v0, 0.0}}}});
  const double a = 5.0 / 7.0 * mu_r * g, t_stop = v0 / a;
  Json doc = grain_scene(2, R, 0.5, 0.5, pts, t_stop + 0.1, -g);
  for (auto& it : doc["modules"]["dem"]["hertz_mindlin"]["interactions"])
    it["rolling_friction"] = mu_r;
  auto sim = make_sim<2>(doc);
  auto& grains = *sim->scene().find("grains");
  (*grains.angular_velocity)[0][0] = -v0 / R;  // rolling
  std::vector<std::pair<double, double>> vx;
  sim->after_step = [&](const Scene<2>& sc) {
    vx.emplace_back(sc.time, sc.find("grains")->velocity()[0].x());
  };
  sim->run();
  const double decel = -slope(vx, 0.2 * t_stop, 0.8 * t_stop);  // the middle of the roll
  std::cout << "rolling friction: deceleration " << decel << " (" << a << "), final speed "
            << grains.velocity()[0].x() << "\n";
  EXPECT_NEAR(decel, a, 0.01 * a);
  EXPECT_LT(std::abs(grains.velocity()[0].x()), 1e-3 * v0);
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// 3D rolling resistance acts on the rolling part of the relative spin only: a sphere resting on the
// floor and spinning about the contact normal (twist) keeps its spin, which rolling resistance
// about every axis would stop within 0.4 R w0 / (mu_r g) = 0.02 s; spinning about a horizontal axis
// it is slowed down.
TEST(RollingFriction, Twist3DIsNotResisted) {
  const double R = 0.005, g = 9.81, mu_r = 0.1, w0 = 10.0, end = 0.05;
  auto spin_after = [&](const Vec<3>& axis) {
    Json pts = Json::array({{{"position", {0.0, 0.0, 0.9999 * R}}}});
    Json doc = grain_scene(3, R, 0.5, 0.5, pts, end, -g);
    for (auto& it : doc["modules"]["dem"]["hertz_mindlin"]["interactions"])
      it["rolling_friction"] = mu_r;
    auto sim = make_sim<3>(doc);
    auto& grains = *sim->scene().find("grains");
    (*grains.angular_velocity)[0] = w0 * axis;
    sim->run();
    return Vec<3>((*grains.angular_velocity)[0]);
  };
  const Vec<3> twist = spin_after(Vec<3>(0, 0, 1));
  EXPECT_NEAR(twist.z(), w0, 1e-9 * w0);
  EXPECT_NEAR(twist.head<2>().norm(), 0.0, 1e-9 * w0);
  const Vec<3> rolling = spin_after(Vec<3>(1, 0, 0));
  EXPECT_LT(std::abs(rolling.x()), 0.5 * w0) << rolling.transpose();
}

// A particle with more contacts than the history table holds stops the run, naming it; a packing
// within it reports its largest count.
TEST(DemGuards, ContactsBeyondTheTableStopTheRunAndTheLargestCountIsReported) {
  const double R = 0.005;
  // A centre disc with 11 discs on a ring at 1.1 R (overlapping it by 0.9 R each): 11 contacts
  // (and those of the ring with each other) beyond the 10 of the 2D table.
  Json pts = Json::array({{{"position", {0.0, 0.1}}}});
  for (int k = 0; k < 11; ++k) {
    const double a = 2 * std::numbers::pi * k / 11;
    pts.push_back({{"position", {1.1 * R * std::cos(a), 0.1 + 1.1 * R * std::sin(a)}}});
  }
  Json doc = grain_scene(2, R, 0.3, 0.5, pts, 0.01, 0.0);
  doc["modules"]["dem"]["hertz_mindlin"]["max_overlap"] = 1.0;  // not the overlap guard
  auto sim = make_sim<2>(doc);
  try {
    sim->run();
    FAIL() << "no error";
  } catch (const RunError& e) {
    EXPECT_EQ(e.module(), "dem/hertz_mindlin");
    EXPECT_EQ(e.particle(), 0);
    EXPECT_EQ(e.set, "grains");
    EXPECT_NE(std::string(e.what()).find("touches 11"), std::string::npos) << e.what();
  }
  // Three discs in a row, just touching: the middle one has 2 contacts.
  Json row = Json::array({{{"position", {-1.999 * R, 0.1}}},
                          {{"position", {0.0, 0.1}}},
                          {{"position", {1.999 * R, 0.1}}}});
  auto ok = make_sim<2>(grain_scene(2, R, 0.3, 0.5, row, 1e-4, 0.0));
  const Json summary = ok->run().summary;
  EXPECT_EQ(summary["max_contacts_per_particle"], 2) << summary.dump();
  EXPECT_EQ(summary["modules"]["dem/hertz_mindlin"]["contact_table_capacity"], 10);
}

// 3D: a rotating clump (4 x 4 x 2 grains) slides flat down a tilted floor at g (sin a - mu cos a),
// and a free spinning clump keeps its angular momentum and shape.
TEST(Clump3D, SlidesOnAnInclineWithRotationFree) {
  const double R = 0.005, g = 9.81, deg = 40, a = deg * std::numbers::pi / 180, mu = 0.5;
  Json doc = grain_scene(3, R, mu, 0.5, Json::array(), 0.3, -g);
  doc["gravity"] = {g * std::sin(a), 0.0, -g * std::cos(a)};
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["blocks"] = {{{"min", {-0.18, -0.02, 0.0}}, {"max", {-0.14, 0.02, 0.02}}}};
  doc["sets"]["grains"]["rigid"] = Json::object();
  doc["time"]["cfl"] = 0.05;
  auto sim = make_sim<3>(doc);
  std::vector<std::pair<double, double>> vx;
  sim->after_step = [&](const Scene<3>& sc) {
    vx.emplace_back(sc.time, sc.find("grains")->rigid.V.x());
  };
  sim->run();
  const double accel = slope(vx, 0.1, 1e9);
  const double expected = g * (std::sin(a) - mu * std::cos(a));
  const auto& b = sim->scene().find("grains")->rigid;
  std::cout << "3D clump at 40 deg: acceleration " << accel << " (" << expected
            << "), q = " << b.q[0] << " " << b.q[1] << " " << b.q[2] << " " << b.q[3] << "\n";
  EXPECT_NEAR(accel, expected, 0.01 * expected);
  EXPECT_GT(b.q[0], 0.9999);  // it did not tip
}

TEST(Clump3D, FreeRotationKeepsAngularMomentumAndShape) {
  const double R = 0.005;
  Json doc = grain_scene(3, R, 0.3, 0.5, Json::array(), 0.5, 0.0);
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["blocks"] = {{{"min", {-0.02, -0.01, 0.2}}, {"max", {0.02, 0.01, 0.23}}}};
  doc["sets"]["grains"]["rigid"] = Json::object();
  auto sim = make_sim<3>(doc);
  auto& grains = *sim->scene().find("grains");
  // Spin about a tilted axis through the centre (x = 0, y = 0, z = 0.215): v = w x r.
  const Vec<3> w0(1.0, 2.0, 3.0), c(0.0, 0.0, 0.215);
  for (std::size_t i = 0; i < grains.size(); ++i)
    grains.velocity()[i] = w0.cross(grains.position()[i] - c);
  double L0 = -1, E0 = -1;
  Vec<3> Lvec0 = Vec<3>::Zero();
  sim->after_step = [&](const Scene<3>& sc) {
    const auto& b = sc.find("grains")->rigid;
    if (L0 < 0) L0 = b.L.norm(), E0 = 0.5 * b.Omega.dot(b.L), Lvec0 = b.L;
  };
  sim->run();
  const auto& b = grains.rigid;
  // L (a vector, in the world frame) and the rotational energy are invariants of torque-free
  // motion; the leapfrog keeps L exactly and the energy to its order.
  const double E1 = 0.5 * b.Omega.dot(b.L);
  std::cout << "free clump: L " << b.L.transpose() << " (" << Lvec0.transpose() << "), energy "
            << E1 << " (" << E0 << "), turned by " << 2 * std::acos(std::min(1.0, b.q[0]))
            << " rad\n";
  EXPECT_GT(L0, 0.0);
  EXPECT_LT((b.L - Lvec0).norm(), 1e-12 * L0);
  EXPECT_NEAR(E1, E0, 1e-3 * E0);
  EXPECT_GT(2 * std::acos(std::min(1.0, b.q[0])), 0.5);  // it really turned
  // Rigid: the particle distances to the centre are unchanged.
  for (std::size_t i = 0; i < grains.size(); ++i)
    EXPECT_NEAR((grains.position()[i] - b.X).norm(), (*b.offset)[i].norm(), 1e-12);
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// Grains generated overlapping stop the run at once, naming both.
TEST(DemGuards, OverlapBeyondTheLimitNamesBothParticles) {
  const double R = 0.005;
  Json pts = Json::array({{{"position", {0.0, 0.1}}}, {{"position", {1.6 * R, 0.1}}}});
  auto sim = make_sim<2>(grain_scene(2, R, 0.3, 0.5, pts, 0.01, 0.0));
  try {
    sim->run();
    FAIL() << "no error";
  } catch (const RunError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.module(), "dem/hertz_mindlin");
    EXPECT_TRUE(e.particle() == 0 || e.particle() == 1);
    EXPECT_EQ(e.set, "grains");
    EXPECT_NE(
        what.find("0.4 r with particle " + std::to_string(1 - e.particle()) + " of set grains"),
        std::string::npos)
        << what;
  }
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// Sub-steps (/modules/dem/hertz_mindlin/substeps, engine/integrator.hpp): 2D grains thrown at
// each other and at the tank's floor, friction and restitution below 1, so the springs' history,
// the Coulomb limit, rotation and damping all act.
Json substep_scene(int substeps, double dt, double gz) {
  const double R = 0.005;
  Json pts = Json::array();
  for (int k = 0; k < 6; ++k) {
    const double x = -0.06 + 0.024 * k, y = 0.006 + 0.011 * (k % 3);
    pts.push_back({{"position", {x, y}}, {"velocity", {k % 2 ? -0.4 : 0.5, -0.3 + 0.1 * k}}});
  }
  Json doc = grain_scene(2, R, 0.3, 0.6, pts, 0.05, gz);
  doc["time"]["dt"] = dt;
  doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = substeps;
  return doc;
}

struct GrainState {
  std::vector<Vec<2>> x, v;
  std::vector<double> w;
};

GrainState grain_state(const Scene<2>& sc) {
  const auto& g = *sc.find("grains");
  GrainState s;
  s.x.resize(g.size());
  s.v.resize(g.size());
  s.w.resize(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) {  // by id: memory is reordered
    const auto k = static_cast<std::size_t>(g.id()[i]);
    s.x[k] = g.position()[i];
    s.v[k] = g.velocity()[i];
    s.w[k] = (*g.angular_velocity)[i][0];
  }
  return s;
}

// With no force held over the step (no gravity, no fluid), n sub-steps of h are n steps of h:
// the same arithmetic, so the same numbers to the last bit, contacts and spins included.
TEST(DemSubsteps, WithNothingHeldTheyAreStepsOfTheSubStep) {
  const double h = 2e-6;
  const int n = 4;
  std::vector<GrainState> fine, sub;
  auto one = make_sim<2>(substep_scene(1, h, 0.0));
  one->after_step = [&](const Scene<2>& sc) {
    if (sc.step % n == 0) fine.push_back(grain_state(sc));
  };
  one->run();
  auto many = make_sim<2>(substep_scene(n, n * h, 0.0));
  many->after_step = [&](const Scene<2>& sc) { sub.push_back(grain_state(sc)); };
  const auto report = many->run();
  EXPECT_EQ(report.summary["modules"]["dem/hertz_mindlin"]["substeps"].get<int>(), n);
  EXPECT_GT(report.summary["max_contacts_per_particle"].get<int>(), 0);  // they did touch
  const std::size_t steps = std::min(fine.size(), sub.size()) - 2;  // before the end's snapping
  ASSERT_GT(steps, 5000u);
  double moved = 0;
  for (std::size_t k = 0; k < steps; ++k)
    for (std::size_t i = 0; i < fine[k].x.size(); ++i) {
      ASSERT_EQ(fine[k].x[i], sub[k].x[i]) << "step " << k << " grain " << i;
      ASSERT_EQ(fine[k].v[i], sub[k].v[i]) << "step " << k << " grain " << i;
      ASSERT_EQ(fine[k].w[i], sub[k].w[i]) << "step " << k << " grain " << i;
      moved = std::max(moved, std::abs(sub[k].w[i]));
    }
  EXPECT_GT(moved, 1.0);  // the grains spin [rad/s]: the tangential springs acted
}

// Gravity held over the step: the grains' momentum changes by M g t exactly while they touch only
// each other (contacts cancel in pairs at every sub-step), and the energy of a conservative pile
// (e = 1, no friction) bouncing on the floor is kept as well as without sub-steps at the same h.
TEST(DemSubsteps, HeldGravityKeepsMomentumAndEnergy) {
  {  // free fall, no floor within reach: two pairs colliding in the air
    Json pts = Json::array({{{"position", {-0.02, 0.2}}, {"velocity", {0.6, 0.1}}},
                            {{"position", {0.02, 0.2}}, {"velocity", {-0.6, 0.0}}},
                            {{"position", {-0.02, 0.1}}, {"velocity", {0.3, 0.2}}},
                            {{"position", {0.0, 0.1}}, {"velocity", {-0.3, 0.1}}}});
    Json doc = grain_scene(2, 0.005, 0.3, 0.6, pts, 0.05, -9.81);
    doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = 8;
    auto sim = make_sim<2>(doc);
    double worst = 0;
    Vec<2> p0 = Vec<2>::Zero();
    double mass = 0;
    sim->after_step = [&](const Scene<2>& sc) {
      const auto& g = *sc.find("grains");
      Vec<2> p = Vec<2>::Zero();
      double m = 0, scale = 0;
      for (std::size_t i = 0; i < g.size(); ++i) {
        p += g.mass()[i] * g.velocity()[i];
        m += g.mass()[i];
        scale += g.mass()[i] * g.velocity()[i].norm();
      }
      if (mass == 0) {  // the first step: p0 back-dated by its gravity
        mass = m;
        p0 = p - m * sc.gravity * sc.time;
      }
      worst = std::max(worst, (p - p0 - m * sc.gravity * sc.time).norm() / scale);
    };
    const auto report = sim->run();
    std::cout << "sub-steps in free fall: momentum off M g t by " << worst << " of sum m|v|\n";
    EXPECT_GT(report.summary["max_contacts_per_particle"].get<int>(), 0);
    EXPECT_LT(worst, 1e-12);
  }
  // A conservative column (e = 1, no friction) dropped on the floor: steps of h, and steps of
  // n h with n sub-steps.
  auto drift = [](int substeps) {
    Json pts = Json::array();
    for (int k = 0; k < 8; ++k)
      pts.push_back({{"position", {0.0, 0.02 + 0.0102 * k}}, {"velocity", {0.0, 0.0}}});
    Json doc = grain_scene(2, 0.005, 0.0, 1.0, pts, 0.2, -9.81);
    doc["time"]["dt"] = 2e-5 * substeps;
    doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = substeps;
    const auto report = make_sim<2>(doc)->run();
    const auto& b = report.summary["budget"];
    const double released =
        b["start"]["potential"].get<double>() - b["end"]["potential"].get<double>();
    const double error = (b["end"]["total"].get<double>() - b["start"]["total"].get<double>());
    std::cout << "conservative column, " << substeps << " sub-step(s): energy change " << error
              << " J/m of " << b["start"]["total"].get<double>() << " (kinetic at the end "
              << b["end"]["kinetic"].get<double>() << ")\n";
    EXPECT_GT(b["end"]["kinetic"].get<double>(), 0.1 * std::abs(released));  // still bouncing
    return std::make_pair(std::abs(error) / std::abs(b["start"]["total"].get<double>()),
                          b["end"]["kinetic"].get<double>());
  };
  const auto plain = drift(1);
  for (const int n : {4, 8, 16}) {
    const auto sub = drift(n);
    std::cout << "relative energy change: steps of h " << plain.first << ", " << n
              << " sub-steps of h " << sub.first << "\n";
    EXPECT_LT(sub.first, 3 * plain.first);  // 8.2e-5 and up to 1.6e-4 (the end is mid-bounce)
    EXPECT_NEAR(sub.second, plain.second, 0.01 * plain.second);  // the same bouncing
  }
}

// substeps = 0 takes as many sub-steps as each step needs: n = ceil(dt / (cfl t_R)), the same
// numbers as that n given explicitly.
TEST(DemSubsteps, AutomaticCountIsTheContactLimitsAndMatchesItGivenExplicitly) {
  Json probe = substep_scene(1, 1e-6, -9.81);
  probe["time"]["end"] = 1e-6;
  const double tr = make_sim<2>(probe)
                        ->run()
                        .summary["modules"]["dem/hertz_mindlin"]["rayleigh_time_s"]
                        .get<double>();
  const double cfl = 0.02;           // grain_scene's
  const double dt = 3.5 * cfl * tr;  // needs 4 sub-steps
  auto run = [&](int substeps) {
    auto sim = make_sim<2>(substep_scene(substeps, dt, -9.81));
    GrainState mid;
    long long steps = 0;
    sim->after_step = [&](const Scene<2>& sc) {
      if (sc.step == 1000) mid = grain_state(sc);  // before the end, whose last steps are shorter
      steps = sc.step;
    };
    const auto report = sim->run();
    EXPECT_GT(steps, 1000);
    return std::make_pair(
        mid, report.summary["modules"]["dem/hertz_mindlin"]["substeps_most"].get<int>());
  };
  const auto [automatic, most] = run(0);
  const auto [explicit_n, given] = run(4);
  EXPECT_EQ(most, 4);
  EXPECT_EQ(given, 4);
  ASSERT_EQ(automatic.x.size(), 6u);
  for (std::size_t i = 0; i < automatic.x.size(); ++i) {
    EXPECT_EQ(automatic.x[i], explicit_n.x[i]) << "grain " << i;
    EXPECT_EQ(automatic.v[i], explicit_n.v[i]) << "grain " << i;
  }
}

// With many sub-steps the step could let a fast grain cross more than the grid's margin (the cell
// less the contact range) before the next rebuild; the step is bounded so that it travels at most
// half of it.
TEST(DemSubsteps, FastGrainsBoundTheStepByTheirTravel) {
  const double R = 0.005;
  const double v = 5.0;
  Json pts = Json::array({{{"position", {-0.1, 0.1}}, {"velocity", {v, 0.0}}},
                          {{"position", {0.1, 0.1}}, {"velocity", {-v, 0.0}}}});
  Json doc = grain_scene(2, R, 0.3, 0.6, pts, 0.05, 0.0);
  doc["time"]["cfl"] = 0.2;
  doc["time"]["dt_max"] = 0.01;
  doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = 0;
  doc["modules"]["dem"]["hertz_mindlin"]["max_overlap"] = 0.5;  // Hertz at 10 m/s: about 0.15 r
  auto sim = make_sim<2>(doc);
  double v_prev = v, worst = 0;  // the fastest grain at the step's start, the largest travel
  sim->after_step = [&](const Scene<2>& sc) {
    const double reach = sc.grid.cell_size() - 2 * R;
    worst = std::max(worst, sc.dt * v_prev / reach);
    v_prev = 0;
    for (const auto& u : sc.find("grains")->velocity())
      v_prev = std::max(v_prev, u.norm());
  };
  const auto report = sim->run();
  const auto& bound = report.summary["dt_s"]["binding_steps"];
  std::cout << "fast grains: largest travel in a step " << worst << " of the margin, bound by "
            << bound.dump() << "\n";
  EXPECT_TRUE(bound.contains("dem/hertz_mindlin sub-step travel")) << bound.dump();
  EXPECT_LE(worst, 0.5 * (1 + 1e-9));
  EXPECT_GT(report.summary["max_contacts_per_particle"].get<int>(), 0);  // they met
}

// Sub-steps are for free grains: a clump is refused, naming the key.
TEST(DemSubsteps, RigidClumpIsRefused) {
  Json doc = grain_scene(2, 0.005, 0.3, 0.5, Json::array(), 0.01, -9.81);
  erase_key(doc["sets"]["grains"], "points");
  doc["sets"]["grains"]["blocks"] = {{{"min", {-0.02, 0.01}}, {"max", {0.02, 0.03}}}};
  doc["sets"]["grains"]["rigid"] = {{"translation", "vertical"}, {"rotation", false}};
  doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = 4;
  expect_refused<2>(doc, "/modules/dem/hertz_mindlin/substeps", "a clump with sub-steps");
}

// Adds a second solid set "slide" to a grain_scene: the grains' material, friction 0.3 and
// restitution 0.5 with the grains, itself and the walls.
void add_slide(Json& doc, const Json& slide) {
  doc["sets"]["slide"] = slide;
  Json& hm = doc["modules"]["dem"]["hertz_mindlin"];
  hm["materials"]["slide"] = hm["materials"]["grains"];
  for (const auto& pair :
       {std::array<const char*, 2>{"grains", "slide"}, {"slide", "slide"}, {"slide", "walls"}})
    hm["interactions"].push_back(
        {{"sets", {pair[0], pair[1]}}, {"friction", 0.3}, {"restitution", 0.5}});
}

// A fixed clump (no translation, no rotation: a rough bed of glued grains, here twice the free
// grain's size on its own lattice) takes sub-steps: it stays where it is, and a grain dropped on
// one of its particles comes to rest on it, r_bed + r_grain above that particle's centre.
TEST(DemSubsteps, FixedClumpIsABedTheGrainsRestOn) {
  const double r = 0.005, rb = 0.01;
  Json doc = grain_scene(2, r, 0.3, 0.5, Json::array(), 0.3, -9.81);
  doc["sets"]["grains"]["points"] = {{{"position", {0.0, 2 * rb + r + 0.002}}}};
  Json bed = Json::array();
  for (int k = -2; k <= 2; ++k)
    bed.push_back({{"position", {2 * rb * k, rb}}});
  add_slide(doc, {{"density", 2500.0},
                  {"spacing", 2 * rb},
                  {"points", bed},
                  {"rigid", {{"translation", "none"}, {"rotation", false}}}});
  doc["modules"]["dem"]["hertz_mindlin"]["substeps"] = 4;
  auto sim = make_sim<2>(doc);
  sim->run();
  const auto& g = *sim->scene().find("grains");
  const auto& b = *sim->scene().find("slide");
  EXPECT_NEAR(g.position()[0].x(), 0.0, 1e-9);
  EXPECT_NEAR(g.position()[0].y(), rb + rb + r, 0.01 * r);  // overlaps about 1e-3 r
  EXPECT_LT(g.velocity()[0].norm(), 1e-3);
  for (std::size_t i = 0; i < b.size(); ++i)
    EXPECT_EQ(b.position()[i].y(), rb) << "bed particle " << i;
}

// Two free 2D sets of unequal spacing: a slice of the coarse grain meets a column of the fine
// ones, and both feel the force per the fine slice's thickness, so an oblique frictional impact
// keeps the total momentum per unit depth (sum m v, m = rho d^2) to round-off. And the contact
// point's velocity takes each grain's own lever arm: spins with r1 w1 + r2 w2 = 0 roll without
// slip, so two touching grains spinning so feel no tangential force.
TEST(UnequalSpheres, TwoDSetsOfUnequalSpacingKeepMomentumAndRollWithoutSlip) {
  const double R = 0.005, d1 = 2 * R, d2 = 4 * R;
  auto scene = [&](const Json& fine, const Json& coarse, double end) {
    Json doc = grain_scene(2, R, 0.3, 0.5, fine, end, 0.0);
    add_slide(doc, {{"density", 2500.0}, {"spacing", d2}, {"points", coarse}});
    return doc;
  };
  {
    const double gap = 0.001, off = 0.4 * (d1 + d2) / 2;  // oblique
    auto sim = make_sim<2>(scene(
        Json::array({{{"position", {-(d1 + d2) / 2 - gap, 0.1 + off}}, {"velocity", {1.0, 0.0}}}}),
        Json::array({{{"position", {0.0, 0.1}}}}), 0.01));
    const auto& g = *sim->scene().find("grains");
    const auto& b = *sim->scene().find("slide");
    const Vec<2> p0 = g.mass()[0] * g.velocity()[0] + b.mass()[0] * b.velocity()[0];
    sim->run();
    const Vec<2> p1 = g.mass()[0] * g.velocity()[0] + b.mass()[0] * b.velocity()[0];
    std::cout << "unequal 2D grains: coarse grain's velocity " << b.velocity()[0].transpose()
              << ", momentum change " << (p1 - p0).norm() / p0.norm() << "\n";
    ASSERT_GT(b.velocity()[0].norm(), 0.05);                // they collided
    EXPECT_GT(std::abs((*b.angular_velocity)[0][0]), 1.0);  // with friction: spin
    EXPECT_LT((p1 - p0).norm(), 1e-12 * p0.norm());
  }
  {
    const double w1 = 10.0, w2 = -w1 * (d1 / 2) / (d2 / 2);
    const double touch = (d1 + d2) / 2 * (1 - 1e-4);
    auto sim = make_sim<2>(scene(Json::array({{{"position", {-touch, 0.1}}}}),
                                 Json::array({{{"position", {0.0, 0.1}}}}), 1e-6));
    auto& g = *sim->scene().find("grains");
    auto& b = *sim->scene().find("slide");
    (*g.angular_velocity)[0][0] = w1;
    (*b.angular_velocity)[0][0] = w2;
    Vec<2> a = Vec<2>::Zero();
    sim->after_step = [&](const Scene<2>& sc) {
      if (a.isZero()) a = sc.find("grains")->get<Vec<2>>("dem_acceleration")[0];
    };
    sim->run();
    ASSERT_GT(std::abs(a.x()), 0.0);  // the normal force
    EXPECT_LT(std::abs(a.y()), 1e-9 * std::abs(a.x()));
  }
}

TEST(DemGuards, GrainsSpanningTooManyNeighbourCellsAreRefused) {
  Json doc =
      grain_scene(2, 0.005, 0.3, 0.5, Json::array({{{"position", {0.0, 0.17}}}}), 0.01, -9.81);
  doc["sets"]["grains"]["spacing"] = 0.3;  // 15 cells of 0.026 m
  expect_refused<2>(doc, "/sets/grains/spacing", "grains spanning 15 neighbour cells");
}

// A gate (2D): a wall segment that moves from the release time on. Moving at U into a grain at
// rest (no gravity) it throws the grain off at (1 + e) U, the rebound of a wall of infinite mass
// seen in the gate's frame; at rest before the release it stops a grain that runs into it; once
// it has moved its travel it is gone and a grain in its path is left alone.
TEST(Gate, MovingGateThrowsAGrainOffAtOnePlusETimesItsSpeedAndIsGoneAfterItsTravel) {
  const double R = 0.005, e = 0.5, U = 0.3, gap = 0.2 * R;
  auto scene = [&](double travel, double release, const Json& grain_velocity) {
    Json doc = grain_scene(
        2, R, 0.3, e, Json::array({{{"position", {R + gap, 0.1}}, {"velocity", grain_velocity}}}),
        0.01, 0.0);
    auto& hm = doc["modules"]["dem"]["hertz_mindlin"];
    hm["gate"] = {
        {"from", {0.0, 0.05}}, {"to", {0.0, 0.15}}, {"velocity", {U, 0.0}}, {"travel", travel}};
    hm["release_time"] = release;
    return doc;
  };
  auto pushed = make_sim<2>(scene(0.1, 0.0, {0.0, 0.0}));
  pushed->run();
  const Vec<2> v = pushed->scene().find("grains")->velocity()[0];
  std::cout << "gate at " << U << " m/s: grain thrown at " << v.transpose() << "\n";
  EXPECT_NEAR(v.x(), (1 + e) * U, 0.01 * U);
  EXPECT_NEAR(v.y(), 0.0, 1e-12);

  // At rest until the release (after this run): a grain running into it rebounds at -e v.
  auto held = make_sim<2>(scene(0.1, 1.0, {-U, 0.0}));
  held->run();
  EXPECT_NEAR(held->scene().find("grains")->velocity()[0].x(), e * U, 0.01 * U);

  // Gone after moving half the gap: the grain is not touched.
  auto gone = make_sim<2>(scene(0.5 * gap, 0.0, {0.0, 0.0}));
  gone->run();
  EXPECT_EQ(gone->scene().find("grains")->velocity()[0].x(), 0.0);
}

// A gate lowered past a grain lets it go: a grain on the floor pressed against the gate by a
// slope-like push (gravity with a horizontal part) stays while the gate stands, and rolls off once
// the gate's top has passed below its centre (the top end is a contact too, so not before).
TEST(Gate, LoweredGateHoldsAGrainUntilItsTopPassesBelowIt) {
  const double R = 0.005, g = 9.81, speed = 0.5, release = 0.1, top = 0.05;
  Json doc = grain_scene(2, R, 0.3, 0.5, Json::array({{{"position", {-R, R}}}}), 0.3, -g);
  doc["gravity"] = {0.5 * g, -g};
  auto& hm = doc["modules"]["dem"]["hertz_mindlin"];
  hm["gate"] = {
      {"from", {0.0, 0.0}}, {"to", {0.0, top}}, {"velocity", {0.0, -speed}}, {"travel", 0.06}};
  hm["release_time"] = release;
  const double t_c = release + (top - R) / speed;  // the top passes the grain's centre
  const double t_mid = 0.5 * (release + t_c);      // the gate sliding down past the held grain
  auto sim = make_sim<2>(doc);
  double x_at_release = 0, t_free = -1, sink = 0;
  sim->after_step = [&](const Scene<2>& sc) {
    const double x = sc.find("grains")->position()[0].x();
    if (sc.time <= release) x_at_release = x;
    if (sc.time <= t_mid) sink = R - sc.find("grains")->position()[0].y();  // into the floor
    if (t_free < 0 && x > 0) t_free = sc.time;  // its centre past the gate's line
  };
  sim->run();
  // The gate's friction (mu = 0.3, the walls') drags the held grain down: with the floor's static
  // friction F balancing its torque (F = mu N_g), the gate's normal force N_g is
  // 0.5 m g / (1 - mu) and the floor's m g (1 + 0.5 mu / (1 - mu)) = 1.214 m g, against m g on a
  // frictionless gate; F = 0.214 m g is within the floor's mu 1.214 m g = 0.364 m g, so the grain
  // does not spin. Hertz: the overlap goes as the force to the 2/3.
  hm["gate"]["friction"] = 0.0;
  auto smooth = make_sim<2>(doc);
  double sink_smooth = 0;
  smooth->after_step = [&](const Scene<2>& sc) {
    if (sc.time <= t_mid) sink_smooth = R - sc.find("grains")->position()[0].y();
  };
  smooth->run();
  const double mu = 0.3, expected = std::pow(1 + 0.5 * mu / (1 - mu), 2.0 / 3.0);
  std::cout << "lowered gate: the held grain's overlap with the floor " << sink << " m, "
            << sink_smooth << " m on a frictionless gate (ratio " << sink / sink_smooth
            << ", expected " << expected << ")\n";
  EXPECT_NEAR(sink / sink_smooth, expected, 0.01 * expected);
  EXPECT_LT(std::abs(x_at_release + R), 1e-2 * R);  // held: the contact's overlap only
  // The top passes the centre at t_c (until then the face or the top end touches it); from there
  // the grain, at rest, rolls R under the push's 5/7 (a sphere's share) in t_roll.
  const double t_roll = std::sqrt(2 * R / (5.0 / 7.0 * 0.5 * g));
  std::cout << "lowered gate: grain past the gate at t = " << t_free << " s (top below its centre "
            << t_c << " s, rolling time " << t_roll << " s)\n";
  EXPECT_NEAR(t_free, t_c + t_roll, 0.1 * t_roll);
}

TEST(Gate, BadGatesAreRefused) {
  {  // without walls, and beside a clump that can move
    Json doc =
        grain_scene(2, 0.005, 0.3, 0.5, Json::array({{{"position", {-0.01, 0.005}}}}), 0.01, -9.81);
    auto& hm = doc["modules"]["dem"]["hertz_mindlin"];
    hm["gate"] = {
        {"from", {0.0, 0.0}}, {"to", {0.0, 0.1}}, {"velocity", {0.0, -1.0}}, {"travel", 0.1}};
    Json clump = doc;
    clump["sets"]["grains"]["rigid"] = {{"translation", "free"}, {"rotation", false}};
    expect_refused<2>(clump, "/modules/dem/hertz_mindlin/gate", "a gate beside a moving clump");
    erase_key(doc["sets"], "walls");
    erase_index(hm["interactions"], 0);  // grains-walls
    expect_refused<2>(doc, "/modules/dem/hertz_mindlin/gate", "a gate without walls");
  }
  Json doc =
      grain_scene(2, 0.005, 0.3, 0.5, Json::array({{{"position", {-0.01, 0.005}}}}), 0.01, -9.81);
  auto& hm = doc["modules"]["dem"]["hertz_mindlin"];
  hm["gate"] = {
      {"from", {0.0, 0.0}}, {"to", {0.0, 0.0}}, {"velocity", {0.0, -1.0}}, {"travel", 0.1}};
  expect_refused<2>(doc, "/modules/dem/hertz_mindlin/gate/to", "a gate of zero length");
  hm["gate"]["to"] = {0.0, 0.1};
  hm["gate"]["velocity"] = {0.0, 0.0};
  expect_refused<2>(doc, "/modules/dem/hertz_mindlin/gate/velocity", "a gate that never moves");
  hm["gate"]["velocity"] = {0.0, -1.0};
  hm["gate"]["travel"] = 0.0;
  expect_refused<2>(doc, "/modules/dem/hertz_mindlin/gate/travel", "no travel");
  Json doc3 = grain_scene(3, 0.005, 0.3, 0.5, Json::array({{{"position", {0.0, 0.0, 0.005}}}}),
                          0.01, -9.81);
  doc3["modules"]["dem"]["hertz_mindlin"]["gate"] = hm["gate"];
  doc3["modules"]["dem"]["hertz_mindlin"]["gate"]["travel"] = 0.1;
  expect_refused<3>(doc3, "/modules/dem/hertz_mindlin/gate", "a gate in 3D");
}

}  // namespace
}  // namespace upm::test
