// Basic types shared by the engine and the modules.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace upm {

// Dimension is a compile-time parameter: a 2D run carries and computes no third component.
template <int D>
using Vec = Eigen::Matrix<double, D, 1>;

// Angular quantities: one component (about z) in 2D, three in 3D.
template <int D>
using Rot = Eigen::Matrix<double, D == 2 ? 1 : 3, 1>;

using Index = std::uint32_t;  // particle slot in a set's arrays
using Id = std::int64_t;      // particle identity, stable across reorders

}  // namespace upm
