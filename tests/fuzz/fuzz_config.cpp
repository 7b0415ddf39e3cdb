// libFuzzer target: the config loader (JSON parse, --set, schema resolution) and the scene and
// geometry construction behind it. Expected failures are ConfigError and UsageError; anything else
// (another exception, a crash, a sanitizer report) is a finding.
//
//   cmake -S . -B build-fuzz -DUPM_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ && cmake --build build-fuzz
//   mkdir -p /tmp/fuzz-new && ./build-fuzz/tests/fuzz/fuzz_config -max_total_time=60 /tmp/fuzz-new
//   tests/fuzz/corpus
#include <cmath>
#include <cstdint>
#include <string>

#include "engine/config.hpp"
#include "engine/errors.hpp"
#include "engine/geometry.hpp"
#include "engine/scene.hpp"
#include "modules/registry.hpp"

namespace {

// Lattice sites the scene could hold, bounded from the domain: building is skipped above a
// budget so the fuzzer measures the code, not the allocator.
double site_bound(const upm::schema::Json& r) {
  const int dim = r["dimension"].get<int>();
  double cells = 1;
  for (int d = 0; d < dim; ++d)
    cells *= (r["domain"]["max"][d].get<double>() - r["domain"]["min"][d].get<double>() + 1.0) /
             r["spacing"].get<double>();
  return cells;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const upm::Registry& reg = upm::modules::registry();
  try {
    upm::schema::Json doc = upm::parse_config_text(text, "fuzz.json");
    // The same text as an override value, as --set would apply it.
    upm::schema::Json copy = doc;
    upm::apply_override(copy, "/notes=" + text);
    const upm::schema::Json r = upm::resolve_config(doc, reg);
    // Geometry: closest points on every polyline, at its own vertices and far away.
    if (r["sets"].contains("walls"))
      for (const auto& pl : r["sets"]["walls"]["polylines"]) {
        std::vector<upm::Vec<2>> pts;
        for (const auto& p : pl["points"])
          if (p.size() >= 2) pts.emplace_back(p[0].get<double>(), p[1].get<double>());
        if (pts.size() < 2) continue;
        const upm::Polyline line(pts, true);
        for (const auto& p : pts)
          (void)line.closest(p + upm::Vec<2>(0.01, -0.02));
        (void)line.closest(upm::Vec<2>(1e9, -1e9));
      }
    if (std::isfinite(site_bound(r)) && site_bound(r) < 2e5) {
      if (r["dimension"] == 3)
        upm::build_scene<3>(r, reg);
      else
        upm::build_scene<2>(r, reg);
    }
  } catch (const upm::ConfigError&) {
  } catch (const upm::UsageError&) {
  }
  return 0;
}
