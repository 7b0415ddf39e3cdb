// dem/hertz_mindlin — DEM contacts between solid particles and with analytic walls.
//
// What it models (Jiang, Chen & Qiu, Eq. 5-8, with the standard law where Eq. 6 as printed is not
// Hertz-Mindlin: k_n there lacks delta^(1/2), and k_t has (1-nu^2)/G where Mindlin has (2-nu)/G):
//   normal      F_n = (4/3) E* sqrt(R*) delta^(3/2) - gamma_n v_n, clipped at F_n >= 0 (no
//               tension; the damping is calibrated for the clipped law, see below)
//               1/E* = (1-nu_a^2)/E_a + (1-nu_b^2)/E_b, 1/R* = 1/r_a + 1/r_b (a rigid wall: 0, 0)
//   tangential  k_t = 8 G* sqrt(R* delta), 1/G* = (2-nu_a)/G_a + (2-nu_b)/G_b, G = E / (2 (1+nu));
//               F_t = -k_t xi - gamma_t v_t with the tangential displacement xi kept per contact
//               across steps and neighbour rebuilds (rotated into the current tangent plane),
//               Coulomb limit |F_t| <= mu F_n (Eq. 7). While sliding, xi is reset so that the
//               spring alone carries the sliding force (xi = -F_t / k_t); resetting it to
//               -(F_t + gamma_t v_t) / k_t, as LIGGGHTS does, flips the force early in a contact,
//               where k_t grows fast (measured: an oblique impact lost 18 % of its impulse).
//   dashpots    gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* delta), and the same
//               with S_t = 8 G* sqrt(R* delta) (Tsuji et al. 1992 in the form LIGGGHTS uses,
//               gran/hertz/history). With F_n clipped at 0 the restitution of that form is not
//               exactly e; beta is calibrated instead: e(beta) of the dimensionless clipped law
//               x'' = -max(0, x^(3/2) + sqrt(5) |beta| x^(1/4) x') is integrated once and inverted,
//               so the measured restitution equals the input e for any speed.
//   side walls  optional, 2D, not in the paper: the friction of a narrow flume's side walls on
//               each free grain's slice across it, mu_w K p over the width W: a deceleration
//               mu_w K (r / W) sum(F_n) / m against v, never reversing it (p = r sum(F_n) /
//               (2 A) is the grain's mean in-plane contact stress, A its cell)
//   rolling     optional, not in the paper: T_r = -mu_r R* F_n w_r/|w_r| (constant directional
//               torque, Zhou et al. 1999), w_r the relative spin's part in the contact plane (in 3D
//               the twist about n rolls nothing and is not resisted), capped so one step never
//               reverses it; without it a sphere on a floor rolls on for ever
//   motion      F = sum (F_n n + F_t), T = sum (-r_a n) x F_t, dv/dt = F/m, dw/dt = T/I (Eq. 7-8)
// 2D convention: a particle stands for its dx x dx cell at the bulk density, mass per unit
//   thickness rho dx^2; its contacts are those of a sphere of diameter dx (radius dx/2) with the
//   3D law evaluated for the cell's mass rho dx^3 and divided by the reference thickness dx, so
//   forces are per unit thickness like the fluid's. Moment of inertia I = (2/5) m r^2 (a sphere's
//   ratio), in 2D and 3D. In 3D the mass is rho dx^3 ("cell", a body of particles has its true
//   mass) or the sphere's rho (pi/6) dx^3 ("sphere", for single-grain benchmarks).
// Walls: analytic, from /sets/walls: in 2D the tanks' inner faces and the polylines as segments
//   (a vertex contact counts once, and only when no segment next to it touches the particle),
//   in 3D the tanks' inner faces. A 2D gate (optional, not in the paper) is one more segment, with
//   its ends, that moves at a given velocity from the release time on (the contact takes the
//   grain's velocity relative to it) until it has moved its travel, when it is gone.
// Time step: the Rayleigh time t_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766), times /time/cfl.
//   A rigid clump (no internal contacts) gets t_R sqrt(m_eff / (N_s m)): its whole mass (m_eff,
//   less with rotation) on the springs of its N_s surface particles. With `substeps` = n > 1 the
//   free grains are advanced in n sub-steps per step (multiple time stepping,
//   engine/integrator.hpp) under their contacts alone, gravity and the fluid's drag held over the
//   step; the limit then bounds the sub-step, and the step may be n t_R cfl (substeps = 0: as many
//   as each step needs, at most 64, so that the other modules bound the step). The contacts are
//   found in the step's neighbour grid in every sub-step; the step is bounded so that the fastest
//   grain travels at most half the cell's margin beyond the contact range.
//
// Parameters (/modules/dem/hertz_mindlin): materials/<set> (youngs_modulus [Pa], poisson [-],
//   mass), materials/walls (rigid, or youngs_modulus and poisson), interactions [{sets, friction,
//   restitution}], max_overlap [-], substeps.
// Reads: solid sets' position, velocity, angular velocity, mass. Writes: <set>/dem_acceleration,
//   <set>/angular_acceleration, <set>/contacts.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/module.hpp"
#include "engine/particles.hpp"

