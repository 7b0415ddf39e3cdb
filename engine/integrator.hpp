// Kick-drift-kick leapfrog (velocity Verlet), one force evaluation per step.
//
//   drift stage (first graph node):  v_{n+1/2} = v_n + dt/2 a_n ;  x_{n+1} = x_n + dt v_{n+1/2}
//                                    q_{n+1}* = q_n + dt r_n     (integrated scalars, e.g. density)
//   forces at x_{n+1}, v_{n+1/2}, q_{n+1}*  (the module nodes)
//   (angular velocities, where a module registers them, are kicked like v with the module's
//   angular acceleration)
//   kick stage (the join):           a_{n+1} = g + sum of the modules' accumulators
//                                    v_{n+1} = v_{n+1/2} + dt/2 a_{n+1}
//                                    q_{n+1} = q_n + dt/2 (r_n + r_{n+1})
//                                    then the modules' implicit velocity solves (the Darcy drag
//                                    over the whole step, see modules/coupling/darcy.hpp)
// Sub-steps (Scene::substeps = n > 1, r-RESPA): a set with a fast acceleration f (the DEM
// contacts) takes the drift's and the kick's half kicks with the other accelerations only, and in
// between n velocity-Verlet sub-steps of h = dt / n under f alone:
//   v += dt/2 a_slow(n)
//   n times: v += h/2 f ;  x += h v ;  f = f(x) ;  v += h/2 f
//   v += dt/2 a_slow(n+1)
// where the last f(x) is the module's node and its h/2 kick is part of the kick stage. For
// conservative forces each sub-step and the outer step are symplectic maps, so the whole is
// (Tuckerman, Berne & Martyna 1992); the contacts' damping and the drag are not conservative.
//
// Positions and velocities follow the symplectic velocity-Verlet map (exact for constant
// acceleration); scalars follow the trapezoidal (Heun) rule. Between steps the integrator carries
// a_n (the `acceleration` field) and r_n (the field "<rate>_prev" of each set).
#pragma once

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_reduce.h>

#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "engine/reduce.hpp"
#include "engine/scene.hpp"

namespace upm {

template <int D>
class LeapfrogKDK {
 public:
  static constexpr int force_evaluations_per_step = 1;
  static constexpr const char* name = "kick-drift-kick leapfrog (velocity Verlet)";

