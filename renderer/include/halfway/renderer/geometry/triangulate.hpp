#pragma once

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace halfway::renderer {

using local_triangle = std::array<std::uint32_t, 3>;

// Splits a polygon into triangles given as indices into `polygon`, each wound like the polygon.
//
// The polygon is projected onto the coordinate plane most nearly perpendicular to `normal`
// (dropping the axis of its largest |component|, the first of x, y, z on a tie), oriented so
// that a polygon wound counter-clockwise around `normal` stays counter-clockwise; a polygon
// wound the other way round is handled the same with every orientation test negated (the sign
// of its projected area decides). A zero or non-finite `normal` is replaced by the polygon's
// Newell normal.
//
// Orientation tests treat a turn as straight when |cross| is within a tolerance of 128
// DBL_EPSILON times the polygon's largest absolute coordinate (relative to its extent): the
// most that rounding of the input can move it. So collinear vertices of a face that was
// rotated or moved far from the origin stay collinear instead of turning by 1e-16 either way.
//
// - A convex polygon (no turn against its orientation beyond the tolerance, no doubling back,
//   winding once; repeated points allowed) gives exactly the fan (0, i, i+1), i = 1..n-2, as
//   docs/protocol.md section 2 requires.
// - Any other polygon is ear clipped: a corner is an ear when it turns the polygon's way by
//   more than the tolerance and no other remaining vertex lies inside its triangle or within
//   the tolerance of its boundary (vertices at exactly the position of one of its corners
//   excepted, so touching and repeated points do not block it). The search resumes after each
//   clipped ear at the vertex that followed it.
// - Where no ear is found (self-intersecting or degenerate input), the ear status of every
//   remaining vertex is computed once more; if there is still none, the remaining polygon is
//   emitted as a fan from the vertex the search stopped at. A triangle of that fan, or the
//   final one of the clipping, that is straight within the tolerance is left out.
// - Fewer than 3 vertices give nothing; a polygon with no plane at all (all points collinear
//   or equal, so no normal either) gives the fan.
//
// So the result always has at most n - 2 triangles (exactly n - 2 for a simple polygon whose
// ears are not all within the tolerance), the call always terminates, and the work is O(n^2):
// ear status is cached and only the two neighbours of a clipped ear are re-tested.
std::vector<local_triangle> triangulate_polygon(std::span<const glm::dvec3> polygon,
                                                glm::dvec3 normal);

// The convexity test triangulate_polygon() uses, in the same projection (exposed for tests).
bool is_convex_polygon(std::span<const glm::dvec3> polygon, glm::dvec3 normal);

} // namespace halfway::renderer
