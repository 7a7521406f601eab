#pragma once

// Exact power-of-two scaling shared by the geometry code: multiplying by 2^k changes no bit of
// a mantissa (short of the subnormal range), so it can bring any finite input into a range
// where products and sums can neither overflow nor underflow, and be undone afterwards.

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>

namespace halfway::renderer::detail {

inline double max_abs(glm::dvec3 v) {
    return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
}

inline glm::dvec3 ldexp(glm::dvec3 v, int e) {
    return {std::ldexp(v.x, e), std::ldexp(v.y, e), std::ldexp(v.z, e)};
}

// The exponent e with 2^e <= x < 2^(e+1), for finite x > 0.
inline int exponent_of(double x) {
    return std::ilogb(x);
}

inline bool is_finite(glm::dvec3 v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// v / |v| without overflow or underflow in |v|^2; the zero vector stays zero.
inline glm::dvec3 safe_normalize(glm::dvec3 v) {
    const double big = max_abs(v);
    if (!(big > 0)) {
        return glm::dvec3(0.0);
    }
    const glm::dvec3 w = ldexp(v, -exponent_of(big));
    return w / std::sqrt(w.x * w.x + w.y * w.y + w.z * w.z);
}

// Newell's sums over n vertices given relative to vertex 0 by point(k), on coordinates the
// caller has scaled into a safe range.
template <class Point>
glm::dvec3 newell_sum(std::size_t n, const Point& point) {
    glm::dvec3 m(0.0);
    glm::dvec3 a = point(0);
    for (std::size_t k = 0; k < n; ++k) {
        const glm::dvec3 b = point(k + 1 == n ? 0 : k + 1);
        m.x += (a.y - b.y) * (a.z + b.z);
        m.y += (a.z - b.z) * (a.x + b.x);
        m.z += (a.x - b.x) * (a.y + b.y);
        a = b;
    }
    return m;
}

} // namespace halfway::renderer::detail
