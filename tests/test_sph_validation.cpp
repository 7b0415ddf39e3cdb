// Validation at the shipped resolution (ctest label `validation`, not in the default suite):
// the Martin & Moyce (1952) dam break, configs/dam_break.json as shipped.
//
// Tolerances (justified): front position within 10 % RMS relative error over
// 0.8 <= T <= 3.4 after one fitted time shift |dT| <= 0.3 — the digitised front data agree with
// each other to about 2 %, the gate-removal time of the experiment is uncertain by a few tenths
// of T, and a 2D inviscid model neglects the floor's boundary layer; residual height within 10 %
// RMS with no shift, Table 6 being a direct reading.
#include <iomanip>

#include "dam_break.hpp"

namespace upm::test {
namespace {

TEST(DamBreakValidation, ShippedResolutionAgainstMartinMoyce) {
  const auto r = run_dam_break({});
  std::cout << "dam break a/" << std::lround(r.a / r.dx) << ": front RMS " << r.front_rms
            << " (fitted shift dT = " << r.front_shift << "), residual height RMS "
            << r.residual_rms << ", " << r.fluid << " fluid particles, " << r.wall_s << " s\n";
  EXPECT_LT(r.front_rms, 0.10);
  EXPECT_LE(std::abs(r.front_shift), 0.3);
  EXPECT_LT(r.residual_rms, 0.10);
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// Resolution study: a/20 and a/40 (a/80, shipped, above). Each stays within the tolerances; printed
// for the docs.
TEST(DamBreakValidation, ResolutionStudy) {
  for (const int n : {20, 40}) {  // a/80 is the shipped resolution, tested above
    std::ostringstream dx;
    dx << std::setprecision(17) << 0.05715 / n;
    const auto r = run_dam_break({"/spacing=" + dx.str()});
    std::cout << "dam break a/" << n << ": front RMS " << r.front_rms << " (dT = " << r.front_shift
              << "), residual RMS " << r.residual_rms << ", " << r.fluid << " fluid, " << r.wall_s
              << " s wall\n";
    EXPECT_LT(r.front_rms, 0.10) << n;
    EXPECT_LE(std::abs(r.front_shift), 0.3) << n;
    EXPECT_LT(r.residual_rms, 0.10) << n;
  }
}

}  // namespace
}  // namespace upm::test

namespace upm::test {
namespace {

// The options at a/40 (half the shipped resolution, to keep the study short), for the docs (which
// default and why). Asserts that the defaults pass; the table is printed.
TEST(DamBreakValidation, OptionStudy) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> variants = {
      {"defaults", {}},
      {"negative pressure kept", {"/modules/sph/wcsph/negative_pressure=\"keep\""}},
      {"no artificial viscosity", {"/modules/sph/wcsph/artificial_viscosity=0"}},
      {"alpha = 0.05", {"/modules/sph/wcsph/artificial_viscosity=0.05"}},
      {"Molteni-Colagrossi diffusion", {"/modules/sph/wcsph/density_diffusion=\"molteni\""}},
      {"no density diffusion", {"/modules/sph/wcsph/density_diffusion=\"none\""}},
      {"cubic spline (the paper's)",
       {"/kernel=\"cubic_spline\"", "/modules/sph/wcsph/max_paired_fraction=1"}},
  };
  for (const auto& [name, overrides] : variants) {
    try {
      auto o = overrides;
      o.push_back("/spacing=0.00142875");  // a/40
      const auto r = run_dam_break(o);
      std::cout << "option study | " << name << " | front RMS " << r.front_rms << " | dT "
                << r.front_shift << " | residual RMS " << r.residual_rms << " | " << r.wall_s
                << " s\n";
      if (name == "defaults") {
        EXPECT_LT(r.front_rms, 0.10);
        EXPECT_LT(r.residual_rms, 0.10);
      }
    } catch (const RunError& e) {
      std::cout << "option study | " << name << " | stopped: " << e.what() << "\n";
      EXPECT_NE(name, "defaults");
    }
  }
}

}  // namespace
}  // namespace upm::test
