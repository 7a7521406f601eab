#pragma once

// Newell's teapot evaluated from its Bezier patches (renderer/geometry/teapot_patches.hpp), in
// double. The "teapot" primitive (primitives.hpp, build_teapot) samples these; the error predictor
// (auto_tessellation.hpp) samples them between the mesh's vertices.

#include <glm/glm.hpp>

#include <array>
#include <cstddef>

namespace halfway::renderer::teapot {

// A point of one patch, in Newell's frame (z up): the position and the unit normal pointing
// out of the teapot.
struct surface_point {
    glm::dvec3 position;
    glm::dvec3 normal;
};

// The patch's 4 x 4 control points, [row][column] (rows along v, columns along u).
using control_net = std::array<std::array<glm::dvec3, 4>, 4>;
const control_net& patch(std::size_t index);

// Position, dS/du, dS/dv and d2S/du dv at (u, v) in [0, 1]^2, from the Bernstein form.
struct patch_derivatives {
    glm::dvec3 position;
    glm::dvec3 du;
    glm::dvec3 dv;
    glm::dvec3 duv;
};
patch_derivatives derivatives(std::size_t patch_index, double u, double v);

// The unit normal dS/du x dS/dv. Where a patch edge collapses to a point (the knob's top and
// the base's centre: dS/du vanishes all along v = 0) the normal is its limit from inside the
// patch, d2S/du dv x dS/dv (the next order of dS/du, which grows as v d2S/du dv), so it is
// finite and of unit length there too, pointing up at the knob and down at the base.
glm::dvec3 normal(const patch_derivatives& d, double u, double v);

// The point (u, v) of a patch with its normal.
surface_point evaluate(std::size_t patch_index, double u, double v);

// Newell's frame to the primitive's object space: x stays, z becomes y (up), y becomes -z,
// scaled so that the teapot is `size` high and centred on its bounding box
// (docs/geometry.md). A rotation and a uniform scale, so normals map by the rotation alone.
glm::dvec3 to_object_space(glm::dvec3 newell, double size);
glm::dvec3 normal_to_object_space(glm::dvec3 newell);

// The bounding box of the surface in Newell's frame, measured: x from the handle's -3 to the
// spout's 3.4340 (a maximum of its tip's curve), y +-2 (the body), z 0 to 3.15 (base to knob).
inline constexpr double newell_height = 3.15;
inline constexpr glm::dvec3 newell_box_centre{0.217, 0, 1.575};
// The farthest control point from newell_box_centre (the surface lies in their convex hull):
// a bound on the teapot's radius about its centre, in Newell's units.
double newell_bounding_radius();

} // namespace halfway::renderer::teapot
