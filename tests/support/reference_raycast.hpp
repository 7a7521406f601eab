#pragma once

// Ground truth for accuracy measurements: the scene ray cast with EXACT geometry, one ray
// through each pixel centre, each hit shaded by reference_lighting.hpp in double precision.
// This is what per-pixel shading of the true surface gives: no tessellation, no interpolation,
// no float. Like reference_lighting it shares nothing with renderer/.
//
// Supported: sphere, plane, box and torus objects (the analytic primitives) and Newell's teapot
// (its Bezier patches intersected exactly: subdivided boxes, then Newton's method) under any
// invertible affine transform, perspective and orthographic cameras, every light kind, both
// lighting models. Opaque materials only (the first hit is the pixel). A scene with another
// primitive, an explicit mesh or a singular transform is refused: its exact surface is not
// what the ray caster knows.

#include <halfway/protocol/scene.hpp>

#include <glm/glm.hpp>

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace halfway::test {

struct raycast_image {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    // Per pixel, rows top to bottom: straight RGBA (the background where nothing is hit),
    // whether a surface was hit, and which object (-1: none).
    std::vector<glm::dvec4> colour;
    std::vector<std::uint8_t> covered;
    std::vector<int> object;
    // Which separately modelled surface of the object the hit is on: a teapot's body (with rim
    // and bottom) 0, handle 1, spout 2, lid 3; 0 for every other primitive. Where handle and
    // spout pierce the body, or the lid's rim meets the gap to the body's, the surfaces cross
    // or end at similar depths: like an edge between two objects, no shading decides those
    // pixels. May be empty (all 0).
    std::vector<int> part;
    // The hit's eye-space depth (0 where nothing is hit) and reference_regime there: where
    // neighbours' depths jump (a surface in front of another part of itself) or their regimes
    // differ (the equation's own discontinuities), shading accuracy does not decide a pixel.
    std::vector<double> depth;
    std::vector<std::uint32_t> regime;

    std::size_t index(std::uint32_t x, std::uint32_t y) const { return std::size_t{y} * width + x; }
};

// `clamp`: the RGB of each hit clamped to [0, 1] (what fragment shading writes to an 8-bit
// image); unclamped otherwise (float output).
std::variant<raycast_image, std::string> reference_raycast(const protocol::scene& scene,
                                                           bool clamp = true);

// The eye-space ray through the centre of pixel (x, y), rows top to bottom: origin and unit
// direction.
struct eye_ray {
    glm::dvec3 origin;
    glm::dvec3 direction;
};
eye_ray reference_pixel_ray(const protocol::scene& scene, std::uint32_t x, std::uint32_t y);

} // namespace halfway::test
