#include "geometry/scaling.hpp"

#include <halfway/renderer/geometry/newell.hpp>

namespace halfway::renderer {

glm::dvec3 newell_normal(std::span<const glm::dvec3> polygon) {
    const std::size_t n = polygon.size();
    if (n < 3) {
        return glm::dvec3(0.0);
    }
    double big = 0;
    for (const glm::dvec3& p : polygon) {
        big = std::max(big, detail::max_abs(p));
    }
    if (!(big > 0)) {
        return glm::dvec3(0.0);
    }
    // First bring the coordinates below 2 so the differences cannot overflow, then the
    // differences into [1, 2) so neither the products nor the sums can over- or underflow.
    const int e1 = detail::exponent_of(big);
    const glm::dvec3 origin = detail::ldexp(polygon[0], -e1);
    double spread = 0;
    for (const glm::dvec3& p : polygon) {
        spread = std::max(spread, detail::max_abs(detail::ldexp(p, -e1) - origin));
    }
    if (spread == 0) {
        return glm::dvec3(0.0);
    }
    const int e2 = detail::exponent_of(spread);
    const glm::dvec3 m = detail::newell_sum(n, [&](std::size_t k) {
        return detail::ldexp(detail::ldexp(polygon[k], -e1) - origin, -e2);
    });
    // Lengths were scaled by 2^-(e1 + e2), so areas by twice that exponent.
    const glm::dvec3 unscaled = detail::ldexp(m, 2 * (e1 + e2));
    const bool lost = unscaled == glm::dvec3(0.0) && m != glm::dvec3(0.0);
    return detail::is_finite(unscaled) && !lost ? unscaled : m;
}

} // namespace halfway::renderer