namespace upm::dem {

// Calibrated damping: the beta (< 0) whose clipped Hertz contact rebounds with restitution e.
double beta_for_restitution(double e);
// The restitution of the clipped law for a given beta (for tests).
double restitution_for_beta(double beta);

template <int D>
struct ContactList {
  // Room for a dense packing's contacts and some walls (a disc touches at most 6 equal discs, a
  // sphere 12). A particle with more contacts than this stops the run (their tangential history
  // would be lost): it only happens when overlaps are far beyond the contact law's range.
  static constexpr int kCapacity = D == 2 ? 10 : 18;
  std::array<std::int64_t, kCapacity> key;
  std::array<Vec<D>, kCapacity> xi;
  int count = 0;
};

struct Material {
  double E = 0, nu = 0, G = 0;
  bool rigid = false;
  bool sphere_mass = false;  // 3D: the particle's mass is its sphere's, not its dx^3 cell's
};

struct PairLaw {
  double E_star = 0, G_star = 0, friction = 0, beta = 0, restitution = 1, rolling = 0;
  double held_friction = -1;  // friction before the release time (< 0: the same as after)
};

template <int D>
class HertzMindlin final : public Module<D> {
 public:
  using V = Vec<D>;
  using R = Rot<D>;
  static schema::Json parameters(int dim);
  HertzMindlin(const schema::Json& params, const schema::Json& scene);

  std::string key() const override { return "dem/hertz_mindlin"; }
  // The contacts search the scene's grid with a stencil wide enough for the largest grains
  // (stencil_), so coarse grains do not widen the cells the water's kernel searches.
  double interaction_radius() const override { return 0.0; }
  void setup(Scene<D>& sc) override;
  void compute(Scene<D>& sc) override;
  std::vector<std::string> writes() const override;
  void dt_limits(std::vector<DtLimit>& out) const override;
  double stored_energy(const Scene<D>& sc) const override;
  schema::Json info() const override;
  schema::Json summary() const override;
  schema::Json save_state() const override;
  void load_state(const schema::Json& s) override;

 private:
  struct Segment {
    Vec<2> a, b;
    int object, index;
  };
  struct Face {  // 3D: an axis-aligned rectangle, normal axis `axis`, inward sign
    int axis;
    double coord;
    Vec<3> lo, hi;
    int object, index;
  };
  struct SolidSet {
    ParticleSet<D>* set;
    std::size_t scene_index;
    Material material;
    std::vector<V>* acc;
    std::vector<ContactList<D>>* contacts;
    std::vector<ContactList<D>> next;  // double buffer
    std::vector<double> elastic;       // per-particle share of the elastic energy
    std::vector<double> deepest;       // each particle's deepest overlap, and with whom
    std::vector<std::int64_t> deepest_key;
    std::vector<int> found;  // each particle's contacts this evaluation
    double radius;           // half the set's spacing
    double mass_factor;      // mass used by the contact law / stored mass (its spacing in 2D,
                             // 1 in 3D)
    double t_rayleigh;
  };
  const PairLaw& law(std::size_t a, std::size_t b) const { return laws_[a * n_mat_ + b]; }
  double rigid_factor(const ParticleSet<D>& s, std::size_t material) const;
  void evaluate(Scene<D>& sc, double dt, double now);

  std::vector<Material> materials_;  // the solid sets in solid_names_ order, then the walls
  std::vector<double> spacing_;      // each solid set's lattice pitch, its grains' diameter
  double dx_max_ = 0, max_overlap_ = 0, release_time_ = 0;
  double settling_damping_ = 0;
  double side_wall_rate_ = 0;  // 2D side walls: friction x stress_ratio / width (0: none), x r
  int substeps_ = 1;           // 0: as many as each step needs (Scene::substep_rule)
  int substeps_used_ = 0;      // the most sub-steps one step took (substeps = 0)
  double vmax_ = 0;            // with sub-steps: the fastest solid at the last step's end
  double reach_ = 0;           // the stencil's half-width less the largest contact range 2 r
  int stencil_ = 1;            // the contact search's stencil half-width, in grid cells
  static constexpr int kMaxStencil = 8;
  std::vector<std::string> solid_names_;
  std::vector<SolidSet> solids_;
  std::vector<PairLaw> laws_;  // n_mat x n_mat, the last material is the walls
  std::size_t n_mat_ = 0;
  std::vector<Segment> segments_;
  std::vector<Vec<2>> vertices_;                     // 2D polyline vertices (for vertex contacts)
  std::vector<std::array<int, 2>> vertex_segments_;  // adjacent segments (-1 if none)
  std::vector<Face> faces_;
  struct Gate {  // 2D: a segment a-b that moves at `velocity` from the release for `travel`
    Vec<2> a = Vec<2>::Zero(), b = Vec<2>::Zero(), velocity = Vec<2>::Zero();
    double travel = 0;
    double friction = -1;  // < 0: the walls' law's (before the release, held_friction wins)
    bool on = false;
  };
  Gate gate_;
  // Statistics.
  double contact_sum_ = 0;
  long long evaluations_ = 0;
  int max_contacts_ = 0;  // the most contacts one particle had, over the run
};

}  // namespace upm::dem
