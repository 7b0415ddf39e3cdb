// coupling/darcy — the Darcy drag between the SPH water and the DEM solids (Jiang, Chen & Qiu,
// Eq. 9-16), with Newton's third law exact for the drag.
//
// What it models: fluid and solid particles share space and exchange momentum only through a
// drag proportional to their relative velocity. For every fluid particle F and solid particle P
// closer than the kernel support 2h, one pair force
//   f_FP = -c_FP (v_F - v_P),  c_FP = beta m_F V_P W(|x_F - x_P|),  beta = g eta / K,
// acts on F, and -f_FP on P (Eq. 15-16 with V_P = m_P / rho_P; Eq. 16's a_P as printed conserves
// momentum only when V_P = V_F). K is read as a hydraulic conductivity [m/s] and eta as a
// dimensionless factor (default 1): a fluid particle inside a fixed porous body driven by a head
// gradient i (a body force g i) then seeps at v = K i / (eta S_F), S_F = sum_P V_P W_FP, which is
// Darcy's law v = K i where the solid's particles fill space (S_F = 1). S_F is written as the fluid
// field `solid_fraction`.
//
// Time integration (scheme = "implicit", the default): the drag rate beta reaches 1e5 /s (the
// Huangping slide, beta dt ~ 60 at the SPH step), so it is integrated over the whole step together
// with the other accelerations a (the integrator's kick-drift-kick):
//   M v_{n+1} = M v* - dt [L_theta v_{n+1} + L_{1-theta} v_n],   v* = v_n + dt/2 (a_n + a_{n+1}),
// L_theta the weighted graph Laplacian of the pairs with weights theta_FP c_FP (L v at F is
// sum_P theta c (v_F - v_P)). The pair weight theta(z) = 1 / (1 - e^-z) - 1 / z, z = z_F + z_P,
// z_F = dt sum_P c_FP / m_F (for a rigid body: the body's total over its mass), goes from 1/2
// (Crank-Nicolson, second order) for a resolved drag to 1 (backward Euler) for a stiff one, and
// makes the update exact for two particles alone and for a fluid particle in a fixed porous body:
// their relative velocity relaxes by exactly e^-z per step. Properties, for any dt:
//   - unconditionally stable (theta >= 1/2 on every pair: the update's eigenvalues lie in [-1, 1]);
//   - the steady seepage velocity is exact (L v = M a for any theta and dt);
//   - momentum is conserved: the pair terms cancel, and after the conjugate-gradient solve the
//     remaining residual's momentum is put back on the coupled fluid, so the discrete momentum
//     balance holds to round-off (the velocities to the solver tolerance).
// The symmetric positive definite system (M + dt L_theta) v = b is solved by Jacobi-preconditioned
// conjugate gradients over the coupled particles only, with rigid bodies as their V and Omega; a
// rigid body's fixed axes stay fixed. Reductions are deterministic, so the iteration count and the
// result do not depend on the thread count. v_n is kept in the field `velocity_prev`.
// Positions: the drift moves particles with v_n + dt/2 (a_n + d_n), d_n the last solve's drag
// acceleration (field `drag_acceleration`; for a rigid body, folded into its A and Alpha), and
// the solve takes dt/2 d_n off again: velocities are those of the update above, and a particle
// held by the drag against a large force (water under a floating body) does not creep dt^2 a / 2
// per step into the solid.
// scheme = "explicit": the drag is an ordinary acceleration at the half-step velocities, for
//   comparison; it is stable only while z_F + z_P < 2 on every pair (about beta dt (1 + rho_F /
//   rho_P) < 2 in a uniform mixture), and the run stops with a message before it diverges.
// Buoyancy (off by default; the paper has none): the water's pressure on a saturated porous
//   solid, on the solid alone: B_P = V_P rho_F phi (a_F - g), with V_P = m_P / rho_P (the bulk
//   volume) times 1 - n where the porosity n is given, a_F the kernel-weighted mean total
//   acceleration of the fluid neighbours in the last step (with the implicit drag's), and phi
//   the fluid's share of the support outside the walls (1 under water, 0 in air). It is
//   -V_P grad p less the drag's share on V_P, which the pair drag already carries: still water
//   lifts the grains by their Archimedes weight, a bed under steady seepage takes the head drop
//   once. No reaction on the fluid: the fluid particles sharing the solid's space hold the water
//   of its pores and of its grains both, and carry that water's weight already (the one exception
//   to Newton's third law here; total momentum changes by the buoyancy's impulse, carried by the
//   walls). Use it only for a body whose pores are filled with the fluid particles that share its
//   space (loose grains under water); for a dry or low-permeability body the water's pressure
//   already reaches it through the drag (the fluid cannot enter, so it pushes), and the term would
//   count it twice.
// Drag law (law = "ergun", for coarse grains, not in the paper): Ergun (1952), the pressure
//   gradient a U + b U^2 through a bed of grains of diameter D and porosity n, a = 150 mu (1 - n)^2
//   / (n^3 D^2), b = 1.75 rho_F (1 - n) / (n^3 D), read with U the fluid's velocity relative to
//   the solid (as K's v = K i above): the pair rate is (a + b |v_F - v_P|) / rho_F in place of
//   beta, with |v_F - v_P| of the pair at the start of the step, held over it. The solve stays
//   linear, so its stability and its exactness for a relaxing pair hold at any rate, and a steady
//   state (seepage, a terminal velocity) is Ergun's exactly: the held rate is then the rate at
//   the steady speed. The linear law is its b = 0 case (K = rho_F g / a).
// Displacement (off by default; the paper has none): the grains take up space in the water. Each
//   solid particle P enters the water's continuity and pressure sums as a particle of the
//   mixture with its own volume V_s = (1 - n) m_P / rho_P and the pore pressure P_P, the Shepard
//   mean of its fluid neighbours' pressures, on the drag's kernel:
//     d rho_F/dt += rho_F sum_P V_s (v_F - v_P) . grad_F W_FP,
//     a_F += -sum_P V_s (p_F + P_P) / rho_F grad_F W_FP,  the reaction V_F V_s (p_F + P_P) grad W
//     on P, and among the grains of a free set  a_P += -sum_Q V_s V_Q (P_P + P_Q) grad_P W_PQ /
//     m_P, and from the walls (Adami's pressure p_w, no reaction)  -sum_w V_s V_w (P_P + p_w) grad
//     W / m_P.
//   With the water's own pair sums (which give eps grad p + 2 p grad eps where the water fills a
//   fraction eps of the space) the water feels grad p / rho_F, and each grain -V_s grad p: the
//   locally averaged momentum balance (Anderson & Jackson 1967, as in the SPH-DEM of Robinson,
//   Ramaioli & Luding 2014) in the symmetric SPH form, Newton's third law pair by pair. The
//   continuity term is the mixture's volume flux (water and grains), so grains moving into the
//   water compress it and its pressure pushes it out of their way: a slide lifts the water by the
//   grains' volume. (The factor 1 / eps of the exact pore-water continuity is left out: it
//   would make the pore water stiffer by 1 / eps, a change of the artificial sound speed.) It
//   replaces buoyancy (the same pressure on the grains, now with its reaction on the water).
//   The drag on the water is then eps = 1 - (1 - n) S_F times the bed's pressure drop on the
//   superficial speed eps |v_F - v_P| (the water is eps of the volume and takes eps of the
//   pressure gradient: Gidaspow's form), Ergun's with the local porosity eps in a and b. Water
//   that starts in a grain's cell holds eps of its own (its mass scaled at set-up), so both start
//   filling the space once. sph/wcsph floors the density of water beside grains at its density
//   limit, not rho0 (the clipped pressure's floor would keep every expansion where the water leaves
//   the grains as new volume). The pore pressure is written as the solid field `pore_pressure`.
// Kernel: the scene's (/kernel), the one the SPH fluid uses; support 2h.
//
// Parameters (/modules/coupling/darcy): law, permeability K [m/s] and eta [-] (darcy),
//   grain_diameter D [m], porosity n [-] and fluid_viscosity nu [m^2/s] (ergun), scheme, buoyancy,
//   displacement, tolerance [-], max_iterations.
// Reads: fluid position, velocity, mass, density, acceleration and the walls' volumes (buoyancy);
// solid sets' position,
//   velocity, mass, density; with displacement the fluid's and the walls' pressure (the SPH
//   pre-pass). Writes:
//   fluid solid_fraction, darcy_acceleration (explicit drag, displacement) and displacement_drho
//   (displacement), <set>/darcy_acceleration (explicit drag, buoyancy, displacement) and
//   <set>/pore_pressure (displacement); in the kick, the velocities of the coupled particles and
//   rigid bodies.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/kernels.hpp"
#include "engine/module.hpp"
#include "engine/neighbour_grid.hpp"
#include "engine/particles.hpp"

