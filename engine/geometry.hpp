// Wall geometry shared by the particle generator (fixed SPH wall particles) and, later, the DEM's
// analytic walls: tanks (an open-topped or closed box whose walls hug its outside) and, in 2D,
// polylines with a solid side.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "engine/types.hpp"

namespace upm {

// A 2D polyline whose solid lies on one side (right or left of the direction of travel).
class Polyline {
 public:
  Polyline(std::vector<Vec<2>> points, bool solid_right)
      : p_(std::move(points)), solid_right_(solid_right) {}

  struct Closest {
    double distance;  // to the nearest point of the line [m]
    double depth;     // signed: > 0 on the solid side
    bool beyond_end;  // the nearest point is an end point and x lies past it
  };

  // Normal pointing into the solid, of segment k.
  Vec<2> solid_normal(std::size_t k) const {
    const Vec<2> d = (p_[k + 1] - p_[k]).normalized();
    const Vec<2> right(d.y(), -d.x());
    return solid_right_ ? right : Vec<2>(-right);
  }

  Closest closest(const Vec<2>& x) const {
    Closest best{std::numeric_limits<double>::infinity(), 0.0, false};
    for (std::size_t k = 0; k + 1 < p_.size(); ++k) {
      const Vec<2> a = p_[k], ab = p_[k + 1] - p_[k];
      const double t_raw = (x - a).dot(ab) / ab.squaredNorm();
      const double t = std::clamp(t_raw, 0.0, 1.0);
      const Vec<2> q = a + t * ab;
      const double dist = (x - q).norm();
      if (dist >= best.distance - 1e-14) continue;
      // At an interior vertex the sign comes from the pseudo-normal (mean of both segments).
      Vec<2> n = solid_normal(k);
      if (t == 0.0 && k > 0) n = (n + solid_normal(k - 1)).normalized();
      if (t == 1.0 && k + 2 < p_.size()) n = (n + solid_normal(k + 1)).normalized();
      const bool beyond = (k == 0 && t_raw < 0.0) || (k + 2 == p_.size() && t_raw > 1.0);
      best = {dist, dist == 0.0 ? 0.0 : std::copysign(dist, (x - q).dot(n)), beyond};
    }
    return best;
  }

  const std::vector<Vec<2>>& points() const { return p_; }
  bool solid_right() const { return solid_right_; }

 private:
  std::vector<Vec<2>> p_;
  bool solid_right_;
};

}  // namespace upm
