// The fluid-fluid pair loop of sph/wcsph (Eq. 2 with the Morris viscosity, Monaghan's artificial
// viscosity and the density diffusion; the formulas are in wcsph.hpp), several pairs per
// instruction.
//
// Each particle's half stencil is a few ranges of consecutive ranks (NeighbourGrid::forward_rows).
// pair_rows() takes a range a vector at a time, with no gather: the particles' data are arrays in
// rank order (RowPack), so a vector of neighbours is one contiguous load per field. Candidates
// beyond the support, before the particle's own rank or past the range's end get a kernel
// gradient of exactly zero, so all their terms are zero. A pair's reaction on the neighbour is
// added to the block's buffer at the neighbour's rank, a vector at a time; the particle's own sum
// is the sum over its vectors' lanes. The same sums in the same order on any number of threads.
//
// Precision: the pair terms are in float (as in DualSPHysics): twice the lanes of double, and
// the divisions and square roots several times faster. The forces are summed in double, the
// density rates in float. Positions enter
// relative to the particle's own cell (plus the cells' offset), so a separation keeps float's
// relative precision however far the particle is from the origin; densities enter as
// rho - rho0. Built with Highway (libhwy) for each x86 instruction set, the CPU's best chosen at
// run time; without fused multiply-adds.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "engine/neighbour_grid.hpp"

namespace upm::sph {

// Padding after the last particle of a RowPack and after each block's buffer: at least the widest
// vector's lanes, so a vector at a range's end reads and writes inside the arrays.
constexpr std::size_t kRowPad = 64;

// What the pair loop reads of each fluid particle, in rank order, float.
template <int D>
struct RowPack {
  // Position relative to the origin of the particle's cell, the cell's integer coordinates,
  // velocity, rho - rho0, P / rho^2, speed of sound, mass, volume m / rho.
  std::vector<float> xl[D], cell[D], v[D], drho, p_rho2, sound, m, vol;
  void resize(std::size_t n);
};

// Constants of the pair terms (WcSph::interact).
struct RowConstants {
  double h, alpha_k;  // smoothing length, the kernel's normalisation alpha_D
  double rc2, close2, two_rho0;
  double eta2, visc4, diff, alpha;  // diff = 0 without diffusion
  double hydro_g;  // rho0 g_z / c0^2 (Fourtakas; 0 otherwise): rho^H_ab = hydro_g z_ab
  bool wendland;
};

// One block's buffer, structure of arrays: the sums of rank j at [j - s], s the block's first
// rank: the force of the fluid pairs (double: the same value is added to one particle and
// subtracted from the other), the density rate, and `close`, 1 where a fluid neighbour is closer
// than dx / 2.
struct RowSums {
  double* f[3];
  float* dr;
  float* close;
};

// Adds the fluid-fluid pair terms of the particles of ranks [s, e) to `out` (each pair once, its
// reaction included) and returns the largest -mu_ij of their approaching pairs.
template <int D>
double pair_rows(const NeighbourGrid<D>& grid, const typename NeighbourGrid<D>::Binned& cells,
                 const RowPack<D>& pk, std::size_t s, std::size_t e, const RowSums& out,
                 const RowConstants& k);
template <>
double pair_rows<2>(const NeighbourGrid<2>& grid, const NeighbourGrid<2>::Binned& cells,
                    const RowPack<2>& pk, std::size_t s, std::size_t e, const RowSums& out,
                    const RowConstants& k);
template <>
double pair_rows<3>(const NeighbourGrid<3>& grid, const NeighbourGrid<3>::Binned& cells,
                    const RowPack<3>& pk, std::size_t s, std::size_t e, const RowSums& out,
                    const RowConstants& k);

// The instruction set the vector pair loop runs on, Highway's name ("AVX3" is AVX-512, then
// "AVX2", "SSE4", ...): the best this CPU has among those it was built for. Each particle's own
// sum is taken over the vector's lanes, so the last bits of the results depend on the set (not on
// the thread count): runs and resumes are bit for bit the same on the same set.
const char* vector_target();

// Limits the vector pair loop to the instruction set `name` (a vector_target() name, any case)
// and those below it, for benchmarks; false if this CPU or build has no such target.
bool limit_vector_target(const std::string& name);

}  // namespace upm::sph
