#pragma once

// Which per-frame work a scene provably does not need: back faces no sample can show, a depth
// test that can reject nothing, and the pixels no object can reach. Pure geometry, no GL:
// scene_renderer applies the answers, draw_rules_test checks the rules, and scene_renderer_test
// checks that the image is the same, pixel for pixel, as with the depth test on and no face culled
// (render_options::full_pipeline).

#include <halfway/protocol/scene.hpp>

#include <glm/glm.hpp>

#include <compare>
#include <cstdint>
#include <optional>
#include <vector>

namespace halfway::renderer {

// Whether build_mesh makes this shape a closed surface (every edge, by position, shared by
// exactly two triangles running it in opposite directions) whose triangles run
// counter-clockwise seen from outside: the sphere, the box, a ring torus (minor radius below
// the major), a cylinder with its caps and a cone with its cap. Planes, open cylinders and cones,
// the teapot (its published patches leave the spout's and the body's rims open) and explicit meshes
// are not.
bool is_closed_outward(const protocol::mesh& shape);

// Whether, besides closed, the built mesh is a convex polyhedron: the sphere (its quads between
// two latitude rings are planar isosceles trapezoids inscribed in the sphere), the box, and the
// capped cylinder and cone (a prism and a pyramid over the same polygon). Not the torus.
bool is_convex_solid(const protocol::mesh& shape);

// How one object is drawn.
struct object_draw {
    // The object's bounding box lies strictly between the near and the far plane (by 1e-4 of
    // their distance): no clipping cuts it, and every sample it makes has a depth strictly
    // nearer than the far plane's, which the cleared depth buffer holds.
    bool inside_depth_range = false;
    bool cull_back_faces = false;
    // The winding of a front face in window space: clockwise where the transform to the window
    // mirrors (a negative determinant of the model-view's 3 x 3, or a projection that flips x or
    // y), since a mirror reverses every triangle's winding.
    bool front_faces_clockwise = false;
};

// How an object is drawn. Culling back faces changes no pixel exactly when no back-face sample
// could be the one that shows: the object is closed (is_closed_outward), opaque (a translucent
// back face would be blended in), the model's 3 x 3 is far from singular (a flattened object's
// two sides lie at one depth, where the depth test's choice between them is rounding), and
// it is inside_depth_range. Then the eye is outside the
// surface (it is at z = 0, behind the near plane), no clipping opens the surface, and along any
// ray from the eye the first crossing of a closed surface goes in: it is a front face and
// nearer than every back face on the ray, so the depth test would have rejected each back-face
// sample anyway. In exact arithmetic. In float, where a front face meets a back face at the
// silhouette their interpolated depths at a sample next to the shared edge can round to the
// back face's favour, and the depth-tested image then shows the back face's (unlit) colour
// there: culling changes those samples, to the front face's colour (3 samples of 27648 in
// scene_renderer_test's multisampled box; 6 of the 84 corpus scenes, docs/performance.md).
// `box_centre` and `box_half_extent` are the built mesh's bounding box in object space, `view` the
// camera's view matrix and `projection` its projection_matrix.
object_draw plan_object_draw(const protocol::object& object, glm::dvec3 box_centre,
                             glm::dvec3 box_half_extent, const glm::dmat4& view,
                             const protocol::camera& camera, const glm::dmat4& projection);

// Whether the scene needs a depth buffer and test, given how each object is drawn. Not when
// the test cannot reject a sample:
// - no object; a single plane (flat, so no sample is covered twice);
// - a single convex solid whose back faces are culled: a line meets a convex solid's surface
//   at most twice, once going in, so a ray from an eye outside it meets its front faces at
//   most once, and after culling every sample is covered by one triangle at most (where two
//   front faces share an edge, the rasterizer's fill rule gives a sample on it to one of
//   them); and it is inside_depth_range, so no sample lies at the far plane, where the test
//   against the cleared depth would have rejected it;
// - only translucent objects, each inside_depth_range: they write no depth (drawn back to
//   front, blended), so the test only ever compares with the cleared far depth, and every
//   sample is nearer than that.
bool needs_depth_test(const protocol::scene& scene, const std::vector<object_draw>& draws);

// A rectangle of window pixels, GL's way: x right and y up from the bottom-left corner.
struct window_rect {
    std::int32_t x = 0;
    std::int32_t y = 0;
    std::int32_t width = 0;
    std::int32_t height = 0;
    auto operator<=>(const window_rect&) const = default;
};

// The pixels of a width x height window that the object's box can cover, and so every sample
// its triangles can make: the box's 8 corners projected, their bounds widened by one pixel each
// way (rounding between double here and the rasteriser's float; an MSAA sample lies inside its
// pixel) and clipped to the window. Conservative: a projective map takes the box to the hull of
// the corners' images while every corner is in front of the eye, and clipping a triangle only
// takes parts of it away. Nullopt, meaning "any pixel", when a corner is at or behind the eye
// plane (clip w <= 0: the hull no longer holds) or a coordinate is not finite. An empty rect
// (width or height 0) when the box projects wholly outside the window.
std::optional<window_rect> window_bounds(const protocol::object& object, glm::dvec3 box_centre,
                                         glm::dvec3 box_half_extent, const glm::dmat4& view,
                                         const glm::dmat4& projection, std::uint32_t width,
                                         std::uint32_t height);

} // namespace halfway::renderer
