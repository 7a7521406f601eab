#pragma once

// What a validated scene will cost one worker to render, read back and encode, predicted
// before it is queued and without building any geometry: a sum of terms, each a fitted
// coefficient (milliseconds of one worker) times a count read off the scene (pixels, samples,
// lights, the vertices and triangles protocol::drawn_size reports, which for "auto"
// tessellation is the worst case the limits were checked against). The coefficients are fitted
// by bench/cost_fit.cpp to this renderer on Mesa llvmpipe; docs/performance.md ("Render cost
// model") has the fit, its error and what the model does not see.
//
// "One worker" is one scene_renderer with LP_NUM_THREADS rasteriser threads as halfwayd gives
// each worker (2 on this 2-core machine), the machine otherwise idle.

#include <halfway/protocol/scene.hpp>
#include <halfway/renderer/encoding/encode.hpp>

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <span>
#include <string_view>

namespace halfway::renderer {

// The counts the model multiplies, each in the unit of its term (millions for the large ones).
// Every field is finite and non-negative for any scene.
struct render_cost_features {
    double one = 1;        // the fixed overhead of a render
    double objects = 0;    // draw calls, uniforms, one mesh build each
    double megapixels = 0; // width x height: clear, read back, row order
    // Framebuffer pixels with MSAA on: 2 and 4 samples cost llvmpipe the same per pixel.
    double mega_msaa_pixels = 0;
    double framebuffer_megabytes = 0; // colour (4 or, as float, 16) and depth (4) bytes a pixel
    double mega_float_pixels = 0;     // framebuffer pixels read back as float (EXR, translucent,
                                      // samples past the context's MSAA)
    double mega_fragments = 0;        // fragment shading: framebuffer pixels, full coverage
    double mega_fragment_lights = 0;  // fragment shading: framebuffer pixels x lights
    // The same again with MSAA on: llvmpipe then shades each covered sample rather than each
    // pixel, off its fast path (several times the single-sample cost).
    double mega_msaa_fragments = 0;
    double mega_msaa_fragment_lights = 0;
    // Per-fragment shading, triangles x lights: llvmpipe shades 4 x 4 blocks, so a triangle of
    // a few pixels costs a block's worth of fragments, however few it covers.
    double mega_fragment_triangle_lights = 0;
    double mega_vertices = 0;           // built, uploaded and transformed
    double mega_vertex_lights = 0;      // vertex shading: vertices x lights
    double mega_triangles = 0;          // indices built, set up and rasterised
    double mega_explicit_triangles = 0; // of explicit meshes: faces triangulated, normals summed
    // Encoding, per million pixels of the output (x channels / 3: RGBA costs 4/3 of RGB), for
    // the one format and preset the scene is encoded with.
    double mega_png_fast_pixels = 0;
    double mega_png_balanced_pixels = 0;
    double mega_png_small_pixels = 0;
    double mega_exr_zip_pixels = 0;
    double mega_exr_piz_pixels = 0;
    double mega_tiff_pixels = 0;
    double mega_jpeg_pixels = 0;
    double mega_webp_pixels = 0;
};

// Coefficients in milliseconds of one worker per unit of their feature; the defaults are the
// fit of bench/cost_fit.cpp (render_cost.cpp says which run).
struct render_cost_model {
    double fixed_ms;
    double per_object_ms;
    double per_megapixel_ms;
    double per_mega_msaa_pixel_ms;
    double per_framebuffer_megabyte_ms;
    double per_mega_float_pixel_ms;
    double per_mega_fragment_ms;
    double per_mega_fragment_light_ms;
    double per_mega_msaa_fragment_ms;
    double per_mega_msaa_fragment_light_ms;
    double per_mega_fragment_triangle_light_ms;
    double per_mega_vertex_ms;
    double per_mega_vertex_light_ms;
    double per_mega_triangle_ms;
    double per_mega_explicit_triangle_ms;
    double png_fast_per_megapixel_ms;
    double png_balanced_per_megapixel_ms;
    double png_small_per_megapixel_ms;
    double exr_zip_per_megapixel_ms;
    double exr_piz_per_megapixel_ms;
    double tiff_per_megapixel_ms;
    double jpeg_per_megapixel_ms;
    double webp_per_megapixel_ms;
    // Not fitted: GL_MAX_SAMPLES of the context the coefficients were measured with (Mesa
    // llvmpipe 22.3.6: 4). More samples than this are drawn as supersampled columns, each a
    // full framebuffer of fragments (scene_renderer).
    std::uint32_t msaa_samples;

    render_cost_model();
};

// One term of the model: its coefficient, its feature, and what they mean, for the bench's
// fit, /v1/info and the docs.
struct render_cost_term {
    std::string_view name;        // "per_megapixel_ms": the coefficient's /v1/info key
    std::string_view description; // what the feature counts, with its unit
    double render_cost_model::*coefficient;
    double render_cost_features::*feature;
};

std::span<const render_cost_term> render_cost_terms();

// The default refusal threshold for halfwayd's --max-render-cost: about 2 s of one worker, in
// the model's unit.
inline constexpr double default_max_render_cost_ms = 2000;

// O(objects + lights); allocates nothing; never builds geometry. The scene must be one
// protocol::parse_scene accepted (then every count is bounded by its limits), but any scene
// gives finite, non-negative features.
render_cost_features cost_features(const protocol::scene& scene, image_format format,
                                   std::uint32_t msaa_samples = render_cost_model{}.msaa_samples);

double estimate_render_ms(const render_cost_features& features, const render_cost_model& model);
double estimate_render_ms(const protocol::scene& scene, image_format format,
                          const render_cost_model& model = {});

// {"unit": "ms of one worker", "msaa_samples": 4,
//  "terms": [{"name": "fixed_ms", "coefficient": 1.2, "per": "render"}, ...]}
nlohmann::json to_json(const render_cost_model& model);

} // namespace halfway::renderer
