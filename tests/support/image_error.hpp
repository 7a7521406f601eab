#pragma once

// Error of a rendered image against the ray-cast ground truth (reference_raycast.hpp), in
// 8-bit levels but from float samples, so that quantization hides nothing. Shading error and
// coverage (silhouette) differences are reported apart: a pixel the edge of a surface crosses
// is partly covered in truth, and rasterization and a pixel-centre ray disagree there by
// design, whatever the shading.

#include "reference_raycast.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace halfway::test {

struct error_stats {
    // Pixels covered in both images whose 3x3 neighbourhood is covered in truth too, and
    // whose render coverage is whole: where shading alone decides the colour.
    std::size_t shaded_pixels = 0;
    double rmse_levels = 0;     // over the RGB channels of the shaded pixels
    double max_abs_levels = 0;  // the worst channel of any shaded pixel
    double psnr_db = 0;         // 20 log10(255 / rmse); infinite when rmse is 0
    double fraction_over_1 = 0; // of shaded pixels, those whose worst channel is > 1 level off
    double fraction_over_4 = 0;
    // The worst channel's error that 99.9% of shaded pixels stay within.
    double p999_levels = 0;
    // Where max_abs_levels is (x, y), for looking at it.
    std::uint32_t worst_x = 0, worst_y = 0;
    // Pixels near a silhouette (the truth's 3x3 neighbourhood mixes covered and not, or two
    // objects, as where a sphere meets the floor it rests on, or depths more than 2% apart, as
    // where a torus's tube passes in front of itself; or the render covers the pixel partly):
    // left out of the shading numbers. Which surface a ray meets there depends on
    // sub-pixel geometry (the facets of a tessellation lie inside the true surface), not on
    // shading.
    std::size_t silhouette_pixels = 0;
    // Away from any silhouette, pixels covered in one image and not the other.
    std::size_t coverage_mismatches = 0;
    // Pixels whose 3x3 neighbourhood spans one of the equation's own discontinuities (the
    // N.L > 0 switch of a light's specular term, a spot's cone edge; raycast_image::regime):
    // no tessellation makes them converge, so they are left out of the shading numbers.
    std::size_t discontinuity_pixels = 0;
    // NaN or infinite samples anywhere in the render.
    std::size_t non_finite_samples = 0;

    std::string summary() const;
};

// `render_rgba`: 4 floats per pixel, rows top to bottom, straight colour with alpha =
// coverage (render over a background of alpha 0). Compared with truth's colour; the render's
// colour is read as is (clamped or not, as it was rendered).
error_stats measure_error(const raycast_image& truth, std::span<const float> render_rgba);

} // namespace halfway::test
