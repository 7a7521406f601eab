#pragma once

// Tessellation by error budget: "slices": "auto" (and/or "stacks") with "max_error" on a sphere
// or a torus. The renderer picks the cheapest tessellation its predictor expects to keep the
// object's worst shading error within max_error 8-bit levels for this scene: its lights,
// material, shading mode, model, camera and image size. docs/accuracy.md derives the predictor
// from the speed-against-error sweep and checks it there.
//
// The predictor (docs/accuracy.md, "The predictor, derived from the sweep"):
// - fragment shading: the error of the 64 x 32 grid as fitted to the sweep from the scene's
//   colour scale and the object's size on screen, falling as h^2 with the grid spacing h;
// - vertex shading: measured on the CPU in double on the 64 x 32 and 128 x 64 grids (5 points
//   per cell, the clamped corner colours interpolated against the equation on the exact
//   surface, points facing the camera, in the image and 1.5 px inside the silhouette), the
//   order from their ratio clamped to [1, 2]; cells straddling one of the equation's
//   discontinuities measured apart, by the step Gouraud would smear over them;
// - both: a 1.5 safety margin, and no chord more than 0.25 px inside the surface on screen.
// - Newell's teapot ("subdivisions": "auto", reported as subdivisions x subdivisions): no fit;
//   in both shading modes measured as Gouraud is on the sphere, on its patches cut into 8^2 and
//   16^2 cells each (teapot.hpp), the sagitta measured on the finer grid too.

#include <halfway/protocol/scene.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace halfway::renderer {

struct tessellation_choice {
    std::size_t object = 0;
    std::uint32_t slices = 0;
    std::uint32_t stacks = 0;
    double predicted_max_error = 0; // 8-bit levels, for the values chosen
    double max_error = 1;           // the budget asked for
    // False when the budget would need more than auto may choose (the worst case the limits
    // allow, or a fixed slices or stacks beside an auto one): the values are then the finest
    // allowed.
    bool meets_budget = true;
};

// The worst shading error, in 8-bit levels, the predictor expects of `scene.objects[index]`
// (a sphere or a torus) drawn with `slices` x `stacks`.
double predict_max_error(const protocol::scene& scene, std::size_t index, std::uint32_t slices,
                         std::uint32_t stacks);

// What "auto" becomes in this scene: one choice per sphere or torus with an "auto" count, in
// object order. An "auto" count gets the cheapest value the predictor expects to meet the
// budget, at least the primitive's minimum and at most protocol::most_auto_may_choose() (the
// worst case the scene's limits were checked against); a fixed count beside it stays as it is.
std::vector<tessellation_choice> choose_tessellation(const protocol::scene& scene);

// Whether any object still has an "auto" count.
bool has_auto_tessellation(const protocol::scene& scene);

// Replaces every "auto" count of the scene's objects by its choice (choose_tessellation), so
// that the scene holds only fixed counts and geometry can be built from it; returns the
// choices.
std::vector<tessellation_choice> resolve_auto_tessellation(protocol::scene& scene);

// "objects/0=146x73;predicted=0.81;max_error=1" for each choice, separated by ", ": the
// Halfway-Tessellation response header and the CLI's stderr line.
std::string describe(const std::vector<tessellation_choice>& choices);

// The shading error, in 8-bit levels, the predictor expects of a whole frame: the worst of
// its objects' predicted maxima, and the largest of their predicted RMS (the image's RMS is a
// mean of theirs weighted by area, so no larger). The RMS takes the fitted or measured maximum
// and the shape of the error on the reference grid, sampled as the shader shades it, weighted
// by area on screen. Both include the predictor's 1.5 margin, and like the metric leave the
// silhouettes apart: a tessellation too coarse for its silhouette (which "auto" never chooses)
// still has its shading error predicted.
struct shading_error_prediction {
    double max_levels = 0;
    double rms_levels = 0;
};

// The prediction of the frame `scene` renders ("auto" counts as they will be chosen); nullopt
// when an object has no predictor: an explicit mesh, a cylinder or a cone, and a box or a plane
// under vertex shading. A box or a plane shaded per fragment is exact (0).
std::optional<shading_error_prediction> predict_shading_error(const protocol::scene& scene);

// resolve_auto_tessellation and predict_shading_error at once, as a worker needs them before it
// draws: each object's error model is measured once for both (predict_shading_error of the
// resolved scene measures it again).
struct resolved_frame {
    std::vector<tessellation_choice> choices;
    std::optional<shading_error_prediction> predicted;
};
resolved_frame resolve_auto_tessellation_and_predict(protocol::scene& scene);

// "max=0.81, rms=0.2", or "unknown" where nothing is predicted: the Halfway-Error response
// header.
std::string describe(const std::optional<shading_error_prediction>& predicted);

} // namespace halfway::renderer
