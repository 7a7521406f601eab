#include "image_error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

namespace halfway::test {

std::string error_stats::summary() const {
    char text[400];
    std::snprintf(text, sizeof text,
                  "shaded %zu px: rmse %.4f, max %.4f levels at (%u, %u), p99.9 %.4f, "
                  "psnr %.2f dB, >1: %.4f%%, "
                  ">4: %.4f%%; silhouette %zu px, discontinuity %zu px, coverage mismatches %zu, "
                  "non-finite %zu",
                  shaded_pixels, rmse_levels, max_abs_levels, worst_x, worst_y, p999_levels,
                  psnr_db, 100 * fraction_over_1, 100 * fraction_over_4, silhouette_pixels,
                  discontinuity_pixels, coverage_mismatches, non_finite_samples);
    return text;
}

error_stats measure_error(const raycast_image& truth, std::span<const float> render_rgba) {
    error_stats stats;
    const std::size_t pixels = std::size_t{truth.width} * truth.height;
    if (render_rgba.size() != 4 * pixels) {
        stats.non_finite_samples = std::numeric_limits<std::size_t>::max();
        return stats;
    }
    for (const float sample : render_rgba) {
        stats.non_finite_samples += std::isfinite(sample) ? 0 : 1;
    }
    // The object and part a pixel's ray meets (-1: none), edges clamped.
    const auto truth_object = [&](long x, long y) {
        x = std::clamp(x, 0L, long(truth.width) - 1);
        y = std::clamp(y, 0L, long(truth.height) - 1);
        const std::size_t at = truth.index(std::uint32_t(x), std::uint32_t(y));
        const int part = truth.part.empty() ? 0 : truth.part[at];
        return truth.covered[at] != 0 ? 4 * truth.object[at] + part : -1;
    };
    double squared = 0;
    std::vector<double> worst_per_pixel;
    std::size_t over_1 = 0;
    std::size_t over_4 = 0;
    for (std::uint32_t y = 0; y < truth.height; ++y) {
        for (std::uint32_t x = 0; x < truth.width; ++x) {
            const std::size_t at = truth.index(x, y);
            const float alpha = render_rgba[4 * at + 3];
            const bool render_whole = alpha >= 1.0f - 1e-6f;
            const bool render_empty = alpha <= 1e-6f;
            bool mixed = !render_whole && !render_empty;
            const bool centre = truth.covered[at] != 0;
            const int centre_object = truth_object(long(x), long(y));
            bool discontinuous = false;
            for (long dy = -1; dy <= 1 && !mixed; ++dy) {
                for (long dx = -1; dx <= 1 && !mixed; ++dx) {
                    const long nx = std::clamp(long(x) + dx, 0L, long(truth.width) - 1);
                    const long ny = std::clamp(long(y) + dy, 0L, long(truth.height) - 1);
                    const std::size_t near = truth.index(std::uint32_t(nx), std::uint32_t(ny));
                    mixed = truth_object(nx, ny) != centre_object ||
                            (centre && std::abs(truth.depth[near] - truth.depth[at]) >
                                           0.02 * truth.depth[at]);
                    discontinuous = discontinuous || truth.regime[near] != truth.regime[at];
                }
            }
            if (mixed) {
                ++stats.silhouette_pixels;
                continue;
            }
            if (centre && discontinuous) {
                ++stats.discontinuity_pixels;
                continue;
            }
            if (centre != render_whole) {
                ++stats.coverage_mismatches;
                continue;
            }
            if (!centre) {
                continue;
            }
            ++stats.shaded_pixels;
            double worst = 0;
            for (int c = 0; c < 3; ++c) {
                const double error = 255.0 * std::abs(double(render_rgba[4 * at + std::size_t(c)]) -
                                                      truth.colour[at][c]);
                squared += error * error;
                worst = std::max(worst, error);
            }
            if (worst > stats.max_abs_levels) {
                stats.max_abs_levels = worst;
                stats.worst_x = x;
                stats.worst_y = y;
            }
            worst_per_pixel.push_back(worst);
            over_1 += worst > 1 ? 1 : 0;
            over_4 += worst > 4 ? 1 : 0;
        }
    }
    if (stats.shaded_pixels > 0) {
        const double n = double(stats.shaded_pixels);
        stats.rmse_levels = std::sqrt(squared / (3 * n));
        stats.fraction_over_1 = double(over_1) / n;
        stats.fraction_over_4 = double(over_4) / n;
        const std::size_t rank = std::min(worst_per_pixel.size() - 1,
                                          std::size_t(0.999 * double(worst_per_pixel.size())));
        std::nth_element(worst_per_pixel.begin(), worst_per_pixel.begin() + long(rank),
                         worst_per_pixel.end());
        stats.p999_levels = worst_per_pixel[rank];
    }
    stats.psnr_db = stats.rmse_levels > 0 ? 20 * std::log10(255.0 / stats.rmse_levels)
                                          : std::numeric_limits<double>::infinity();
    return stats;
}

} // namespace halfway::test
