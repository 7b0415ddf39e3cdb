// Basic types shared by the engine and the modules.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace upm {

// Dimension is a compile-time parameter: a 2D run carries and computes no third component.
template <int D>
using Vec = Eigen::Matrix<double, D, 1>;

using Index = std::uint32_t;  // particle slot in a set's arrays
using Id = std::int64_t;      // particle identity, stable across reorders

}  // namespace upm
