#include "modules/registry.hpp"

#include "modules/coupling/darcy.hpp"
#include "modules/dem/hertz_mindlin.hpp"
#include "modules/probes/wave_gauges.hpp"
#include "modules/sph/wcsph.hpp"

namespace upm::modules {

// Every module, once. The key is also the config path: /modules/sph/wcsph enables sph::WcSph.
const Registry& registry() {
  static const Registry r = {
      make_module_info<coupling::Darcy>(
          "coupling/darcy", "Darcy drag between the water and the solids (Eq. 9-16), implicit"),
      make_module_info<dem::HertzMindlin>(
          "dem/hertz_mindlin", "Hertz-Mindlin DEM contacts with friction, rotation and walls"),
      make_module_info<probes::WaveGauges>(
          "probes/wave_gauges", "free-surface elevation at fixed gauges (2D), first crest"),
      make_module_info<sph::WcSph>("sph/wcsph",
                                   "weakly-compressible SPH water with Adami walls (Eq. 1-4)"),
  };
  return r;
}

}  // namespace upm::modules
