// probes/wave_gauges — free-surface elevation at fixed gauges, as a time series and a first crest.
//
// The free surface at a gauge is the highest fluid particle within one spacing of the gauge's x
// that has at least `min_neighbours` fluid neighbours within 2h, so splashed droplets don't count.
// The elevation is that surface at time t minus the same gauge's surface at t = 0 (the release).
// It is evaluated at every step (on the positions the step's forces see, time t_n + dt) and
// written to wave_gauges.csv every `interval`; summary.json gets first_crest_amplitude_m (the
// largest elevation over all gauges for t <= window), with first_crest_time_s and
// first_crest_x_m. A gauge without a qualifying particle (dry) records nothing at that time.
// 2D scenes (the vertical is the last axis).
//
// Parameters (/modules/probes/wave_gauges): x [m] (the gauges), interval [s], window [s],
//   min_neighbours.
#pragma once

#include <string>
#include <vector>

#include "engine/module.hpp"
#include "engine/particles.hpp"

namespace upm::probes {

template <int D>
class WaveGauges final : public Module<D> {
 public:
  static schema::Json parameters(int dim);
  WaveGauges(const schema::Json& params, const schema::Json& scene);

  std::string key() const override { return "probes/wave_gauges"; }
  double interaction_radius() const override { return 2.0 * h_; }
  void setup(Scene<D>& sc) override;
  void compute(Scene<D>& sc) override;
  std::vector<std::string> writes() const override { return {}; }
  schema::Json summary() const override;
  std::vector<std::pair<std::string, std::string>> output_files() const override;
  schema::Json info() const override;
  schema::Json save_state() const override;
  void load_state(const schema::Json& state) override;

  // The surface height at each gauge now (NaN where dry), for tests.
  std::vector<double> surfaces(const Scene<D>& sc) const;

 private:
  std::vector<double> x_;
  double interval_, window_, dx_, h_;
  int min_neighbours_;
  ParticleSet<D>* fluid_ = nullptr;
  std::vector<double> surface0_;
  schema::Json rows_ = schema::Json::array();
  long long next_row_ = 0;
  double crest_ = -1e300, crest_time_ = 0, crest_x_ = 0;
  std::vector<double> max_elevation_;
  bool started_ = false;
};

}  // namespace upm::probes
