// sph/wcsph — weakly-compressible SPH water with fixed wall particles.
//
// What it models (Jiang, Chen & Qiu, Eq. 1-4; Monaghan 1994):
//   continuity   d rho_a/dt = sum_b m_b (v_a - v_b) . grad_a W_ab  + D_a           (Eq. 2)
//   momentum     d v_a/dt   = -sum_b m_b (P_a/rho_a^2 + P_b/rho_b^2 + Pi_ab) grad_a W_ab
//                             + sum_b m_b 4 nu (x_ab . grad_a W_ab) / ((rho_a + rho_b)(r^2 +
//                             eta^2)) v_ab
//                             + g                                                     (Eq. 2)
//   state        P = B ((rho/rho0)^gamma - 1), B = rho0 c0^2 / gamma, gamma = 7          (Eq. 3)
//   kernel       the scene's: Wendland C2 or the cubic spline (Eq. 4), support 2h.
// Laminar viscosity: Morris et al. (1997) in the form of Lo & Shao (2002), nu = kinematic
// viscosity. Artificial viscosity Pi_ab (Monaghan 1992): -alpha cbar mu_ab / rhobar for approaching
// pairs,
//   mu_ab = h v_ab . x_ab / (r^2 + eta^2), eta^2 = 0.01 h^2.
// Density diffusion D_a = 2 delta h c0 sum_b V_b psi_ab (x_ab . grad_a W_ab) / (r^2 + eta^2), with
//   psi_ab = (rho_a - rho_b) - rho^H_ab (Fourtakas et al. 2019, the default: the hydrostatic part
//   rho^H_ab = rho0 (g . x_ab) / c0^2 is removed, so a column at rest is not diffused away), or
//   psi_ab = rho_a - rho_b (Molteni & Colagrossi 2009; distorts a hydrostatic column near walls).
//   Fluid-fluid pairs only. rho^H_ab is the linearised Tait relation, exact to O((rho0 g r/B)^2),
//   about 1e-6 here.
// Walls: fixed particles, pressure from Adami, Hu & Adams (2012):
//   P_w = (sum_f P_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf, clipped at 0,
//   rho_w from the inverse equation of state, wall volume dx^D, wall velocity 0 in the viscous
//   terms (no slip). In the fluid-wall pressure term the fluid particle's pressure enters as
//   max(P_a, 0): no suction at walls. Computed in this module's pre-pass node, together with the
//   fluid's equation of state.
// Solid walls (solid_walls): rigid solid sets that are walls to the water, moving with their body:
//   the same terms with the particle's acceleration a_w = A + alpha x r + Omega x (Omega x r) in
//   place of 0 in P_w (g - a_w) and its velocity in place of 0 in the viscous, artificial-viscosity
//   and continuity terms (before the body's first kick, gravity on its free axes for a_w). Each
//   body particle sums minus the pair force its fluid neighbours got from it (the same function, so
//   equal and opposite to round-off) into its field sph_acceleration (force / its mass), which the
//   rigid body's kick sums with the DEM's. coupling/darcy leaves these sets out.
// Tension: by default (negative_pressure = "clip") the fluid pressure is clipped at 0 and the
//   density floored at rho0: a free surface carries no tension, and a splash re-entering the bulk
//   or meeting a wall builds pressure at once. With "keep", the density is floored at
//   rho0 (1 - density_limit) instead, and so is it with "clip" beside grains that displace the
//   water (coupling/darcy displacement; solid_fraction > 0), where the density follows the space
//   the grains leave. Compression beyond density_limit stops the run.
// Initial state: hydrostatic, P = rho0 |g| (surface - z) column by column (or from one
//   still_water_level for all columns, for water under a floating body), rho from the inverse
//   Tait relation, mass rho dx^D (times the fluid fraction where displacing grains share the
//   cell, coupling/darcy), so a scene at rest starts at rest.
// Speed of sound: c0 if given, else 10 max(v_expected, sqrt(|g| H)), H the fluid's height range and
//   v_expected = max(sqrt(2 |g| H), initial speeds) unless given.
// Time-step limits: acoustic h / (c_max + mu_max), force sqrt(h / |a|_max) (both times /time/cfl),
//   viscous 0.125 h^2 / nu.
// Precision: the fluid-fluid pair terms are computed in float, several pairs per instruction
//   (pair_rows.hpp; about 1e-7 of the terms, tested against the equations in double); the pair
//   forces are summed in double (momentum to round-off); positions, velocities and densities
//   are integrated in double; the fluid-wall pairs are double.
// Defaults (the scene's /kernel Wendland C2, alpha = 0.01, Fourtakas delta = 0.1, nu = 1e-6,
//   clipped tension): the dam break and the tank stay stable and accurate with them; docs/sph.md
//   has the measurements.
//
// Parameters (/modules/sph/wcsph): c0 [m/s], expected_max_velocity [m/s], gamma, viscosity
//   [m^2/s], artificial_viscosity [-], density_diffusion, delta [-], negative_pressure,
//   still_water_level [m], max_paired_fraction [-], density_limit [-], solid_walls [set names].
//   The kernel is the scene's (/kernel, engine/kernels.hpp).
// Reads: fluid position, velocity, mass; walls position; solid walls' position, velocity and rigid
//   body. Writes: fluid pressure and density (the floor, pre-pass), sph_acceleration, drho; walls
//   pressure and density; solid walls' pressure (pre-pass) and sph_acceleration.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/kernels.hpp"
#include "engine/module.hpp"
#include "engine/particles.hpp"
#include "modules/sph/pair_rows.hpp"

