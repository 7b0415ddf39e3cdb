// dem/hertz_mindlin against Chung & Ooi (2011) tests 1-3 (../shared/reference/), and the
// calibrated restitution.
#include <gtest/gtest.h>

#include "dam_break.hpp"  // read_reference
#include "engine/simulation.hpp"
#include "modules/dem/hertz_mindlin.hpp"

namespace upm::test {
namespace {

using schema::Json;

struct Impact {
  double delta_max = 0, f_max = 0, contact_time = 0, rebound = 0;
};

// One sphere (or two) in 3D, no gravity; `wall`: a rigid floor at z = 0 under the first sphere.
Impact run_impact(double E, double nu, double rho, double R, double speed, bool wall,
                  double restitution) {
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
  const double m_star = wall ? m : 0.5 * m;
  const double E_star = wall ? E / (1 - nu * nu) : E / (2 * (1 - nu * nu));
  const double R_star = wall ? R : 0.5 * R;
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
  out.rebound =
      wall ? g.velocity()[0].z() / speed : (g.velocity()[1].x() - g.velocity()[0].x()) / speed;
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
