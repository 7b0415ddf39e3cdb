// The vector pair loop (pair_rows.hpp), compiled once per instruction set by Highway's
// foreach_target: this file includes itself through HWY_TARGET_INCLUDE. Built with
// -ffp-contract=off (modules/CMakeLists.txt), so no target fuses a multiply and an add.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "modules/sph/pair_rows.cpp"
#include <hwy/foreach_target.h>  // must come before highway.h
#include <hwy/highway.h>

#include "modules/sph/pair_rows.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace upm::sph {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

template <int D, bool Wendland>
HWY_INLINE double rows_body(const NeighbourGrid<D>& grid,
                            const typename NeighbourGrid<D>::Binned& cells, const RowPack<D>& pk,
                            std::size_t s, std::size_t e, const RowSums& out,
                            const RowConstants& k) {
  const hn::ScalableTag<float> df;
#if HWY_TARGET == HWY_SCALAR
  const hn::Rebind<double, decltype(df)> dd;  // one lane: the "upper half" is zero
#else
  const hn::Half<decltype(df)> dh;
  const hn::Rebind<double, decltype(dh)> dd;  // half as many lanes, double
#endif
  using VF = hn::Vec<decltype(df)>;
  using VD = hn::Vec<decltype(dd)>;
  const std::size_t Nd = hn::Lanes(dd);
  const std::size_t N = hn::Lanes(df);
  HWY_ASSERT(N <= kRowPad);  // the padding covers a vector past any range's end
  const float inv_h_s = static_cast<float>(1.0 / k.h);
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f), two = hn::Set(df, 2.0f);
  const VF h = hn::Set(df, static_cast<float>(k.h)), inv_h = hn::Set(df, inv_h_s);
  const VF inv_2h = hn::Set(df, 0.5f * inv_h_s);
  const VF rc2 = hn::Set(df, static_cast<float>(k.rc2));
  const VF close2 = hn::Set(df, static_cast<float>(k.close2));
  const float cell_size = static_cast<float>(grid.cell_size());
  const VF L = hn::Set(df, cell_size);
  const VF two_rho0 = hn::Set(df, static_cast<float>(k.two_rho0));
  const VF eta2 = hn::Set(df, static_cast<float>(k.eta2));
  const VF visc4 = hn::Set(df, static_cast<float>(k.visc4));
  const VF diff = hn::Set(df, static_cast<float>(k.diff));
  // rho^H_ab = (rho0 / c0^2) g . x_ab, gravity along the last axis (WcSph checks it).
  const VF hyd_g = hn::Set(df, static_cast<float>(k.hydro_g));
  const VF alpha = hn::Set(df, static_cast<float>(k.alpha));
  // The kernels' constant factors (kernels.hpp): Wendland C2 F = -5 alpha_D / h^2 t^3; the cubic
  // spline F = c (-3 + 2.25 q) for q < 1 and -0.75 c (2 - q)^2 / q below q = 2, c = alpha_D / h^2.
  const float ak = static_cast<float>(k.alpha_k);
  const VF fw = hn::Set(df, -5.0f * ak * inv_h_s * inv_h_s);
  const VF fc = hn::Set(df, ak * inv_h_s * inv_h_s);
  const VF fc_out = hn::Set(df, -0.75f * ak * inv_h_s * inv_h_s);
  const float* HWY_RESTRICT xl_p[D];
  const float* HWY_RESTRICT cell_p[D];
  const float* HWY_RESTRICT v_p[D];
  for (int d = 0; d < D; ++d) {
    xl_p[d] = pk.xl[d].data();
    cell_p[d] = pk.cell[d].data();
    v_p[d] = pk.v[d].data();
  }
  const float* HWY_RESTRICT drho_p = pk.drho.data();
  const float* HWY_RESTRICT p_p = pk.p_rho2.data();
  const float* HWY_RESTRICT c_p = pk.sound.data();
  const float* HWY_RESTRICT m_p = pk.m.data();
  const float* HWY_RESTRICT vol_p = pk.vol.data();
  VF mu_max = zero;
  typename NeighbourGrid<D>::Ranges rows;
  int nr = 0;
  std::uint32_t prev_cell = ~0u;
  for (std::size_t i = s; i < e; ++i) {
    VF xi[D], vi[D];
    VD fi_lo[D], fi_hi[D];  // the force on i, double
    for (int d = 0; d < D; ++d) {
      xi[d] = hn::Set(df, pk.xl[d][i]);
      vi[d] = hn::Set(df, pk.v[d][i]);
      fi_lo[d] = fi_hi[d] = hn::Zero(dd);
    }
    const VF ci0 = hn::Set(df, pk.cell[0][i]);
    const VF drho_i = hn::Set(df, pk.drho[i]), p_i = hn::Set(df, pk.p_rho2[i]),
             c_i = hn::Set(df, pk.sound[i]), m_i = hn::Set(df, pk.m[i]),
             vol_i = hn::Set(df, pk.vol[i]);
    const VF rho_i2 = two_rho0 + drho_i;  // rho_i + rho0
    VF dr_i = zero, close_i = zero;
    // The particles of a cell share their ranges but for the own row's start (rank i + 1).
    const std::uint32_t cell = cells.cell[cells.sorted[i]];
    if (cell != prev_cell) {
      nr = grid.forward_rows(static_cast<Index>(i), cells, rows);
      prev_cell = cell;
    }
    rows[0].first = static_cast<Index>(i + 1);
    for (int r = 0; r < nr; ++r) {
      const std::size_t first = static_cast<std::size_t>(rows[r].first);
      const std::size_t last = static_cast<std::size_t>(rows[r].second);
      if (first >= last) continue;
      // A range is one row of cells along x: beyond x, its particles share their cell, so that
      // part of the cells' offset is one number per range.
      VF off[D];
      for (int d = 1; d < D; ++d)
        off[d] = hn::Set(df, (pk.cell[d][i] - cell_p[d][first]) * cell_size);
      for (std::size_t j0 = first; j0 < last; j0 += N) {
        const auto in_range = hn::FirstN(df, last - j0);
        VF dx[D], dv[D];
        VF r2 = zero, vr = zero;
        dx[0] = (xi[0] - hn::LoadU(df, xl_p[0] + j0)) + (ci0 - hn::LoadU(df, cell_p[0] + j0)) * L;
        for (int d = 1; d < D; ++d)
          dx[d] = (xi[d] - hn::LoadU(df, xl_p[d] + j0)) + off[d];
        for (int d = 0; d < D; ++d) {
          dv[d] = vi[d] - hn::LoadU(df, v_p[d] + j0);
          r2 = r2 + dx[d] * dx[d];
          vr = vr + dv[d] * dx[d];
        }
        const auto active = hn::And(in_range, r2 < rc2);
        const VF r = hn::Sqrt(r2);
        VF F;
        if constexpr (Wendland) {
          const VF t = one - r * inv_2h;  // 1 - q / 2
          F = fw * t * t * t;
        } else {
          const VF q = r * inv_h;
          const VF t = two - q;
          F = hn::IfThenElse(q < one, fc * (hn::Set(df, -3.0f) + hn::Set(df, 2.25f) * q),
                             fc_out * t * t / q);
        }
        F = hn::IfThenElseZero(active, F);  // zero beyond the support: every term below is zero
        const VF drho_j = hn::LoadU(df, drho_p + j0);
        const VF rsum = rho_i2 + drho_j;  // rho_i + rho_j
        // One division: 1 / ((r^2 + eta^2)(rho_i + rho_j)) gives both reciprocals.
        const VF re = r2 + eta2;
        const VF inv = one / (re * rsum);
        const VF inv_re = inv * rsum, inv_rs = inv * re;
        // Monaghan artificial viscosity, approaching pairs.
        const VF mu = h * vr * inv_re;
        const auto approaching = hn::And(active, vr < zero);
        const VF pij0 = p_i + hn::LoadU(df, p_p + j0);
        const VF csum = c_i + hn::LoadU(df, c_p + j0);
        const VF pij = hn::IfThenElse(approaching, pij0 - alpha * csum * mu * inv_rs, pij0);
        mu_max = hn::Max(mu_max, hn::IfThenElseZero(approaching, hn::Neg(mu)));
        // Pressure (Eq. 2) and Morris laminar viscosity, w per unit mass of the partner; the
        // pair's force m_i m_j w is added to i and subtracted from j in double, the same value
        // both times, so the pairs conserve momentum to double round-off.
        const VF cp = hn::Neg(pij * F);
        const VF cv = visc4 * F * r2 * inv;
        const VF m_j = hn::LoadU(df, m_p + j0);
        const VF mm = m_i * m_j;
        const std::size_t o = j0 - s;
        for (int d = 0; d < D; ++d) {
          const VF f = mm * (cp * dx[d] + cv * dv[d]);
#if HWY_TARGET == HWY_SCALAR
          const VD lo_f = hn::PromoteTo(dd, f), hi_f = hn::Zero(dd);
#else
          const VD lo_f = hn::PromoteTo(dd, hn::LowerHalf(dh, f));
          const VD hi_f = hn::PromoteTo(dd, hn::UpperHalf(dh, f));
#endif
          fi_lo[d] = fi_lo[d] + lo_f;
          fi_hi[d] = fi_hi[d] + hi_f;
          double* fj = out.f[d] + o;
          hn::StoreU(hn::LoadU(dd, fj) - lo_f, dd, fj);
          hn::StoreU(hn::LoadU(dd, fj + Nd) - hi_f, dd, fj + Nd);
        }
        // Continuity (Eq. 2) and the density diffusion (Fourtakas: the hydrostatic part removed).
        const VF psi = (drho_i - drho_j) - hyd_g * dx[D - 1];
        const VF t = diff * psi * F * r2 * inv_re;
        const VF vrF = vr * F;
        dr_i = dr_i + (m_j * vrF + hn::LoadU(df, vol_p + j0) * t);
        hn::StoreU(hn::LoadU(df, out.dr + o) + (m_i * vrF - vol_i * t), df, out.dr + o);
        const auto close = hn::And(active, r2 < close2);
        if (!hn::AllFalse(df, close)) {  // rare: the pairing diagnostic
          const VF cl = hn::IfThenElseZero(close, one);
          close_i = hn::Max(close_i, cl);
          hn::StoreU(hn::Max(hn::LoadU(df, out.close + o), cl), df, out.close + o);
        }
      }
    }
    const std::size_t o = i - s;
    for (int d = 0; d < D; ++d)
      out.f[d][o] += hn::GetLane(hn::SumOfLanes(dd, fi_lo[d] + fi_hi[d]));
    out.dr[o] += hn::GetLane(hn::SumOfLanes(df, dr_i));
    out.close[o] = std::max(out.close[o], hn::GetLane(hn::MaxOfLanes(df, close_i)));
  }
  return static_cast<double>(hn::GetLane(hn::MaxOfLanes(df, mu_max)));
}

