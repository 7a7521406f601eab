#pragma once

#include <glm/glm.hpp>

#include <span>

namespace halfway::renderer {

// Newell's normal of a polygon (docs/protocol.md section 4), not normalized: for a planar polygon
// its length is twice the area and it points the way the polygon winds counter-clockwise;
// for a non-planar one it is the area vector of its best-fitting projection. Fewer than three
// vertices, or all of them at one point, give the zero vector.
//
// The sums run over coordinates relative to polygon[0], so a face far from the origin keeps
// the precision of its own size (the result is translation invariant up to the rounding of
// the input). Every finite input is safe from overflow and underflow in the sums: coordinates
// are first scaled by a power of two so that the largest lies in [1, 2), and the differences
// to polygon[0] by another so that the largest lies in [1, 2) (both exact but for coordinates
// below 2^-1022 of the largest, far beneath its ulp). The result is scaled back exactly. Where
// the true Newell vector would overflow, or underflow to zero, the vector of the scaled
// polygon is returned instead: the right direction, but not twice the area.
glm::dvec3 newell_normal(std::span<const glm::dvec3> polygon);

} // namespace halfway::renderer
