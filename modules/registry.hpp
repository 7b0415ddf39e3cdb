// The one list of every physics module, keyed "family/model".
#pragma once

#include "engine/module.hpp"

namespace upm::modules {

const Registry& registry();

}  // namespace upm::modules
