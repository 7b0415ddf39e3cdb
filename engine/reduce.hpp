// Reductions whose result does not depend on the thread count.
#pragma once

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_reduce.h>

#include <algorithm>
#include <cstddef>

namespace upm {

// Sum over [0, n) with a fixed split (parallel_deterministic_reduce, fixed grain): identical
// results for any thread count.
template <class F>
double deterministic_sum(std::size_t n, F&& term) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double acc) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          acc += term(i);
        return acc;
      },
      [](double a, double b) { return a + b; });
}

// The same for any summable value type (an Eigen vector): `zero` is the identity.
template <class T, class F>
T deterministic_accumulate(std::size_t n, const T& zero, F&& term) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, 4096), zero,
      [&](const tbb::blocked_range<std::size_t>& r, T acc) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
          acc += term(i);
        return acc;
      },
      [](const T& a, const T& b) -> T { return a + b; });
}

}  // namespace upm
