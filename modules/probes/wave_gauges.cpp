#include "modules/probes/wave_gauges.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "engine/errors.hpp"
#include "engine/scene.hpp"

namespace upm::probes {

using schema::Json;

namespace {
constexpr const char* kPtr = "/modules/probes/wave_gauges";
}

template <int D>
Json WaveGauges<D>::parameters(int) {
  return schema::object(
      "wave gauges: free-surface elevation against time at fixed x (2D)",
      {{"x",
        schema::array(schema::number({.doc = "gauge position", .unit = "m"}), "gauge positions", 1),
        true},
       {"interval",
        schema::number(
            {.doc = "time between rows of wave_gauges.csv", .unit = "s", .def = 0.005, .gt = 0.0})},
       {"window", schema::number({.doc = "first_crest_amplitude_m is the largest elevation for "
                                         "t <= window",
                                  .unit = "s",
                                  .def = 1.2,
                                  .gt = 0.0})},
       {"min_neighbours", schema::integer({.doc = "fluid neighbours within 2h a surface particle "
                                                  "needs (droplets have fewer)",
                                           .def = 3,
                                           .min = 0})}});
}

template <int D>
WaveGauges<D>::WaveGauges(const Json& p, const Json& scene) {
  if (D != 2) throw ConfigError(kPtr, "wave gauges are implemented for 2D scenes");
  for (const auto& v : p["x"])
    x_.push_back(v.get<double>());
  interval_ = p["interval"].get<double>();
  window_ = p["window"].get<double>();
  min_neighbours_ = p["min_neighbours"].get<int>();
  dx_ = scene["spacing"].get<double>();
  h_ = dx_ * scene["h_over_dx"].get<double>();
  if (!scene["sets"].contains("fluid"))
    throw ConfigError(kPtr, "wave gauges need a 'fluid' set (/sets/fluid)");
  const double lo = scene["domain"]["min"][0].get<double>();
  const double hi = scene["domain"]["max"][0].get<double>();
  for (std::size_t k = 0; k < x_.size(); ++k)
    if (x_[k] < lo || x_[k] > hi)
      throw ConfigError(std::string(kPtr) + "/x/" + std::to_string(k), "outside the domain");
}

template <int D>
void WaveGauges<D>::setup(Scene<D>& sc) {
  fluid_ = sc.find("fluid");
  max_elevation_.assign(x_.size(), -std::numeric_limits<double>::infinity());
}

template <int D>
std::vector<double> WaveGauges<D>::surfaces(const Scene<D>& sc) const {
  const auto& x = fluid_->position();
  const double lo = *std::min_element(x_.begin(), x_.end()) - dx_;
  const double hi = *std::max_element(x_.begin(), x_.end()) + dx_;
  std::vector<std::vector<std::pair<double, Index>>> candidates(x_.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double xi = x[i][0];
    if (xi < lo || xi > hi) continue;
    for (std::size_t k = 0; k < x_.size(); ++k)
      if (std::abs(xi - x_[k]) <= dx_) candidates[k].push_back({x[i][D - 1], Index(i)});
  }
  std::vector<double> out(x_.size(), std::numeric_limits<double>::quiet_NaN());
  const auto& cells = sc.cells(*fluid_);
  for (std::size_t k = 0; k < x_.size(); ++k) {
    auto& c = candidates[k];
    // Highest first; ties by id, so the memory order does not matter.
    const auto& id = fluid_->id();
    std::sort(c.begin(), c.end(), [&](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : id[a.second] < id[b.second];
    });
    for (const auto& cand : c) {
      const Index i = cand.second;  // (not a structured binding: clang 14 cannot capture one)
      int n = 0;
      sc.grid.for_each_neighbour(x[i], cells, x, 2.0 * h_, [&](Index j, const Vec<D>&, double) {
        if (j != i) ++n;
      });
      if (n >= min_neighbours_) {
        out[k] = cand.first;
        break;
      }
    }
  }
  return out;
}

template <int D>
void WaveGauges<D>::compute(Scene<D>& sc) {
  const double t = sc.time + sc.dt;  // the positions of this evaluation
  const std::vector<double> s = surfaces(sc);
  if (!started_) {
    surface0_ = s;
    started_ = true;
  }
  std::vector<double> eta(x_.size());
  for (std::size_t k = 0; k < x_.size(); ++k) {
    eta[k] = s[k] - surface0_[k];  // NaN where dry now or at the start
    if (!std::isfinite(eta[k])) continue;
    max_elevation_[k] = std::max(max_elevation_[k], eta[k]);
    if (t <= window_ * (1 + 1e-12) && eta[k] > crest_) {
      crest_ = eta[k];
      crest_time_ = t;
      crest_x_ = x_[k];
    }
  }
  if (t >= static_cast<double>(next_row_) * interval_ * (1 - 1e-12)) {
    Json row = Json::array({t});
    for (double e : eta)
      row.push_back(std::isfinite(e) ? Json(e) : Json(nullptr));
    rows_.push_back(row);
    while (static_cast<double>(next_row_) * interval_ <= t * (1 + 1e-12))
      ++next_row_;
  }
}

template <int D>
Json WaveGauges<D>::summary() const {
  if (crest_ <= -1e300) return Json::object();
  return {{"first_crest_amplitude_m", crest_},
          {"first_crest_time_s", crest_time_},
          {"first_crest_x_m", crest_x_}};
}

template <int D>
std::vector<std::pair<std::string, std::string>> WaveGauges<D>::output_files() const {
  std::ostringstream csv;
  csv << "time_s";
  for (double x : x_)
    csv << ",eta_x" << std::fixed << std::setprecision(3) << x << "_m";
  csv << "\n" << std::defaultfloat << std::setprecision(8);
  for (const auto& r : rows_) {
    for (std::size_t k = 0; k < r.size(); ++k) {
      if (k) csv << ",";
      if (!r[k].is_null()) csv << r[k].get<double>();
    }
    csv << "\n";
  }
  return {{"wave_gauges.csv", csv.str()}};
}

template <int D>
Json WaveGauges<D>::info() const {
  Json maxima = Json::array();
  for (double m : max_elevation_)
    maxima.push_back(std::isfinite(m) ? Json(m) : Json(nullptr));
  return {{"gauges_m", x_}, {"max_elevation_m", maxima}, {"csv", "wave_gauges.csv"}};
}

template <int D>
Json WaveGauges<D>::save_state() const {
  Json s0 = Json::array(), mx = Json::array();
  for (double v : surface0_)
    s0.push_back(std::isfinite(v) ? Json(v) : Json(nullptr));
  for (double v : max_elevation_)
    mx.push_back(std::isfinite(v) ? Json(v) : Json(nullptr));
  return {{"surface0", s0},        {"max_elevation", mx}, {"rows", rows_},
          {"next_row", next_row_}, {"crest", crest_},     {"crest_time", crest_time_},
          {"crest_x", crest_x_},   {"started", started_}};
}

template <int D>
void WaveGauges<D>::load_state(const Json& s) {
  auto num = [](const Json& v, double missing) { return v.is_null() ? missing : v.get<double>(); };
  surface0_.clear();
  for (const auto& v : s.at("surface0"))
    surface0_.push_back(num(v, std::numeric_limits<double>::quiet_NaN()));
  max_elevation_.clear();
  for (const auto& v : s.at("max_elevation"))
    max_elevation_.push_back(num(v, -std::numeric_limits<double>::infinity()));
  rows_ = s.at("rows");
  next_row_ = s.at("next_row").get<long long>();
  crest_ = s.at("crest").get<double>();
  crest_time_ = s.at("crest_time").get<double>();
  crest_x_ = s.at("crest_x").get<double>();
  started_ = s.at("started").get<bool>();
}

template class WaveGauges<2>;
template class WaveGauges<3>;

}  // namespace upm::probes