double PairRows2(const NeighbourGrid<2>& grid, const NeighbourGrid<2>::Binned& cells,
                 const RowPack<2>& pk, std::size_t s, std::size_t e, const RowSums& out,
                 const RowConstants& k) {
  return k.wendland ? rows_body<2, true>(grid, cells, pk, s, e, out, k)
                    : rows_body<2, false>(grid, cells, pk, s, e, out, k);
}

double PairRows3(const NeighbourGrid<3>& grid, const NeighbourGrid<3>::Binned& cells,
                 const RowPack<3>& pk, std::size_t s, std::size_t e, const RowSums& out,
                 const RowConstants& k) {
  return k.wendland ? rows_body<3, true>(grid, cells, pk, s, e, out, k)
                    : rows_body<3, false>(grid, cells, pk, s, e, out, k);
}

std::int64_t ThisTarget() {
  return HWY_TARGET;
}

}  // namespace HWY_NAMESPACE
}  // namespace upm::sph
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace upm::sph {

HWY_EXPORT(PairRows2);
HWY_EXPORT(PairRows3);
HWY_EXPORT(ThisTarget);

const char* vector_target() {
  return hwy::TargetName(HWY_DYNAMIC_DISPATCH(ThisTarget)());
}

bool limit_vector_target(const std::string& name) {
  auto upper = [](std::string t) {
    for (char& c : t)
      c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return t;
  };
  for (const std::int64_t t : hwy::SupportedAndGeneratedTargets())
    if (upper(hwy::TargetName(t)) == upper(name)) {
      hwy::DisableTargets(t - 1);  // the better targets have the lower bits
      return true;
    }
  return false;
}

template <>
double pair_rows<2>(const NeighbourGrid<2>& grid, const NeighbourGrid<2>::Binned& cells,
                    const RowPack<2>& pk, std::size_t s, std::size_t e, const RowSums& out,
                    const RowConstants& k) {
  return HWY_DYNAMIC_DISPATCH(PairRows2)(grid, cells, pk, s, e, out, k);
}

template <>
double pair_rows<3>(const NeighbourGrid<3>& grid, const NeighbourGrid<3>::Binned& cells,
                    const RowPack<3>& pk, std::size_t s, std::size_t e, const RowSums& out,
                    const RowConstants& k) {
  return HWY_DYNAMIC_DISPATCH(PairRows3)(grid, cells, pk, s, e, out, k);
}

template <int D>
void RowPack<D>::resize(std::size_t n) {
  // Zero padding after the last particle: the loads past a range's end read finite values.
  const std::size_t len = n + kRowPad;
  auto fit = [&](std::vector<float>& a) {
    a.resize(len);
    std::fill(a.begin() + static_cast<std::ptrdiff_t>(n), a.end(), 0.0f);
  };
  for (int d = 0; d < D; ++d) {
    fit(xl[d]);
    fit(cell[d]);
    fit(v[d]);
  }
  for (auto* a : {&drho, &p_rho2, &sound, &m, &vol})
    fit(*a);
}

template struct RowPack<2>;
template struct RowPack<3>;

}  // namespace upm::sph
#endif
