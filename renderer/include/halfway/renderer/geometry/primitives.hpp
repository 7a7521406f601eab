#pragma once

// Tessellation of the analytic primitives of docs/scene.md. Every builder returns exactly the
// counts protocol::drawn_size() reports (a test holds them to it), exact analytic normals, and
// triangles wound counter-clockwise seen from outside.
//
// All angles around the y axis use the sphere's convention of docs/protocol.md section 2: the
// direction at angle phi is (cos phi, 0, -sin phi), phi = 2 pi j / slices, so that j counts
// counter-clockwise seen from +y and the (i, j) quads below face outward. sin and cos of these
// angles are evaluated by reduction to the first octant in integer arithmetic: they are within
// an ulp of the true values, exactly 0 and +-1 at quarter turns, and the seam column j = slices
// repeats j = 0 bit for bit, so that duplicated seam and pole vertices coincide exactly and
// the surface has no cracks.
//
// The parameters are those of a validated scene (protocol::parse_scene); with them every
// index fits in 32 bits. A builder given counts whose indices would not fit throws
// std::length_error, and one given an "auto" slices or stacks (not yet chosen by
// resolve_auto_tessellation) throws std::invalid_argument.
//
// Each builder asks `should_stop` (cancellation.hpp) about every 64k vertices or triangles of
// work and throws render_stopped when it says stop; an empty one is never asked.

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/cancellation.hpp>
#include <halfway/renderer/geometry/mesh_data.hpp>

namespace halfway::renderer {

// UV sphere of docs/protocol.md section 2.
// Vertex (i, j), i in 0..stacks (pole +y to pole -y), j in 0..slices, has index
// i (slices + 1) + j, position r (sin t cos p, cos t, -sin t sin p) with t = pi i / stacks,
// p = 2 pi j / slices, and the exact unit normal (sin t cos p, cos t, -sin t sin p).
// Quad (i, j) (i+1, j) (i+1, j+1) (i, j+1) gives the triangles (i, j) (i+1, j) (i+1, j+1)
// (left out in the last row, i = stacks - 1, where it has zero area) and
// (i, j) (i+1, j+1) (i, j+1) (left out in the first row, i = 0).
//   vertices  = (stacks + 1) (slices + 1)
//   triangles = 2 slices (stacks - 1)
mesh_data build_sphere(const protocol::sphere& shape, const stop_predicate& should_stop = {});

// Axis-aligned box centred on the origin with full extents `size`: 4 vertices per face with
// the flat face normal, faces in the order +x, -x, +y, -y, +z, -z, each split along the
// diagonal from its first corner.
//   vertices  = 24
//   triangles = 12
mesh_data build_box(const protocol::box& shape, const stop_predicate& should_stop = {});

// Grid in the xz-plane through the origin, facing +y, extents size.x by size.y (along z).
// Vertex (a, b), a in 0..divisions_x along x, b in 0..divisions_z along z, has index
// b (divisions_x + 1) + a and normal +y; cell (a, b) gives the triangles (a, b) (a, b+1)
// (a+1, b+1) and (a, b) (a+1, b+1) (a+1, b) (counter-clockwise seen from +y); the grid lines are
// evenly spaced and the outer ones lie exactly at +-size / 2.
//   vertices  = (divisions_x + 1) (divisions_z + 1)
//   triangles = 2 divisions_x divisions_z
mesh_data build_plane(const protocol::plane& shape, const stop_predicate& should_stop = {});

// Cylinder around the y axis, centred, from y = -height / 2 to +height / 2.
// Side: vertex (i, j), i in 0..stacks (bottom to top), j in 0..slices, index i (slices + 1) + j,
// at (r cos p, y_i, -r sin p), y_i = (height / 2) (2 i - stacks) / stacks, with normal
// (cos p, 0, -sin p); quad (i, j) (i, j+1) (i+1, j+1)
// (i+1, j) gives the triangles (i, j) (i, j+1) (i+1, j+1) and (i, j) (i+1, j+1) (i+1, j). With
// caps, then the bottom cap (a centre vertex followed by slices + 1 rim vertices, normal -y) and
// the top cap (the same, normal +y); the rim repeats the side's positions exactly, with the cap's
// own normal.
//   vertices  = (stacks + 1) (slices + 1) + (caps ? 2 (slices + 2) : 0)
//   triangles = 2 slices stacks           + (caps ? 2 slices : 0)
mesh_data build_cylinder(const protocol::cylinder& shape, const stop_predicate& should_stop = {});

// Cone around the y axis, base of radius r at y = -height / 2, apex at +height / 2.
// Side: vertex (i, j), i in 0..stacks (base to apex), j in 0..slices, index i (slices + 1) + j,
// at radius r (stacks - i) / stacks; the apex row holds slices + 1 copies of the apex, one per
// generator line, each with that line's exact normal (h cos p, r, -h sin p) / hypot(h, r), so
// the shading around the tip follows the generators instead of averaging them away. The quads
// split like the cylinder's; in the apex row the second triangle has zero area and is left out.
// With the cap, then the base cap as the cylinder's (centre, slices + 1 rim vertices, normal -y).
//   vertices  = (stacks + 1) (slices + 1) + (cap ? slices + 2 : 0)
//   triangles = slices (2 stacks - 1)     + (cap ? slices : 0)
mesh_data build_cone(const protocol::cone& shape, const stop_predicate& should_stop = {});

// Torus around the y axis: vertex (i, j), i in 0..slices around the y axis (angle p),
// j in 0..stacks around the tube (angle s = 2 pi j / stacks, s = 0 on the outer equator, rising
// towards +y), index i (stacks + 1) + j, at (R + r cos s) (cos p, 0, -sin p) + (0, r sin s, 0)
// with normal cos s (cos p, 0, -sin p) + (0, sin s, 0); quad (i, j) (i+1, j) (i+1, j+1) (i, j+1)
// gives the triangles (i, j) (i+1, j) (i+1, j+1) and (i, j) (i+1, j+1) (i, j+1).
//   vertices  = (slices + 1) (stacks + 1)
//   triangles = 2 slices stacks
mesh_data build_torus(const protocol::torus& shape, const stop_predicate& should_stop = {});

// Newell's teapot (teapot.hpp): each of its 32 patches, in the order of
// renderer/geometry/teapot_patches.hpp, is an (n + 1) x (n + 1) grid of vertices, n = subdivisions:
// vertex (i, j) of patch p, at u = j / n, v = i / n, has index p (n + 1)^2 + i (n + 1) + j, its
// position and normal evaluated from the patch in double and brought to object space by
// teapot::to_object_space. A vertex on a patch's edge is evaluated from that edge's cubic alone,
// always in the same direction, so the neighbouring patch's copy of it is the same bit for bit
// and the surface has no cracks. Quad (i, j) (i, j+1) (i+1, j+1) (i+1, j) gives the triangles
// (i, j) (i, j+1) (i+1, j+1) and (i, j) (i+1, j+1) (i+1, j); where an edge of the patch is a
// single point (the first row of the knob's four patches and of the bottom's four) the triangle
// with two corners on it has zero area and is left out.
//   vertices  = 32 (n + 1)^2
//   triangles = 64 n^2 - 8 n
mesh_data build_teapot(const protocol::teapot& shape, const stop_predicate& should_stop = {});

} // namespace halfway::renderer
