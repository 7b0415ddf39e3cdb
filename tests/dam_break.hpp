// Runs the Martin & Moyce dam break and compares it with the published measurements in
// tests/reference/ (shared by the default-suite and the validation tests).
#pragma once

#include <gtest/gtest.h>
#include <oneapi/tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "engine/simulation.hpp"
#include "test_support.hpp"

namespace upm::test {

struct DamBreakResult {
  double a = 0, dx = 0;
  std::vector<double> T, Z;       // front: T = t sqrt(2 g / a), Z = front / a
  std::vector<double> tau, Hres;  // residual height: tau = t sqrt(g / a), H = eta / (2 a)
  double front_rms = INFINITY, front_shift = 0, residual_rms = INFINITY;
  double wall_s = 0;
  std::size_t fluid = 0;
};

inline double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  if (at <= x.front()) return y.front();
  if (at >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), at);
  const std::size_t k = static_cast<std::size_t>(it - x.begin());
  const double w = (at - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + w * (y[k] - y[k - 1]);
}

// Front: the largest x of a fluid particle plus half a spacing (the particle's extent).
// Residual height: the highest fluid particle within one spacing of the back wall, plus half a
// spacing.
inline DamBreakResult run_dam_break(const std::vector<std::string>& overrides, int threads = 0) {
  schema::Json doc = load_shipped("dam_break.json");
  for (const auto& o : overrides)
    apply_override(doc, o);
  const Registry& reg = modules::registry();
  std::unique_ptr<tbb::global_control> control;
  if (threads > 0)
    control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    threads);
  Simulation<2> sim(build_scene<2>(resolve_config(doc, reg), reg), {});
  DamBreakResult r;
  r.a = doc["sets"]["fluid"]["blocks"][0]["max"][0].get<double>();
  r.dx = doc["spacing"].get<double>();
  const double g = 9.81;
  sim.after_step = [&](const Scene<2>& sc) {
    const ParticleSet<2>& f = *sc.find("fluid");
    double front = 0, height = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      front = std::max(front, f.position()[i].x());
      if (f.position()[i].x() < r.dx) height = std::max(height, f.position()[i].y());
    }
    r.T.push_back(sc.time * std::sqrt(2 * g / r.a));
    r.Z.push_back((front + 0.5 * r.dx) / r.a);
    r.tau.push_back(sc.time * std::sqrt(g / r.a));
    r.Hres.push_back((height + 0.5 * r.dx) / (2 * r.a));
  };
  const auto report = sim.run();
  r.wall_s = report.summary["wall_time_s"].get<double>();
  r.fluid = report.summary["fluid_particles"].get<std::size_t>();

  // (1) Front against the a = 2.25 in series over 0.8 <= T <= 3.4, one fitted shift |dT| <= 0.3:
  // Z_exp(T) is compared with Z_sim(T - dT) (dT > 0: the simulated front leads).
  std::vector<std::pair<double, double>> front_ref;
  for (const auto& row : read_reference("martin_moyce_1952_front.csv"))
    if (row[0] == 2.25 && row[1] >= 0.8 && row[1] <= 3.4) front_ref.emplace_back(row[1], row[2]);
  auto rms_at = [&](double shift) {
    double s = 0;
    for (const auto& [T, Z] : front_ref) {
      const double e = (interpolate(r.T, r.Z, T - shift) - Z) / Z;
      s += e * e;
    }
    return std::sqrt(s / front_ref.size());
  };
  for (int k = -300; k <= 300; ++k) {  // dT in steps of 0.001, the bounds exact (no drift)
    const double shift = k / 1000.0;
    const double e = rms_at(shift);
    if (e < r.front_rms) r.front_rms = e, r.front_shift = shift;
  }
  // (2) Residual height against Table 6, no shift, over the simulated time range.
  double s = 0;
  int count = 0;
  for (const auto& row : read_reference("martin_moyce_1952_residual_height.csv")) {
    if (row[0] > r.tau.back()) continue;
    const double e = (interpolate(r.tau, r.Hres, row[0]) - row[1]) / row[1];
    s += e * e;
    ++count;
  }
  r.residual_rms = std::sqrt(s / count);
  return r;
}

}  // namespace upm::test
