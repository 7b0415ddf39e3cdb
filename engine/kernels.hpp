// SPH smoothing kernels with support 2h, and the scene's choice of one (/kernel). Shared numerics:
// every module that sums over a kernel (the SPH fluid, the Darcy coupling) takes the scene's kernel
// from here, so they always agree.
//
// CubicSpline: Monaghan & Lattanzio (1985), the paper's Eq. 4, alpha_D = 10/(7 pi h^2) in 2D and
//   1/(pi h^3) in 3D.
// WendlandC2: Wendland (1995), W = alpha_D (1 - q/2)^4 (2q + 1), alpha_D = 7/(4 pi h^2) in 2D and
//   21/(16 pi h^3) in 3D (Dehnen & Aly 2012); free of the pairing instability at large h/dx.
// Each kernel gives W(r) and F(r) = (dW/dr) / r, so that grad_a W_ab = F(r_ab) (x_a - x_b); F is
// finite at r = 0.
#pragma once

#include <cmath>
#include <numbers>
#include <string>

#include "engine/schema.hpp"

namespace upm {

template <int D>
class CubicSpline {
 public:
  explicit CubicSpline(double h)
      : h_(h),
        inv_h_(1.0 / h),
        alpha_(D == 2 ? 10.0 / (7.0 * std::numbers::pi * h * h)
                      : 1.0 / (std::numbers::pi * h * h * h)) {}
  double support() const { return 2.0 * h_; }
  double normalisation() const { return alpha_; }  // alpha_D
  double W(double r) const {
    const double q = r * inv_h_;
    if (q < 1.0) return alpha_ * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return alpha_ * 0.25 * t * t * t;
    }
    return 0.0;
  }
  double F(double r) const {
    const double q = r * inv_h_;
    const double c = alpha_ * inv_h_ * inv_h_;
    if (q < 1.0) return c * (-3.0 + 2.25 * q);
    if (q < 2.0) {
      const double t = 2.0 - q;
      return -0.75 * c * t * t / q;
    }
    return 0.0;
  }

 private:
  double h_, inv_h_, alpha_;
};

template <int D>
class WendlandC2 {
 public:
  explicit WendlandC2(double h)
      : h_(h),
        inv_h_(1.0 / h),
        alpha_(D == 2 ? 7.0 / (4.0 * std::numbers::pi * h * h)
                      : 21.0 / (16.0 * std::numbers::pi * h * h * h)) {}
  double support() const { return 2.0 * h_; }
  double normalisation() const { return alpha_; }  // alpha_D
  double W(double r) const {
    const double q = r * inv_h_;
    if (q >= 2.0) return 0.0;
    const double t = 1.0 - 0.5 * q;
    return alpha_ * t * t * t * t * (2.0 * q + 1.0);
  }
  double F(double r) const {
    const double q = r * inv_h_;
    if (q >= 2.0) return 0.0;
    const double t = 1.0 - 0.5 * q;
    return -5.0 * alpha_ * inv_h_ * inv_h_ * t * t * t;
  }

 private:
  double h_, inv_h_, alpha_;
};

enum class KernelKind { CubicSpline, WendlandC2 };

// The scene's kernel: /kernel of a resolved config.
inline KernelKind kernel_kind(const schema::Json& scene) {
  return scene.at("kernel").get<std::string>() == "cubic_spline" ? KernelKind::CubicSpline
                                                                 : KernelKind::WendlandC2;
}

inline const char* kernel_name(KernelKind k) {
  return k == KernelKind::CubicSpline ? "cubic_spline" : "wendland_c2";
}

// Calls f(kernel) with the kernel object of `kind` and smoothing length h: the one place where the
// run-time choice becomes a compile-time kernel type, so the pair loops inline W and F.
template <int D, class F>
decltype(auto) with_kernel(KernelKind kind, double h, F&& f) {
  if (kind == KernelKind::WendlandC2) return f(WendlandC2<D>(h));
  return f(CubicSpline<D>(h));
}

}  // namespace upm
