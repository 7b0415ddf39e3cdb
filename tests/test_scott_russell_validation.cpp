// Scott Russell's wave generator at the paper's spacing (0.005 m), label `validation`: the first
// crest against Monaghan & Kos (2000) at the three depths, inside the experimental error band
// (tests/reference/monaghan_kos_2000_amplitudes.csv: +-0.02 m at 0.116 m, +-0.01 m at 0.21
// and 0.288 m). The box height is the one calibration parameter, set once on the 0.21 m case
// (docs/scott_russell.md); 0.116 and 0.288 m are the validation. Also the resolution study.
#include "scott_russell.hpp"

namespace upm::test {
namespace {

TEST(ScottRussellValidation, FirstCrestAtThreeDepths) {
  for (const char* tag : {"d0116", "d0210", "d0288"}) {
    const ScottRussell r = run_scott_russell(tag);
    EXPECT_NEAR(r.amplitude, r.measured, r.error) << tag;
    EXPECT_LT(r.wall_s, 360.0) << tag << ": at most 6 minutes on 2 cores";
  }
}

TEST(ScottRussellValidation, ResolutionStudy) {
  std::vector<double> a;
  for (const char* dx : {"0.01", "0.005", "0.0025"})
    a.push_back(run_scott_russell("d0210", {std::string("/spacing=") + dx}).amplitude);
  // Converging: the change from 0.005 to 0.0025 m is smaller than from 0.01 to 0.005 m.
  EXPECT_LT(std::abs(a[2] - a[1]), std::abs(a[1] - a[0]) + 0.002);
}

}  // namespace
}  // namespace upm::test