namespace upm::coupling {

template <int D>
class Darcy final : public Module<D> {
 public:
  using V = Vec<D>;
  using R = Rot<D>;
  static schema::Json parameters(int dim);
  Darcy(const schema::Json& params, const schema::Json& scene);

  std::string key() const override { return "coupling/darcy"; }
  // With grains coarser than the water the drag bins into its own, coarser grid (grid_), so the
  // scene's stays at the water's kernel.
  double interaction_radius() const override { return own_grid_ ? 0.0 : 2.0 * h_; }
  void setup(Scene<D>& sc) override;
  void compute(Scene<D>& sc) override;
  std::vector<std::string> writes() const override;
  bool has_velocity_solve() const override { return implicit_; }
  void velocity_solve(Scene<D>& sc, double dt) override;
  schema::Json info() const override;
  schema::Json save_state() const override;
  void load_state(const schema::Json& state) override;

  // theta(z) = 1 / (1 - e^-z) - 1 / z: the pair weight that makes the update exact for one pair.
  static double theta(double z);

 private:
  // The vectors of the conjugate-gradient solve, one slot each.
  enum Slot { X, Res, Z, P, Q, B, kSlots };
  struct Pair {
    Index f;          // fluid slot
    Index j;          // solid slot
    std::uint32_t k;  // solid set (index into solids_)
    double c;         // beta m_F V_P W [kg/s; kg/(m s) per unit thickness in 2D]
    double theta;     // set in the solve
  };
  struct Solid {
    Solid() {
      for (auto& a : bv)
        a.setZero();
      for (auto& a : bw)
        a.setZero();
      inertia.setIdentity();
    }
    ParticleSet<D>* set = nullptr;
    std::vector<V>* acc = nullptr;          // darcy_acceleration
    std::vector<V>* v_prev = nullptr;       // velocity at the end of the last step
    std::vector<V>* drag = nullptr;         // the last solve's drag acceleration (free sets)
    std::vector<double>* pore_p = nullptr;  // displacement: the Shepard mean fluid pressure
    V body_drag = V::Zero();                // a rigid body's: (V_{n+1} - V*) / dt
    R body_spin_drag = R::Zero();           // and (Omega_{n+1} - Omega*) / dt (3D: of L)
    std::vector<Index> start;    // pairs of each slot (transpose): start[j] .. start[j+1]
    std::vector<Index> pairs;    // indices into pairs_, by slot then fluid slot
    std::vector<Index> coupled;  // slots with at least one pair, in (cell, id) order
    const typename NeighbourGrid<D>::Binned* cells = nullptr;  // its bins this evaluation
    std::vector<Index> body_pairs;  // all its pairs, by coupled slot (the rigid sums' order)
    double c_total = 0;             // sum of the set's pair coefficients
    // Solve state: per slot for a free set, the body's V and Omega for a rigid one.
    std::array<std::vector<V>, kSlots> v;
    std::vector<double> diag;
    std::vector<double> z;
    bool rigid = false;
    std::array<bool, D> free_axis{};
    bool spin = false;
    std::array<V, kSlots> bv;
    std::array<R, kSlots> bw;
    V bdiag = V::Zero();
    R wdiag = R::Zero();
    Eigen::Matrix<double, R::RowsAtCompileTime, R::RowsAtCompileTime> inertia;  // world frame
  };

