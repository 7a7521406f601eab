#pragma once

// Triangles for any mesh of a scene: the primitives of primitives.hpp, and explicit meshes
// with their faces triangulated (docs/protocol.md section 2) and their normals taken or computed
// per docs/protocol.md section 4.

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/cancellation.hpp>
#include <halfway/renderer/geometry/mesh_data.hpp>

namespace halfway::renderer {

// A face whose Newell vector m satisfies
//     max_k |m_k| <= zero_area_factor * n * DBL_EPSILON * E^2,
// n its vertex count and E = max over its vertices v of max_k |v_k - v0_k| (its extent from
// its first vertex), has zero area. The rounding error of Newell's sums on a face whose
// vertices are exactly collinear or coincident is at most about 18 n DBL_EPSILON E^2 per
// component, so the factor leaves a margin of over three. The test scales with the face, so it
// is the same at any size and offset. Allowing for that rounding, every face with area above
// 72 n DBL_EPSILON E^2 is kept (5e-14 E^2 for a triangle, 4e-12 E^2 for a 256-gon), so a
// genuine sliver of area 1e-10 E^2 always survives, and every one below 23 n DBL_EPSILON E^2
// is dropped.
inline constexpr double zero_area_factor = 64.0;

// Dispatches on the mesh kind. For an explicit mesh:
// - every face is triangulated by triangulate_polygon() in the plane of its Newell normal
//   (a triangle is taken as it is), keeping its winding;
// - faces of zero area (above) are dropped, and so are vertices that no kept face uses; the
//   others keep their relative order and are re-indexed;
// - smooth mode: a vertex's normal is the given one, normalized, or else the normalized sum
//   of the (unnormalized, hence area-weighted) Newell vectors of the kept faces that use it,
//   each face counted once even if it lists the vertex twice; where that sum cancels to zero,
//   the unit normal of the first kept face using the vertex;
// - flat mode: each kept face gets its own copies of its vertices (all of them, in face order)
//   with its unit Newell normal; given normals are not used in flat mode.
// Output positions are the original doubles. The normals are computed on each face's vertices
// relative to its first vertex, scaled by one power of two for the whole mesh (so the area
// weights of all faces share one scale, and no sum can overflow, at any position or size);
// see normal_frame in mesh_builder.cpp.
//
// `should_stop` is asked about every 64k faces, vertices or triangles of work; when it says
// stop, render_stopped is thrown (cancellation.hpp) and nothing is returned.
mesh_data build_mesh(const protocol::mesh& shape, const stop_predicate& should_stop = {});

mesh_data build_explicit_mesh(const protocol::explicit_mesh& shape,
                              const stop_predicate& should_stop = {});

} // namespace halfway::renderer
