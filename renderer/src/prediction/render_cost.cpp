#include <halfway/protocol/mesh_size.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <limits>
#include <variant>

namespace halfway::renderer {

namespace {

constexpr double million = 1e6;

const std::array terms{
    render_cost_term{"fixed_ms", "one render", &render_cost_model::fixed_ms,
                     &render_cost_features::one},
    render_cost_term{"per_object_ms", "object", &render_cost_model::per_object_ms,
                     &render_cost_features::objects},
    render_cost_term{"per_megapixel_ms", "million image pixels (width x height)",
                     &render_cost_model::per_megapixel_ms, &render_cost_features::megapixels},
    render_cost_term{"per_mega_msaa_pixel_ms", "million framebuffer pixels with MSAA on",
                     &render_cost_model::per_mega_msaa_pixel_ms,
                     &render_cost_features::mega_msaa_pixels},
    render_cost_term{"per_framebuffer_megabyte_ms",
                     "million bytes of framebuffer pixels (colour 4 or, as float, 16 bytes; "
                     "depth 4)",
                     &render_cost_model::per_framebuffer_megabyte_ms,
                     &render_cost_features::framebuffer_megabytes},
    render_cost_term{"per_mega_float_pixel_ms",
                     "million framebuffer pixels read back as float (EXR, translucent, or "
                     "samples past msaa_samples)",
                     &render_cost_model::per_mega_float_pixel_ms,
                     &render_cost_features::mega_float_pixels},
    render_cost_term{"per_mega_fragment_ms",
                     "million framebuffer pixels shaded per fragment (full coverage assumed)",
                     &render_cost_model::per_mega_fragment_ms,
                     &render_cost_features::mega_fragments},
    render_cost_term{"per_mega_fragment_light_ms",
                     "million framebuffer pixels x lights, per-fragment shading",
                     &render_cost_model::per_mega_fragment_light_ms,
                     &render_cost_features::mega_fragment_lights},
    render_cost_term{
        "per_mega_msaa_fragment_ms", "million framebuffer pixels shaded per fragment with MSAA on",
        &render_cost_model::per_mega_msaa_fragment_ms, &render_cost_features::mega_msaa_fragments},
    render_cost_term{"per_mega_msaa_fragment_light_ms",
                     "million framebuffer pixels x lights, per-fragment shading with MSAA on",
                     &render_cost_model::per_mega_msaa_fragment_light_ms,
                     &render_cost_features::mega_msaa_fragment_lights},
    render_cost_term{"per_mega_fragment_triangle_light_ms",
                     "million triangles x lights, per-fragment shading",
                     &render_cost_model::per_mega_fragment_triangle_light_ms,
                     &render_cost_features::mega_fragment_triangle_lights},
    render_cost_term{"per_mega_vertex_ms", "million vertices drawn",
                     &render_cost_model::per_mega_vertex_ms, &render_cost_features::mega_vertices},
    render_cost_term{"per_mega_vertex_light_ms", "million vertices x lights, per-vertex shading",
                     &render_cost_model::per_mega_vertex_light_ms,
                     &render_cost_features::mega_vertex_lights},
    render_cost_term{"per_mega_triangle_ms", "million triangles drawn",
                     &render_cost_model::per_mega_triangle_ms,
                     &render_cost_features::mega_triangles},
    render_cost_term{"per_mega_explicit_triangle_ms", "million triangles of explicit meshes",
                     &render_cost_model::per_mega_explicit_triangle_ms,
                     &render_cost_features::mega_explicit_triangles},
    render_cost_term{"png_fast_per_megapixel_ms", "million pixels encoded as PNG, fast",
                     &render_cost_model::png_fast_per_megapixel_ms,
                     &render_cost_features::mega_png_fast_pixels},
    render_cost_term{"png_balanced_per_megapixel_ms", "million pixels encoded as PNG, balanced",
                     &render_cost_model::png_balanced_per_megapixel_ms,
                     &render_cost_features::mega_png_balanced_pixels},
    render_cost_term{"png_small_per_megapixel_ms", "million pixels encoded as PNG, small",
                     &render_cost_model::png_small_per_megapixel_ms,
                     &render_cost_features::mega_png_small_pixels},
    render_cost_term{"exr_zip_per_megapixel_ms", "million pixels encoded as EXR, fast (zip)",
                     &render_cost_model::exr_zip_per_megapixel_ms,
                     &render_cost_features::mega_exr_zip_pixels},
    render_cost_term{
        "exr_piz_per_megapixel_ms", "million pixels encoded as EXR, balanced or small (piz)",
        &render_cost_model::exr_piz_per_megapixel_ms, &render_cost_features::mega_exr_piz_pixels},
    render_cost_term{"tiff_per_megapixel_ms", "million pixels encoded as TIFF (zip)",
                     &render_cost_model::tiff_per_megapixel_ms,
                     &render_cost_features::mega_tiff_pixels},
    render_cost_term{"jpeg_per_megapixel_ms", "million pixels encoded as JPEG",
                     &render_cost_model::jpeg_per_megapixel_ms,
                     &render_cost_features::mega_jpeg_pixels},
    render_cost_term{"webp_per_megapixel_ms", "million pixels encoded as WebP",
                     &render_cost_model::webp_per_megapixel_ms,
                     &render_cost_features::mega_webp_pixels},
};

// The counts as doubles: a double holds any 64-bit count to within 1e-16 of its size and
// cannot overflow adding them, so no scene makes the estimate wrap to a small number.
struct drawn_totals {
    double vertices = 0;
    double triangles = 0;
    double explicit_triangles = 0;
};

drawn_totals drawn_totals_of(const protocol::scene& scene) {
    drawn_totals totals;
    constexpr double past_any_limit = double(std::numeric_limits<std::uint64_t>::max());
    for (const auto& o : scene.objects) {
        // The parser checked these same counts against max_vertices and max_triangles; an
        // "auto" count is the most it may choose. A count past 64 bits never reaches a
        // parsed scene; here it costs more than any limit allows.
        const auto size = protocol::drawn_size(o.shape);
        const double triangles = size ? double(size->triangles) : past_any_limit;
        totals.vertices += size ? double(size->vertices) : past_any_limit;
        totals.triangles += triangles;
        if (std::holds_alternative<protocol::explicit_mesh>(o.shape)) {
            totals.explicit_triangles += triangles;
        }
    }
    return totals;
}

// scene_renderer's framebuffer for the scene: RGB8 for opaque 8-bit output, RGBA32F (read back
// as float) for float output, translucency, or samples past the context's MSAA, which are
// drawn as `supersample` columns per pixel of msaa_samples each.
bool scene_is_opaque(const protocol::scene& scene) {
    return scene.image.background.a == 1 &&
           std::all_of(scene.objects.begin(), scene.objects.end(),
                       [](const protocol::object& o) { return o.surface.diffuse.a == 1; });
}

struct sample_split {
    std::uint32_t gl_samples = 1; // MSAA samples of the framebuffer
    std::uint32_t columns = 1;    // framebuffer columns per image column
};

sample_split split_samples(std::uint32_t samples, std::uint32_t msaa_samples) {
    sample_split split{std::max(samples, 1u), 1};
    while (split.gl_samples > std::max(msaa_samples, 1u)) {
        split.gl_samples /= 2;
        split.columns *= 2;
    }
    return split;
}

} // namespace

// Fitted by `build/bench/bench_cost_fit 3` (bench/cost_fit.cpp: the least CPU time of 3 runs of
// each of its scenes); docs/performance.md ("Render cost model") has the run, the machine and
// driver it ran on, its table and its error. The zeros are terms the non-negative fit found no
// cost in beyond what the others already carry. JPEG and WebP are not in that fit: their
// coefficients are the CPU time per million pixels of bench_png_encoders --lossy at the
// defaults, until a refit (cost_fit.cpp lists both formats).
render_cost_model::render_cost_model()
    : fixed_ms(0), per_object_ms(0.0015), per_megapixel_ms(0), per_mega_msaa_pixel_ms(56.33),
      per_framebuffer_megabyte_ms(3.134), per_mega_float_pixel_ms(23.38), per_mega_fragment_ms(0),
      per_mega_fragment_light_ms(10.83), per_mega_msaa_fragment_ms(0),
      per_mega_msaa_fragment_light_ms(10.35), per_mega_fragment_triangle_light_ms(60.52),
      per_mega_vertex_ms(35.35), per_mega_vertex_light_ms(9.769), per_mega_triangle_ms(169.3),
      per_mega_explicit_triangle_ms(254.6), png_fast_per_megapixel_ms(0),
      png_balanced_per_megapixel_ms(30.17), png_small_per_megapixel_ms(306.5),
      exr_zip_per_megapixel_ms(1.214), exr_piz_per_megapixel_ms(0), tiff_per_megapixel_ms(20.39),
      jpeg_per_megapixel_ms(2.9), webp_per_megapixel_ms(10.2), msaa_samples(4) {}

std::span<const render_cost_term> render_cost_terms() {
    return terms;
}

render_cost_features cost_features(const protocol::scene& scene, image_format format,
                                   std::uint32_t msaa_samples) {
    render_cost_features f;
    const double pixels = double(scene.image.width) * double(scene.image.height);
    const auto [gl_samples, columns] = split_samples(scene.image.samples, msaa_samples);
    const double framebuffer_pixels = pixels * columns;
    const bool opaque = scene_is_opaque(scene);
    const bool float_buffer = wants_float_samples(format) || !opaque || columns > 1;
    const double lights = double(scene.lights.size());
    const bool drawing = !scene.objects.empty();
    const bool per_fragment = scene.shading == protocol::shading_mode::fragment;

    f.objects = double(scene.objects.size());
    f.megapixels = pixels / million;
    if (gl_samples > 1) {
        f.mega_msaa_pixels = framebuffer_pixels / million;
    }
    const double pixel_bytes = (float_buffer ? 16.0 : 4.0) + (drawing ? 4.0 : 0.0);
    f.framebuffer_megabytes = framebuffer_pixels * pixel_bytes / million;
    if (float_buffer) {
        f.mega_float_pixels = framebuffer_pixels / million;
    }
    if (drawing && per_fragment) {
        f.mega_fragments = framebuffer_pixels / million;
        f.mega_fragment_lights = framebuffer_pixels * lights / million;
        if (gl_samples > 1) {
            f.mega_msaa_fragments = f.mega_fragments;
            f.mega_msaa_fragment_lights = f.mega_fragment_lights;
        }
    }
    const drawn_totals drawn = drawn_totals_of(scene);
    f.mega_vertices = drawn.vertices / million;
    f.mega_triangles = drawn.triangles / million;
    f.mega_explicit_triangles = drawn.explicit_triangles / million;
    if (per_fragment) {
        f.mega_fragment_triangle_lights = drawn.triangles * lights / million;
    }
    if (!per_fragment) {
        f.mega_vertex_lights = drawn.vertices * lights / million;
    }

    const double encoded = pixels * (opaque ? 3.0 : 4.0) / 3.0 / million;
    const auto preset = scene.output.compression;
    switch (format) {
    case image_format::png:
        (preset == protocol::compression_preset::fast       ? f.mega_png_fast_pixels
         : preset == protocol::compression_preset::balanced ? f.mega_png_balanced_pixels
                                                            : f.mega_png_small_pixels) = encoded;
        break;
    case image_format::exr:
        // encode(): zip for fast, piz otherwise.
        (preset == protocol::compression_preset::fast ? f.mega_exr_zip_pixels
                                                      : f.mega_exr_piz_pixels) = encoded;
        break;
    case image_format::tiff:
        f.mega_tiff_pixels = encoded;
        break;
    case image_format::jpeg:
        f.mega_jpeg_pixels = encoded;
        break;
    case image_format::webp:
        f.mega_webp_pixels = encoded;
        break;
    }
    return f;
}

double estimate_render_ms(const render_cost_features& features, const render_cost_model& model) {
    double total = 0;
    for (const auto& term : terms) {
        total += model.*term.coefficient * features.*term.feature;
    }
    return total;
}

double estimate_render_ms(const protocol::scene& scene, image_format format,
                          const render_cost_model& model) {
    return estimate_render_ms(cost_features(scene, format, model.msaa_samples), model);
}

nlohmann::json to_json(const render_cost_model& model) {
    nlohmann::json listed = nlohmann::json::array();
    for (const auto& term : terms) {
        listed.push_back({{"name", std::string(term.name)},
                          {"coefficient_ms", model.*term.coefficient},
                          {"per", std::string(term.description)}});
    }
    return {{"unit", "milliseconds of one worker"},
            {"estimate", "the sum of each coefficient_ms times the scene's count of its 'per'"},
            {"msaa_samples", model.msaa_samples},
            {"terms", std::move(listed)}};
}

} // namespace halfway::renderer