  using Binned = typename NeighbourGrid<D>::Binned;
  const NeighbourGrid<D>& grid(const Scene<D>& sc) const { return own_grid_ ? grid_ : sc.grid; }
  template <class Kernel>
  void build_pairs(Scene<D>& sc, const Kernel& kernel);
  void explicit_forces(double dt);
  template <class Kernel>
  void buoyancy(Scene<D>& sc, const Kernel& kernel);
  template <class Kernel>
  void displacement(Scene<D>& sc, const Kernel& kernel);
  // The velocity of solid particle j of set k in solve slot s (a rigid body's V + Omega x r).
  V solid_velocity(const Solid& S, Index j, int s) const;
  void apply(double dt, int src, int dst);  // dst = (M + dt L_theta) src
  void solve_pcg(double dt);  // conjugate gradients to tolerance; the solution in slot X
  void solve_rigid(double dt, std::size_t k);  // exact, body k alone: the fluid eliminated
  double dot(int a, int b) const;
  void axpy(int y, double alpha, int x);  // y += alpha x
  void xpay(int y, double beta, int x);   // y = x + beta y
  void precondition(int src, int dst);
  void mask(int s);  // zeroes a rigid body's fixed axes
  void copy_prev();
  void initial_fluid_fraction(Scene<D>& sc);  // displacement: the water among the grains at t = 0
  void remove_drift_drag(double dt);