namespace upm::sph {

enum class Diffusion { None, Fourtakas, Molteni };

template <int D>
class WcSph final : public Module<D> {
 public:
  using V = Vec<D>;
  static schema::Json parameters(int dim);
  WcSph(const schema::Json& params, const schema::Json& scene);

  std::string key() const override { return "sph/wcsph"; }
  double interaction_radius() const override { return 2.0 * h_; }
  void setup(Scene<D>& sc) override;
  bool has_prepass() const override { return true; }
  void prepass(Scene<D>& sc) override;
  std::vector<std::string> prepass_writes() const override;
  void compute(Scene<D>& sc) override;
  std::vector<std::string> writes() const override;
  void dt_limits(std::vector<DtLimit>& out) const override;
  double stored_energy(const Scene<D>& sc) const override;
  schema::Json info() const override;
  schema::Json save_state() const override;
  void load_state(const schema::Json& state) override;

  double c0() const { return c0_; }
  double rho0() const { return rho0_; }

 private:
  // The Tait equation of state inverted: the density at pressure p, rho0 (1 + p / B)^(1/gamma).
  double density_at(double p) const { return rho0_ * std::pow(1.0 + p / B_, 1.0 / gamma_); }
  // The Tait fluid's speed of sound at rho = ratio rho0: c0 ratio^((gamma - 1) / 2).
  double sound_speed(double ratio) const {
    return gamma_ == 7.0 ? c0_ * ratio * ratio * ratio
                         : c0_ * std::pow(ratio, 0.5 * (gamma_ - 1.0));
  }
  template <class Kernel>
  void interact(Scene<D>& sc, const Kernel& kernel);
  // A set the water sees as a wall: the fixed walls, or a rigid solid set (solid_walls) that
  // moves with its body and takes the water's force.
  struct Boundary {
    ParticleSet<D>* set = nullptr;
    bool moving = false;
    std::vector<double>* pressure = nullptr;    // the set's output field
    std::vector<double>* rho = nullptr;         // the walls' density field, or own_rho below
    std::vector<V>* force = nullptr;            // moving: the water's force / the particle's mass
    std::vector<double> p_rho2, mass, own_rho;  // per step, slot order
    std::vector<V> a_wall;                      // moving: each particle's acceleration (Adami)
    std::vector<std::uint8_t> near;  // per cell: 1 where a particle of the set is in reach
  };
  template <class Kernel>
  void wall_pressure(Scene<D>& sc, const Kernel& kernel, Boundary& b);

  // Parameters.
  KernelKind kernel_;
  Diffusion diffusion_;
  double gamma_, nu_, alpha_, delta_, density_limit_, max_paired_;
  double c0_given_ = 0, v_expected_given_ = 0;
  bool clip_negative_ = false;
  bool level_given_ = false;
  double level_ = 0;
  // Derived.
  double h_, dx_, rho0_ = 1000, c0_ = 0, B_ = 0, H_ = 0, v_expected_ = 0;
  V g_;
  // Handles, looked up once in setup().
  ParticleSet<D>* fluid_ = nullptr;
  ParticleSet<D>* walls_ = nullptr;
  std::vector<std::string> solid_walls_;  // names of the rigid sets that are walls to the water
  std::vector<Boundary> bounds_;          // the walls first, then solid_walls_ in order
  std::vector<V>* acc_ = nullptr;
  std::vector<double>* drho_ = nullptr;
  std::vector<double>* pressure_ = nullptr;
  // The pair loop takes each pair once and adds its reaction to the other particle. The ranks are
  // cut into blocks of fixed length (not by thread), each summing into its own buffer over its
  // ranks and the ranks after them that its half stencils reach; each particle's sum is then its
  // block's buffer plus the earlier blocks' overlaps, in block order: the same sums in the same
  // order on any number of threads.
  struct Sum {
    V a;
    double dr;
    std::uint32_t close;
  };
  // The blocks' buffers, structure of arrays (pair_rows.hpp), each block's followed by kRowPad
  // entries of padding: the fluid pairs' forces, the density rates, the close flags.
  std::vector<double> sum_f_[D];
  std::vector<float> sum_dr_, sum_close_;
  // What the vector pair loop reads of each fluid particle, float, in rank order (the neighbour
  // grid's (cell, id) order), so a cell's neighbours are contiguous; written by the pre-pass.
  RowPack<D> rows_;
  std::string checkpoint_target_;  // the vector_target of the checkpoint resumed from, if any
  std::vector<std::size_t> block_start_;                 // nb + 1 ranks
  std::vector<std::size_t> reach_, offset_, reach_max_;  // per block
  double buffer_max_ = 0;  // the largest total of the blocks' buffers over the run, per particle
  // Limits from the last compute().
  double c_max_ = 0, mu_max_ = 0, a_max_ = 0;
  // Run maxima: flow speed over c0, fraction of paired particles.
  double mach_max_ = 0, paired_max_ = 0;
};

}  // namespace upm::sph