  void drift(Scene<D>& sc) {
    const double dt = sc.dt;
    if (sc.substep_rule) sc.substeps = sc.substep_rule(dt);
    for (std::size_t k = 0; k < sc.sets.size(); ++k) {
      ParticleSet<D>& s = *sc.sets[k];
      const std::size_t n = s.size();
      if (!s.moving() && s.integrated.empty()) continue;
      auto& x = s.position();
      auto& v = s.velocity();
      const auto& a = s.acceleration();
      const bool moving = s.moving() && !s.rigid.enabled;
      const bool fast = substepped(sc, s);
      auto* w = s.angular_velocity;
      const auto* alpha = s.angular_acceleration;
      if (s.rigid.enabled) drift_rigid(s, dt);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const auto& r) {
        if (moving) {
          for (const auto* src : s.drift_sources)
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              v[i] += 0.5 * dt * (*src)[i];
          if (fast) {  // the held forces' half kick; x and the spin follow in substep()
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              v[i] += 0.5 * dt * slow_acceleration(sc, s, i);
          } else {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
              v[i] += 0.5 * dt * a[i];
              x[i] += dt * v[i];
            }
          }
        }
        if (moving && w && !fast)
          for (std::size_t i = r.begin(); i != r.end(); ++i)
            (*w)[i] += 0.5 * dt * (*alpha)[i];
        for (const auto& q : s.integrated) {
          auto& val = *q.value;
          const auto& rate = *q.rate;
          auto& prev = *q.rate_prev;
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            val[i] += dt * rate[i];
            prev[i] = rate[i];
          }
        }
      });
    }
    if (sc.substeps > 1) substep(sc);
  }

  // The sub-steps of the fast sets (Scene::substeps): velocity Verlet with the fast acceleration
  // alone, h = dt / substeps. The force at the step's start is the last step's; the one at its
  // end is left to the module's node (after the neighbour rebuild), whose kick closes the last
  // sub-step in kick().
  void substep(Scene<D>& sc) {
    const int n = sc.substeps;
    const double h = sc.dt / n;
    auto each_fast = [&](auto&& body) {
      for (auto& sp : sc.sets) {
        ParticleSet<D>& s = *sp;
        if (!substepped(sc, s)) continue;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.size(), 2048),
                          [&](const auto& r) { body(s, r); });
      }
    };
    auto half_kick = [&](ParticleSet<D>& s, const auto& r) {
      auto& v = s.velocity();
      const auto& f = *s.fast_acceleration;
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        v[i] += 0.5 * h * f[i];
      if (s.angular_velocity)
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          (*s.angular_velocity)[i] += 0.5 * h * (*s.angular_acceleration)[i];
    };
    for (int k = 0; k < n; ++k) {
      each_fast([&](ParticleSet<D>& s, const auto& r) {
        half_kick(s, r);
        auto& x = s.position();
        const auto& v = s.velocity();
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          x[i] += h * v[i];
      });
      if (k + 1 == n) break;
      sc.fast_forces(h, sc.time + (k + 1) * h);
      each_fast(half_kick);
    }
  }

  // first: the evaluation at t = 0 only sets a_0 (no velocity update).
  void kick(Scene<D>& sc, bool first) {
    const double dt = first ? 0.0 : sc.dt;
    const Vec<D> g = sc.gravity;
    for (std::size_t k = 0; k < sc.sets.size(); ++k) {
      ParticleSet<D>& s = *sc.sets[k];
      const std::size_t n = s.size();
      auto& v = s.velocity();
      auto& a = s.acceleration();
      const bool moving = s.moving();
      const bool fast = substepped(sc, s);
      // The fast sets close their last sub-step: h / 2 of the fast force, dt / 2 of the rest.
      const double h = fast ? sc.dt / sc.substeps : dt;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const auto& r) {
        if (moving) {
          for (std::size_t i = r.begin(); i != r.end(); ++i)
            a[i] = g;
          for (const auto* src : s.acceleration_sources)
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              a[i] += (*src)[i];
          if (fast && !first) {
            const auto& f = *s.fast_acceleration;
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              v[i] += 0.5 * dt * slow_acceleration(sc, s, i) + 0.5 * h * f[i];
          } else {
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              v[i] += 0.5 * dt * a[i];
          }
          const double h_spin = first ? 0.0 : h;
          if (s.angular_velocity)
            for (std::size_t i = r.begin(); i != r.end(); ++i)
              (*s.angular_velocity)[i] += 0.5 * h_spin * (*s.angular_acceleration)[i];
        }
        if (first) return;
        for (std::size_t f = 0; f < s.integrated.size(); ++f) {
          auto& val = *s.integrated[f].value;
          const auto& rate = *s.integrated[f].rate;
          const auto& old = *s.integrated[f].rate_prev;
          for (std::size_t i = r.begin(); i != r.end(); ++i)
            val[i] += 0.5 * dt * (rate[i] - old[i]);
        }
      });
      if (s.rigid.enabled) kick_rigid(sc, s, dt);
    }
    // Stiff terms (the Darcy drag) are solved implicitly after this, on the kicked velocities:
    // each module's velocity_solve is a node of its own after the kick (Simulation::build_graph).
  }

  // Whether the set is advanced in sub-steps (Scene::substeps): a moving set of free particles
  // with a fast acceleration (a module refuses one on a rigid set).
  static bool substepped(const Scene<D>& sc, const ParticleSet<D>& s) {
    return sc.substeps > 1 && s.fast_acceleration != nullptr && s.moving() && !s.rigid.enabled;
  }
  // Gravity and every acceleration source but the fast one, summed in the kick's order.
  static Vec<D> slow_acceleration(const Scene<D>& sc, const ParticleSet<D>& s, std::size_t i) {
    Vec<D> a = sc.gravity;
    for (const auto* src : s.acceleration_sources)
      if (src != s.fast_acceleration) a += (*src)[i];
    return a;
  }

  // Rigid-body kinematics, shared with modules that solve for a body's velocity.
  static Vec<D> spin_cross(const Rot<D>& w, const Vec<D>& r) {  // w x r
    if constexpr (D == 2)
      return Vec<D>(-w[0] * r.y(), w[0] * r.x());
    else
      return w.cross(r);
  }
  static Eigen::Matrix<double, D, D> rotation(const RigidBody<D>& b) {
    Eigen::Matrix<double, D, D> rot = Eigen::Matrix<double, D, D>::Identity();
    if constexpr (D == 2) {
      const double c = std::cos(b.angle), sn = std::sin(b.angle);
      rot << c, -sn, sn, c;
    } else {
      rot = Eigen::Quaterniond(b.q[0], b.q[1], b.q[2], b.q[3]).toRotationMatrix();
    }
    return rot;
  }

  // The inertia about the centre in the world frame: I (2D), R I_body R^T (3D).
  static Eigen::Matrix<double, D == 2 ? 1 : 3, D == 2 ? 1 : 3> world_inertia(
      const RigidBody<D>& b) {
    if constexpr (D == 3) {
      const Eigen::Matrix3d Ib =
          Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(b.inertia_body.data());
      const Eigen::Matrix3d R = rotation(b);
      return R * Ib * R.transpose();
    } else {
      return Eigen::Matrix<double, 1, 1>(b.inertia);
    }
  }

  // 3D: Omega = I_world^-1 L.
  static Rot<D> omega_from_L(const RigidBody<D>& b) {
    if constexpr (D == 3)
      return world_inertia(b).ldlt().solve(b.L);
    else
      return b.Omega;
  }

 private:
  // Rigid bodies: the body's centre and angle are integrated by the same leapfrog; the particles
  // follow rigidly: x_i = X + R(angle) r_i, v_i = V + Omega x (x_i - X).
  void drift_rigid(ParticleSet<D>& s, double dt) {
    RigidBody<D>& b = s.rigid;
    b.V += 0.5 * dt * b.A;
    if constexpr (D == 2) {
      b.Omega += 0.5 * dt * b.Alpha;
      b.angle += dt * b.Omega[0];
    } else if (b.rotate) {  // L is kicked; the orientation turns by Omega dt
      b.L += 0.5 * dt * b.T;
      b.Omega = omega_from_L(b);
      const Eigen::Quaterniond q(b.q[0], b.q[1], b.q[2], b.q[3]);
      const double angle = b.Omega.norm() * dt;
      Eigen::Quaterniond turn = Eigen::Quaterniond::Identity();
      if (angle > 0) turn = Eigen::AngleAxisd(angle, b.Omega.normalized());
      const Eigen::Quaterniond qn = (turn * q).normalized();
      b.q = {qn.w(), qn.x(), qn.y(), qn.z()};
      b.Omega = omega_from_L(b);
    }
    b.X += dt * b.V;
    place_rigid(s);
  }

  void place_rigid(ParticleSet<D>& s) {
    RigidBody<D>& b = s.rigid;
    auto& x = s.position();
    auto& v = s.velocity();
    const auto& off = *b.offset;
    const Eigen::Matrix<double, D, D> rot = rotation(b);
    for (std::size_t i = 0; i < s.size(); ++i) {
      x[i] = b.X + rot * off[i];
      v[i] = b.V + spin_cross(b.Omega, x[i] - b.X);
      if (s.angular_velocity) (*s.angular_velocity)[i] = b.Omega;
    }
  }

  // Every sum over the body's particles runs in (cell, id) order, not memory order, so reorders
  // and resumes do not change a bit.
  void kick_rigid(const Scene<D>& sc, ParticleSet<D>& s, double dt) {
    const auto& order = sc.cells(s).sorted;
    auto ordered_sum = [&](auto&& term) {
      return deterministic_sum(order.size(), [&](std::size_t k) { return term(order[k]); });
    };
    RigidBody<D>& b = s.rigid;
    const auto& x = s.position();
    const auto& a = s.acceleration();
    const auto& m = s.mass();
    const std::vector<double>* inertia =
        s.has("inertia") ? &s.template get<double>("inertia") : nullptr;
    if (!b.initialised) {  // at t = 0, after every module's set-up
      b.mass = ordered_sum([&](std::size_t i) { return m[i]; });
      for (int d = 0; d < D; ++d) {
        b.X[d] = ordered_sum([&](std::size_t i) { return m[i] * x[i][d]; }) / b.mass;
        b.V[d] = ordered_sum([&](std::size_t i) { return m[i] * s.velocity()[i][d]; }) / b.mass;
      }
      for (std::size_t i = 0; i < s.size(); ++i)
        (*b.offset)[i] = x[i] - b.X;
      // Inertia about the centre, with the particles' own spin inertia.
      b.inertia = ordered_sum([&](std::size_t i) {
        return m[i] * (x[i] - b.X).squaredNorm() + (inertia ? (*inertia)[i] : 0.0);
      });
      if constexpr (D == 3)  // I = sum m (|r|^2 1 - r r^T) + the particles' own (2/5 m r^2) 1
        for (int p = 0; p < 3; ++p)
          for (int c = 0; c < 3; ++c)
            b.inertia_body[3 * p + c] = ordered_sum([&](std::size_t i) {
              const Vec<D> r = x[i] - b.X;
              const double diag = p == c ? r.squaredNorm() : 0.0;
              return m[i] * (diag - r[p] * r[c]) + (p == c && inertia ? (*inertia)[i] : 0.0);
            });
      // The body's initial spin from the particles' velocities and spins.
      const auto& v = s.velocity();
      const auto* w = s.angular_velocity;
      if constexpr (D == 2) {
        const double Lz = ordered_sum([&](std::size_t i) {
          const Vec<D> r = x[i] - b.X, u = v[i] - b.V;
          return m[i] * (r.x() * u.y() - r.y() * u.x()) +
                 (inertia && w ? (*inertia)[i] * (*w)[i][0] : 0.0);
        });
        b.Omega[0] = b.rotate ? Lz / b.inertia : 0.0;
      } else {
        for (int d = 0; d < 3; ++d)
          b.L[d] = ordered_sum([&](std::size_t i) {
            const Vec<D> r = x[i] - b.X;
            return r.cross(m[i] * (v[i] - b.V))[d] +
                   (inertia && w ? (*inertia)[i] * (*w)[i][d] : 0.0);
          });
        if (!b.rotate) b.L.setZero();
        b.Omega = omega_from_L(b);
      }
      b.initialised = true;
    }
    Vec<D> F;
    for (int d = 0; d < D; ++d)
      F[d] = ordered_sum([&](std::size_t i) { return m[i] * a[i][d]; });
    b.F = F;
    b.A = F / b.mass;
    for (int d = 0; d < D; ++d)
      if (!b.translate[d]) b.A[d] = 0.0;
    b.Alpha.setZero();
    if (b.rotate) {
      if constexpr (D == 2) {
        const auto* alpha = s.angular_acceleration;
        const double T = ordered_sum([&](std::size_t i) {
          const Vec<D> r = x[i] - b.X;
          const double own = (inertia && alpha) ? (*inertia)[i] * (*alpha)[i][0] : 0.0;
          return m[i] * (r.x() * a[i].y() - r.y() * a[i].x()) + own;
        });
        b.Alpha[0] = T / b.inertia;
      } else {
        const auto* alpha = s.angular_acceleration;
        for (int d = 0; d < 3; ++d)
          b.T[d] = ordered_sum([&](std::size_t i) {
            const Vec<D> tq = (x[i] - b.X).cross(m[i] * a[i]);
            return tq[d] + ((inertia && alpha) ? (*inertia)[i] * (*alpha)[i][d] : 0.0);
          });
      }
    }
    b.V += 0.5 * dt * b.A;
    if constexpr (D == 2) {
      b.Omega += 0.5 * dt * b.Alpha;
    } else if (b.rotate) {
      b.L += 0.5 * dt * b.T;
      b.Omega = omega_from_L(b);
    }
    place_rigid(s);
  }
};

}  // namespace upm