  // Parameters.
  double K_, eta_, beta_, tol_;
  bool direct_ = true;  // /solver: the exact solve where one rigid body alone is coupled
  bool ergun_ = false;
  double ergun_a_ = 0, ergun_b_ = 0, rho_fluid_ = 1000;
  double ergun_mu_ = 1e-3, ergun_d_ = 0.01;  // the water's dynamic viscosity, the grains' D
  double wall_volume_ = 0;                   // a wall particle's volume, spacing^D
  // Ergun's pair rate with the local porosity eps (displacement), at relative speed `speed`.
  double local_ergun_rate(double eps, double speed) const;
  double solid_share_ = 1;  // of a solid particle's bulk volume: 1 - porosity, 1 without one
  int max_iter_;
  bool implicit_ = true, buoyancy_ = false, displacement_ = false;
  KernelKind kernel_ = KernelKind::WendlandC2;
  double h_;
  // The drag's own grid (cells 2 h_), where h_ is longer than the water's kernel, and its bins
  // of the fluid, the walls and the solids, rebuilt at each evaluation.
  bool own_grid_ = false;
  NeighbourGrid<D> grid_;
  Binned fluid_bins_, wall_bins_;
  std::vector<Binned> solid_bins_;  // parallel to solids_
  // The bins this evaluation searches (the scene's or the own grid's), set in compute().
  const Binned* fluid_cells_ = nullptr;
  const Binned* wall_cells_ = nullptr;
  // Handles.
  ParticleSet<D>* fluid_ = nullptr;
  std::vector<V>* fluid_acc_ = nullptr;
  std::vector<V>* fluid_v_prev_ = nullptr;
  std::vector<V>* fluid_drag_ = nullptr;
  std::vector<double>* fraction_ = nullptr;
  std::vector<double>* fluid_pressure_ = nullptr;  // displacement: the SPH pre-pass's
  std::vector<double>* disp_drho_ = nullptr;       // displacement: the density rate
  std::vector<Solid> solids_;
  std::vector<std::string> walls_to_water_;  // solid sets the SPH takes as walls: not coupled
  // Pairs of the current step, grouped by fluid slot (CSR).
  std::vector<Index> f_start_;
  std::vector<std::uint8_t> near_solid_;  // per grid cell: next to a solid particle
  std::vector<Pair> pairs_;
  std::vector<Index> f_coupled_;
  std::array<std::vector<V>, kSlots> fv_;
  std::vector<double> fdiag_, fz_;
  // Statistics (carried by checkpoints so a resumed summary is the uninterrupted one).
  long long solves_ = 0, iterations_ = 0, max_iterations_seen_ = 0, direct_solves_ = 0;
  double z_max_ = 0;
  long long pairs_max_ = 0;
};

}  // namespace upm::coupling
