#include "modules/registry.hpp"

namespace upm::modules {

const Registry& registry() {
  static const Registry r = {};
  return r;
}

}  // namespace upm::modules
