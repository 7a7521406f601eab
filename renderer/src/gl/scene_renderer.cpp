#include "gl/gl_check.hpp"
#include "gl/gl_handle.hpp"
#include "gl/gl_program.hpp"
#include "gl/shader_variant.hpp"

#include <halfway/protocol/byte_budget_lru.hpp>
#include <halfway/protocol/transform.hpp>
#include <halfway/renderer/geometry/camera_matrices.hpp>
#include <halfway/renderer/geometry/draw_rules.hpp>
#include <halfway/renderer/geometry/mesh_builder.hpp>
#include <halfway/renderer/geometry/normal_matrix.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <compare>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <utility>

namespace halfway::renderer {

namespace {

using clock_type = std::chrono::steady_clock;

double elapsed_ms(clock_type::time_point since) {
    return std::chrono::duration<double, std::milli>(clock_type::now() - since).count();
}

// A point light farther than this (eye space, largest coordinate) is drawn as a directional
// light with its attenuation and spot factor folded into its colour: float eye-space
// arithmetic on such a position would overflow (w = 1e-30 puts it at 1e30 and beyond), and
// from that far the direction to it is the same for every point of the scene to better than
// float precision.
constexpr double far_light_distance = 1e15;

// One light as the shader receives it: eye space, possibly folded from a far point light.
struct eye_light {
    glm::dvec4 position;                 // eye space; w = 0 for directional
    glm::dvec3 spot_direction{0, 0, -1}; // eye space, unit
    double spot_cos_cutoff = -1;
    double spot_exponent = 0;
    glm::dvec3 attenuation{1, 0, 0};
    double folded_factor = 1; // constant attenuation x spot of a far light, else 1
    light_variant variant;
    const protocol::light* source = nullptr;
};

std::vector<eye_light> eye_space_lights(const protocol::scene& scene, const glm::dmat4& view) {
    std::vector<eye_light> lights;
    const glm::dmat3 view3(view);
    for (const auto& l : scene.lights) {
        eye_light e;
        e.source = &l;
        const bool world = l.frame == protocol::light_frame::world;
        if (l.is_directional()) {
            const glm::dvec3 d = world ? view3 * glm::dvec3(l.position) : glm::dvec3(l.position);
            e.position = glm::dvec4(protocol::unit_direction(d).value_or(glm::dvec3(0, 0, 1)), 0);
            e.variant.directional = true;
            lights.push_back(e);
            continue;
        }
        const glm::dvec3 point = glm::dvec3(l.position) / l.position.w;
        const glm::dvec3 eye_point = world ? glm::dvec3(view * glm::dvec4(point, 1)) : point;
        if (l.spot) {
            const glm::dvec3 s = world ? view3 * l.spot->direction : l.spot->direction;
            e.spot_direction = protocol::unit_direction(s).value_or(glm::dvec3(0, 0, -1));
            e.spot_cos_cutoff = protocol::sin_cos_degrees(l.spot->cutoff).y;
            e.spot_exponent = l.spot->exponent;
        }
        e.attenuation = l.attenuation;
        const double largest =
            std::max({std::abs(eye_point.x), std::abs(eye_point.y), std::abs(eye_point.z)});
        if (!(largest <= far_light_distance)) {
            const glm::dvec3 direction =
                protocol::unit_direction(eye_point).value_or(glm::dvec3(0, 0, 1));
            const double d = largest * glm::length(eye_point / largest);
            double factor = 1 / (l.attenuation.x + d * (l.attenuation.y + d * l.attenuation.z));
            if (l.spot) {
                const double c = glm::dot(-direction, e.spot_direction);
                factor *=
                    c >= e.spot_cos_cutoff
                        ? (e.spot_exponent == 0 ? 1.0 : std::pow(std::max(c, 0.0), e.spot_exponent))
                        : 0.0;
            }
            e.position = glm::dvec4(direction, 0);
            e.folded_factor = std::isfinite(factor) ? factor : 0.0;
            e.variant.directional = true;
        } else {
            e.position = glm::dvec4(eye_point, 1);
            e.variant.attenuated = l.attenuation != glm::dvec3(1, 0, 0);
            e.variant.spot = l.spot.has_value();
        }
        lights.push_back(e);
    }
    return lights;
}

bool scene_is_opaque(const protocol::scene& scene) {
    return scene.image.background.a == 1 &&
           std::all_of(scene.objects.begin(), scene.objects.end(),
                       [](const protocol::object& o) { return o.surface.diffuse.a == 1; });
}

shader_variant variant_of(const protocol::scene& scene, const std::vector<eye_light>& lights,
                          const render_options& options) {
    shader_variant v;
    for (const auto& l : lights) {
        v.lights.push_back(l.variant);
    }
    v.shading = scene.shading;
    v.model = scene.model;
    v.orthographic = scene.view.projection == protocol::projection_kind::orthographic;
    v.clamp_colour = options.clamp_colour.value_or(!options.float_samples);
    return v;
}

// An object's geometry on the GPU, re-centred on its bounding box so that coordinates far
// from the origin keep their precision when they become floats (docs/protocol.md section 4).
struct uploaded_mesh {
    gl_buffer vertices;
    gl_buffer indices;
    GLsizei index_count = 0;
    GLsizei vertex_count = 0;
    glm::dvec3 centre{0};
    glm::dvec3 half_extent{0}; // of the bounding box around centre, object space
};

uploaded_mesh upload(const mesh_data& mesh, const stop_predicate& should_stop = {}) {
    stop_poll poll(should_stop);
    uploaded_mesh out;
    glm::dvec3 low(std::numeric_limits<double>::infinity());
    glm::dvec3 high(-std::numeric_limits<double>::infinity());
    for (const auto& p : mesh.positions) {
        low = glm::min(low, p);
        high = glm::max(high, p);
    }
    if (!mesh.positions.empty()) {
        out.centre = low + (high - low) * 0.5;
        out.half_extent = (high - low) * 0.5;
    }
    std::vector<float> interleaved;
    interleaved.reserve(mesh.positions.size() * 6);
    for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
        poll.step();
        const glm::dvec3 p = mesh.positions[i] - out.centre;
        const glm::dvec3& n = mesh.normals[i];
        for (double v : {p.x, p.y, p.z, n.x, n.y, n.z}) {
            interleaved.push_back(static_cast<float>(v));
        }
    }
    out.vertex_count = static_cast<GLsizei>(mesh.positions.size());
    out.index_count = static_cast<GLsizei>(mesh.indices.size());
    if (out.vertex_count == 0 || out.index_count == 0) {
        return out;
    }
    out.vertices = create_buffer();
    glNamedBufferStorage(out.vertices.id(),
                         static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
                         interleaved.data(), 0);
    out.indices = create_buffer();
    glNamedBufferStorage(out.indices.id(),
                         static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
                         mesh.indices.data(), 0);
    HALFWAY_GL_CHECK("upload mesh");
    return out;
}

constexpr std::uint64_t geometry_entry_overhead_bytes = 256;

std::uint64_t uploaded_bytes(const uploaded_mesh& mesh) {
    return std::uint64_t{6 * sizeof(float)} * static_cast<std::uint64_t>(mesh.vertex_count) +
           std::uint64_t{sizeof(std::uint32_t)} * static_cast<std::uint64_t>(mesh.index_count) +
           geometry_entry_overhead_bytes;
}

// A count in a geometry key. render() resolves "auto" before any geometry is looked up, so
// none reaches here; should one, 0 (never a valid count) keeps it off every built mesh's key.
unsigned count_of(const protocol::tessellation_count& count) {
    return count.fixed().value_or(0);
}

// Everything build_mesh reads from a mesh: equal keys build identical geometry. Doubles are
// written exactly (%a). An explicit mesh without a digest has no key.
std::optional<std::string> geometry_key(const protocol::mesh& shape) {
    char key[256];
    if (const auto* s = std::get_if<protocol::sphere>(&shape)) {
        std::snprintf(key, sizeof key, "sphere %a %u %u", s->radius, count_of(s->slices),
                      count_of(s->stacks));
    } else if (const auto* b = std::get_if<protocol::box>(&shape)) {
        std::snprintf(key, sizeof key, "box %a %a %a", b->size.x, b->size.y, b->size.z);
    } else if (const auto* p = std::get_if<protocol::plane>(&shape)) {
        std::snprintf(key, sizeof key, "plane %a %a %u %u", p->size.x, p->size.y, p->divisions_x,
                      p->divisions_z);
    } else if (const auto* c = std::get_if<protocol::cylinder>(&shape)) {
        std::snprintf(key, sizeof key, "cylinder %a %a %u %u %d", c->radius, c->height, c->slices,
                      c->stacks, int(c->caps));
    } else if (const auto* k = std::get_if<protocol::cone>(&shape)) {
        std::snprintf(key, sizeof key, "cone %a %a %u %u %d", k->radius, k->height, k->slices,
                      k->stacks, int(k->cap));
    } else if (const auto* t = std::get_if<protocol::torus>(&shape)) {
        std::snprintf(key, sizeof key, "torus %a %a %u %u", t->major_radius, t->minor_radius,
                      count_of(t->slices), count_of(t->stacks));
    } else if (const auto* pot = std::get_if<protocol::teapot>(&shape)) {
        std::snprintf(key, sizeof key, "teapot %a %u", pot->size, count_of(pot->subdivisions));
    } else {
        const auto& m = std::get<protocol::explicit_mesh>(shape);
        if (m.digest.empty()) {
            return std::nullopt;
        }
        return "mesh " + m.digest;
    }
    return std::string(key);
}

void bind_mesh(GLuint vao, const uploaded_mesh& mesh) {
    glVertexArrayVertexBuffer(vao, 0, mesh.vertices.id(), 0, 6 * sizeof(float));
    glVertexArrayElementBuffer(vao, mesh.indices.id());
}

template <std::size_t N>
std::array<float, N> to_floats(const double* values) {
    std::array<float, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
        out[i] = static_cast<float>(values[i]);
    }
    return out;
}

// Sets every uniform of one object: matrices composed in double and rounded to float once,
// and the AmbientProduct / DiffuseProduct / SpecularProduct of each light with this material.
void set_object_uniforms(GLuint program, const protocol::scene& scene,
                         const protocol::object& object, const uploaded_mesh& mesh,
                         const glm::dmat4& view, const glm::dmat4& projection,
                         const std::vector<eye_light>& lights) {
    const auto location = [&](const char* name) {
        return glGetUniformLocation(program, name);
    };
    glm::dmat4 recentre(1.0);
    recentre[3] = glm::dvec4(mesh.centre, 1);
    const glm::dmat4 model_view = view * object.model * recentre;
    const glm::dmat3 normals = normal_matrix(glm::dmat3(model_view));
    const glm::mat4 model_view_f(model_view);
    const glm::mat4 projection_f(projection);
    const glm::mat3 normals_f(normals);
    glProgramUniformMatrix4fv(program, location("u_model_view"), 1, GL_FALSE, &model_view_f[0][0]);
    glProgramUniformMatrix4fv(program, location("u_projection"), 1, GL_FALSE, &projection_f[0][0]);
    glProgramUniformMatrix3fv(program, location("u_normal_matrix"), 1, GL_FALSE, &normals_f[0][0]);

    const protocol::material& m = object.surface;
    const glm::dvec3 base =
        glm::dvec3(m.emission) + glm::dvec3(scene.ambient) * glm::dvec3(m.ambient);
    glProgramUniform3f(program, location("u_base_colour"), static_cast<float>(base.r),
                       static_cast<float>(base.g), static_cast<float>(base.b));
    glProgramUniform1f(program, location("u_shininess"), static_cast<float>(m.shininess));
    glProgramUniform1f(program, location("u_alpha"), static_cast<float>(m.diffuse.a));
    if (lights.empty()) {
        return;
    }
    const std::size_t n = lights.size();
    std::vector<float> position(4 * n), attenuation(3 * n), spot_direction(3 * n), cutoff(n),
        exponent(n), ambient(3 * n), diffuse(3 * n), specular(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        const eye_light& l = lights[i];
        const auto put3 = [&](std::vector<float>& target, glm::dvec3 v) {
            target[3 * i] = static_cast<float>(v.x);
            target[3 * i + 1] = static_cast<float>(v.y);
            target[3 * i + 2] = static_cast<float>(v.z);
        };
        for (int k = 0; k < 4; ++k) {
            position[4 * i + static_cast<std::size_t>(k)] = static_cast<float>(l.position[k]);
        }
        put3(attenuation, l.attenuation);
        put3(spot_direction, l.spot_direction);
        cutoff[i] = static_cast<float>(l.spot_cos_cutoff);
        exponent[i] = static_cast<float>(l.spot_exponent);
        put3(ambient, l.folded_factor * glm::dvec3(l.source->ambient) * glm::dvec3(m.ambient));
        put3(diffuse, l.folded_factor * glm::dvec3(l.source->diffuse) * glm::dvec3(m.diffuse));
        put3(specular, l.folded_factor * glm::dvec3(l.source->specular) * glm::dvec3(m.specular));
    }
    const auto count = static_cast<GLsizei>(n);
    glProgramUniform4fv(program, location("u_light_position"), count, position.data());
    glProgramUniform3fv(program, location("u_light_attenuation"), count, attenuation.data());
    glProgramUniform3fv(program, location("u_spot_direction"), count, spot_direction.data());
    glProgramUniform1fv(program, location("u_spot_cos_cutoff"), count, cutoff.data());
    glProgramUniform1fv(program, location("u_spot_exponent"), count, exponent.data());
    glProgramUniform3fv(program, location("u_ambient_product"), count, ambient.data());
    glProgramUniform3fv(program, location("u_diffuse_product"), count, diffuse.data());
    glProgramUniform3fv(program, location("u_specular_product"), count, specular.data());
    HALFWAY_GL_CHECK("object uniforms");
}

// The union of the objects' window_bounds in a width x height target, or nullopt where that is
// the whole target (a box reaching behind the eye, or boxes covering it all): then a scissor
// would cut nothing.
std::optional<window_rect>
window_bounds_of_objects(const protocol::scene& scene,
                         const std::vector<std::shared_ptr<const uploaded_mesh>>& meshes,
                         const glm::dmat4& view, const glm::dmat4& projection, std::uint32_t width,
                         std::uint32_t height) {
    std::int32_t x0 = static_cast<std::int32_t>(width);
    std::int32_t y0 = static_cast<std::int32_t>(height);
    std::int32_t x1 = 0;
    std::int32_t y1 = 0;
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        if (meshes[i]->index_count == 0) {
            continue;
        }
        const auto bounds = window_bounds(scene.objects[i], meshes[i]->centre,
                                          meshes[i]->half_extent, view, projection, width, height);
        if (!bounds) {
            return std::nullopt;
        }
        if (bounds->width > 0 && bounds->height > 0) {
            x0 = std::min(x0, bounds->x);
            y0 = std::min(y0, bounds->y);
            x1 = std::max(x1, bounds->x + bounds->width);
            y1 = std::max(y1, bounds->y + bounds->height);
        }
    }
    if (x1 <= x0 || y1 <= y0) {
        return window_rect{}; // nothing drawn reaches the target
    }
    const window_rect reach{x0, y0, x1 - x0, y1 - y0};
    if (reach ==
        window_rect{0, 0, static_cast<std::int32_t>(width), static_cast<std::int32_t>(height)}) {
        return std::nullopt;
    }
    return reach;
}

// The framebuffer of one image size and format, kept between jobs of the same shape.
struct render_target {
    struct shape {
        std::uint32_t width = 0;
        std::uint32_t height = 0;
        std::uint32_t samples = 1;
        GLenum colour_format = GL_RGB8;
        bool depth = false;
        auto operator<=>(const shape&) const = default;
    };
    shape key;
    gl_framebuffer draw;
    gl_renderbuffer colour;
    gl_renderbuffer depth;
    // Only with samples > 1: the single-sample framebuffer the multisampled one resolves into.
    gl_framebuffer resolved;
    gl_renderbuffer resolved_colour;

    GLuint read_framebuffer() const { return resolved ? resolved.id() : draw.id(); }
};

std::optional<render_target> make_target(const render_target::shape& key, std::string& error) {
    render_target t;
    t.key = key;
    const auto w = static_cast<GLsizei>(key.width);
    const auto h = static_cast<GLsizei>(key.height);
    const auto samples = static_cast<GLsizei>(key.samples);
    t.draw = create_framebuffer();
    t.colour = create_renderbuffer();
    if (key.samples > 1) {
        glNamedRenderbufferStorageMultisample(t.colour.id(), samples, key.colour_format, w, h);
    } else {
        glNamedRenderbufferStorage(t.colour.id(), key.colour_format, w, h);
    }
    glNamedFramebufferRenderbuffer(t.draw.id(), GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                   t.colour.id());
    if (key.depth) {
        t.depth = create_renderbuffer();
        // A float depth buffer with reversed Z (glClipControl below) keeps near 1e-3 and far
        // 1e5 apart: float's exponent spreads precision where 1/z puts the depth values.
        if (key.samples > 1) {
            glNamedRenderbufferStorageMultisample(t.depth.id(), samples, GL_DEPTH_COMPONENT32F, w,
                                                  h);
        } else {
            glNamedRenderbufferStorage(t.depth.id(), GL_DEPTH_COMPONENT32F, w, h);
        }
        glNamedFramebufferRenderbuffer(t.draw.id(), GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                                       t.depth.id());
    }
    if (glCheckNamedFramebufferStatus(t.draw.id(), GL_DRAW_FRAMEBUFFER) !=
        GL_FRAMEBUFFER_COMPLETE) {
        error = "the framebuffer is incomplete";
        return std::nullopt;
    }
    if (key.samples > 1) {
        t.resolved = create_framebuffer();
        t.resolved_colour = create_renderbuffer();
        glNamedRenderbufferStorage(t.resolved_colour.id(), key.colour_format, w, h);
        glNamedFramebufferRenderbuffer(t.resolved.id(), GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                       t.resolved_colour.id());
        if (glCheckNamedFramebufferStatus(t.resolved.id(), GL_DRAW_FRAMEBUFFER) !=
            GL_FRAMEBUFFER_COMPLETE) {
            error = "the resolve framebuffer is incomplete";
            return std::nullopt;
        }
    }
    if (auto errors = drain_gl_errors()) {
        error = "allocating the framebuffer: " + *errors;
        return std::nullopt;
    }
    return t;
}

// RGB rows top to bottom from GL's RGBA rows, which run bottom to top: one pass, two pixels
// at a time (8 bytes read, 6 written, the word's top 2 bytes overwritten by the next store).
void rgb_rows_top_down(const std::uint8_t* rgba, std::size_t width, std::size_t height,
                       std::uint8_t* rgb) {
    static_assert(std::endian::native == std::endian::little, "bytes taken from a word's low end");
    const std::size_t pairs = width / 2;
    for (std::size_t y = 0; y < height; ++y) {
        const std::uint8_t* in = rgba + (height - 1 - y) * width * 4;
        std::uint8_t* out = rgb + y * width * 3;
        const bool last_row = y + 1 == height;
        // The last row's last pair stores 6 bytes exactly: its 8-byte store would run past
        // the image.
        const std::size_t word_pairs = last_row && pairs > 0 && width % 2 == 0 ? pairs - 1 : pairs;
        std::size_t i = 0;
        for (; i < word_pairs; ++i) {
            std::uint64_t two = 0;
            std::memcpy(&two, in + 8 * i, 8);
            const std::uint64_t packed = (two & 0xFFFFFFu) | ((two >> 8) & 0xFFFFFF000000u);
            std::memcpy(out + 6 * i, &packed, 8);
        }
        for (std::size_t x = 2 * i; x < width; ++x) {
            std::memcpy(out + 3 * x, in + 4 * x, 3);
        }
    }
}

std::uint8_t quantize(float c) {
    // docs/protocol.md section 8: round(clamp(c, 0, 1) * 255), halves rounding up.
    const float clamped = std::clamp(c, 0.0f, 1.0f);
    return static_cast<std::uint8_t>(std::floor(clamped * 255.0f + 0.5f));
}

} // namespace

bool is_translucent(const protocol::object& object) {
    return object.surface.diffuse.a < 1;
}

// The float framebuffer `raw` (bottom-up rows of supersample columns per pixel, premultiplied)
// into `picture`'s samples, top-down: the mean of each pixel's columns (a box filter). Float
// output (EXR) keeps the premultiplied colour, as OpenEXR expects. 8-bit output is straight
// alpha: only a translucent background makes alpha below 1 (over an opaque one it is 1
// whatever the objects), so only then is colour divided by alpha, and where nothing covers the
// pixel (alpha 0) it is the background's colour rather than the premultiplied zero.
void resolve_float_samples(const std::vector<float>& raw, const protocol::rgba& bg,
                           bool float_samples, std::uint32_t supersample, image& picture) {
    const std::size_t channels = picture.channels;
    const std::size_t image_width = picture.width;
    const std::size_t height = picture.height;
    const std::size_t row_pixels = image_width * supersample;
    picture.premultiplied_alpha = float_samples && channels == 4;
    const bool straighten = !float_samples && bg.a < 1;
    const std::array<float, 3> uncovered{static_cast<float>(bg.r), static_cast<float>(bg.g),
                                         static_cast<float>(bg.b)};
    std::vector<float> samples(image_width * height * channels);
    for (std::size_t y = 0; y < height; ++y) {
        const float* source = raw.data() + (height - 1 - y) * row_pixels * 4;
        float* out = samples.data() + y * image_width * channels;
        for (std::size_t x = 0; x < image_width; ++x) {
            std::array<float, 4> sum{};
            for (std::size_t k = 0; k < supersample; ++k) {
                for (std::size_t c = 0; c < 4; ++c) {
                    sum[c] += source[4 * (x * supersample + k) + c];
                }
            }
            for (float& v : sum) {
                v /= static_cast<float>(supersample);
            }
            const float a = sum[3];
            if (straighten) {
                if (a > 0) {
                    const float inverse = 1.0f / a;
                    for (std::size_t c = 0; c < 3; ++c) {
                        sum[c] *= inverse;
                    }
                } else {
                    std::copy(uncovered.begin(), uncovered.end(), sum.begin());
                }
            }
            std::copy_n(sum.begin(), channels, out + channels * x);
        }
    }
    if (float_samples) {
        picture.samples_float = std::move(samples);
    } else {
        picture.samples_8bit.resize(samples.size());
        std::transform(samples.begin(), samples.end(), picture.samples_8bit.begin(), quantize);
    }
}

struct scene_renderer::impl {
    gl_context context;
    std::map<shader_variant, gl_program> programs;
    std::map<shader_variant, gl_program> capture_programs;
    std::optional<render_target> target;
    // glReadPixels' destination, kept between frames: a fresh one each frame is zero-filled
    // and, once the allocator has handed its pages back, page-faulted in again.
    std::vector<std::uint8_t> readback_rgba;
    gl_vertex_array vertex_layout;
    std::uint32_t max_samples = 1;

    // Uploaded meshes by geometry_key, each charged uploaded_bytes. An entry's buffers go when
    // it leaves the cache and no render under way holds it, always with the context current.
    protocol::byte_budget_lru<std::string, std::shared_ptr<const uploaded_mesh>> geometry;

    impl(gl_context c, std::uint64_t geometry_cache_bytes)
        : context(std::move(c)), geometry(geometry_cache_bytes) {
        context.make_current();
        GLint samples = 1;
        glGetIntegerv(GL_MAX_SAMPLES, &samples);
        max_samples = static_cast<std::uint32_t>(std::max(samples, 1));
        vertex_layout = create_vertex_array();
        const GLuint vao = vertex_layout.id();
        glVertexArrayAttribFormat(vao, 0, 3, GL_FLOAT, GL_FALSE, 0);
        glVertexArrayAttribFormat(vao, 1, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float));
        glVertexArrayAttribBinding(vao, 0, 0);
        glVertexArrayAttribBinding(vao, 1, 0);
        glEnableVertexArrayAttrib(vao, 0);
        glEnableVertexArrayAttrib(vao, 1);
        // Depth in [0, 1] with 1 at the near plane (projection_matrix is reversed-Z).
        glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
        glPixelStorei(GL_PACK_ALIGNMENT, 1);
        HALFWAY_GL_CHECK("renderer setup");
    }

    ~impl() {
        // GL objects go while the context is current, before the context itself.
        if (context.usable()) {
            context.make_current();
        }
        programs.clear();
        capture_programs.clear();
        geometry.clear();
        target.reset();
        vertex_layout.reset();
    }

    // The uploaded geometry of a mesh, from the cache or built, uploaded and cached now.
    // A stop (render_stopped) leaves the cache as it was: only a complete upload is cached.
    std::shared_ptr<const uploaded_mesh> geometry_for(const protocol::mesh& shape, bool& hit,
                                                      const stop_predicate& should_stop) {
        auto key = geometry.budget() > 0 ? geometry_key(shape) : std::nullopt;
        if (key) {
            if (const auto* cached = geometry.find(*key)) {
                hit = true;
                return *cached;
            }
        }
        hit = false;
        auto mesh = std::make_shared<const uploaded_mesh>(
            upload(build_mesh(shape, should_stop), should_stop));
        if (key) {
            geometry.insert(std::move(*key), mesh, uploaded_bytes(*mesh));
        }
        return mesh;
    }

    // After a GL error nothing uploaded since can be trusted.
    void forget_geometry() { geometry.clear(); }

    // The cached program of a variant, compiling it on first use.
    std::variant<GLuint, std::string> program_for(const shader_variant& variant, bool capture) {
        auto& cache = capture ? capture_programs : programs;
        if (const auto it = cache.find(variant); it != cache.end()) {
            return it->second.id();
        }
        const std::string vertex = vertex_source(variant);
        const std::string fragment = fragment_source(variant);
        static constexpr std::array<const char*, 1> captured{"v_colour"};
        auto built = capture ? build_program(program_sources{vertex, {}, {}, captured})
                             : build_program(vertex, fragment);
        if (auto* failure = std::get_if<program_error>(&built)) {
            return "the " + failure->stage + " shader failed: " + failure->log;
        }
        const GLuint id = std::get<gl_program>(built).id();
        cache.emplace(variant, std::move(std::get<gl_program>(built)));
        return id;
    }

    // Turns pending GL errors into a job failure; out-of-memory or a lost context also ends
    // this context's life.
    std::string gl_failure(const char* step) {
        const auto codes = drain_gl_error_codes();
        if (codes.empty()) {
            return {};
        }
        std::string names;
        for (GLenum code : codes) {
            names += (names.empty() ? "" : ", ") + gl_error_name(code);
            if (is_fatal_gl_error(code)) {
                context.mark_unusable(std::string(step) + ": " + gl_error_name(code));
            }
        }
        return std::string(step) + ": " + names;
    }

    render_result render(const protocol::scene& scene, const render_options& options);
    // render()'s work; throws render_stopped when options.should_stop says stop.
    void render_into(const protocol::scene& scene, const render_options& options,
                     render_result& result);
    // What one render draws, worked out before the first GL call that draws: the framebuffer's
    // shape (samples made up by supersampled columns past the context's MSAA), the matrices,
    // each object's uploaded geometry (shared: an entry the cache evicts while this render is
    // under way stays alive for it) and how it is drawn, and the lights in eye space.
    struct frame_plan {
        std::uint32_t supersample = 1;
        bool opaque = true;
        bool float_buffer = false;
        glm::dmat4 view{1.0};
        glm::dmat4 projection{1.0};
        std::vector<std::shared_ptr<const uploaded_mesh>> meshes;
        std::vector<object_draw> draws;
        render_target::shape key{};
        std::vector<eye_light> lights;
    };
    // The steps of render_into, in order.
    frame_plan plan_frame(const protocol::scene& scene, const render_options& options,
                          const stop_poll& stop, render_result& result);
    bool bind_target(const render_target::shape& key, render_result& result);
    void clear_target(const protocol::scene& scene, const render_target::shape& key);
    bool draw_objects(const protocol::scene& scene, const render_options& options,
                      const frame_plan& plan, const stop_poll& stop, render_result& result);
    static std::vector<std::size_t> draw_order(const protocol::scene& scene,
                                               const frame_plan& plan);
    // One mesh, in one call or, when the render can be stopped, in batches.
    static void draw_mesh(const uploaded_mesh& mesh, const render_options& options,
                          const stop_poll& stop, render_result& result);
    image read_back(const protocol::scene& scene, const render_options& options,
                    const frame_plan& plan);
    // What a render that stopped part-way may have left bound or enabled goes back to what
    // the next render expects.
    void reset_draw_state();
    std::variant<std::vector<glm::vec4>, std::string>
    capture(const protocol::scene& scene, std::size_t object_index, const render_options& options);
};

// A fence wait that cannot come back before the fenced work is done: rasterising a batch takes
// milliseconds, and a wait that gave up would leave the batch unbounded anyway.
constexpr GLuint64 fence_wait_ns = 60'000'000'000;

// A fence that goes when it goes out of scope, also when a stop unwinds the draw loop.
struct fence {
    GLsync sync = nullptr;
    fence() = default;
    fence(const fence&) = delete;
    fence& operator=(const fence&) = delete;
    fence(fence&& other) noexcept : sync(std::exchange(other.sync, nullptr)) {}
    fence& operator=(fence&& other) noexcept {
        if (this != &other) {
            reset();
            sync = std::exchange(other.sync, nullptr);
        }
        return *this;
    }
    ~fence() { reset(); }
    void reset() {
        if (sync != nullptr) {
            glDeleteSync(sync);
            sync = nullptr;
        }
    }
};

render_result scene_renderer::impl::render(const protocol::scene& scene,
                                           const render_options& options) {
    render_result result;
    if (!context.usable()) {
        result.error = "the GL context is unusable: " + context.unusable_reason();
        return result;
    }
    try {
        render_into(scene, options, result);
    } catch (const render_stopped&) {
        reset_draw_state();
        result.picture.reset();
        result.error.clear();
        result.stopped = true;
        // Whatever the stop cut short is still pending on the context; it ends on its own and
        // the next render's work queues behind it. A GL error it raised is no job's fault but
        // must not be blamed on the next one either.
        if (auto failure = gl_failure("stopping"); !failure.empty()) {
            forget_geometry();
        }
    }
    return result;
}

void scene_renderer::impl::reset_draw_state() {
    glDisable(GL_BLEND);
    glDepthMask(GL_TRUE);
    glDisable(GL_CULL_FACE);
    glDisable(GL_SCISSOR_TEST);
    glFrontFace(GL_CCW);
    glBindVertexArray(0);
    glUseProgram(0);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
}

void scene_renderer::impl::render_into(const protocol::scene& scene, const render_options& options,
                                       render_result& result) {
    const stop_poll stop(options.should_stop);
    stop.check();
    const auto start = clock_type::now();
    context.make_current();
    const frame_plan plan = plan_frame(scene, options, stop, result);
    if (!bind_target(plan.key, result)) {
        return;
    }
    clear_target(scene, plan.key);
    if (!scene.objects.empty() && !draw_objects(scene, options, plan, stop, result)) {
        return;
    }
    if (options.while_drawing) {
        glFlush();
        options.while_drawing();
    }
    glFinish();
    if (auto failure = gl_failure("drawing"); !failure.empty()) {
        forget_geometry();
        result.error = failure;
        return;
    }
    result.timings.render_ms = elapsed_ms(start);

    const auto readback_start = clock_type::now();
    image picture = read_back(scene, options, plan);
    if (auto failure = gl_failure("reading back"); !failure.empty()) {
        result.error = failure;
        return;
    }
    result.timings.readback_ms = elapsed_ms(readback_start);
    result.picture = std::move(picture);
}

scene_renderer::impl::frame_plan scene_renderer::impl::plan_frame(const protocol::scene& scene,
                                                                  const render_options& options,
                                                                  const stop_poll& stop,
                                                                  render_result& result) {
    frame_plan plan;
    // Samples beyond what the context's MSAA has (Mesa llvmpipe stops at 4) are made up by
    // rendering `supersample` columns per pixel and averaging them at read-back: 8 samples
    // there are 4 MSAA samples in each of 2 columns. Never fewer samples than asked.
    std::uint32_t gl_samples = scene.image.samples;
    while (gl_samples > max_samples) {
        gl_samples /= 2;
        plan.supersample *= 2;
    }
    plan.opaque = scene_is_opaque(scene);
    // Opaque 8-bit images are drawn into RGBA8, whose alpha they do not use: llvmpipe stores
    // GL_RGB8 with four bytes a pixel anyway (the same instructions draw both), and RGBA8 reads
    // back as a plain copy where RGB8 goes through a per-pixel format conversion, several times
    // the work of the copy and rgb_rows_top_down together.
    // Translucent ones are composited in premultiplied float so that dividing by alpha at
    // read-back loses nothing (and averaged columns are rounded once, at the end).
    plan.float_buffer = options.float_samples || !plan.opaque || plan.supersample > 1;
    const double aspect = double(scene.image.width) / double(scene.image.height);
    plan.view = look_at(scene.view.eye, scene.view.at, scene.view.up);
    plan.projection = projection_matrix(scene.view, aspect);

    plan.meshes.reserve(scene.objects.size());
    plan.draws.reserve(scene.objects.size());
    for (const protocol::object& object : scene.objects) {
        stop.check();
        bool hit = false;
        plan.meshes.push_back(geometry_for(object.shape, hit, options.should_stop));
        ++(hit ? result.geometry_hits : result.geometry_misses);
        object_draw draw;
        if (!options.full_pipeline) {
            draw = plan_object_draw(object, plan.meshes.back()->centre,
                                    plan.meshes.back()->half_extent, plan.view, scene.view,
                                    plan.projection);
            draw.cull_back_faces = draw.cull_back_faces && options.cull_back_faces;
            draw.front_faces_clockwise = draw.front_faces_clockwise && options.cull_back_faces;
        }
        plan.draws.push_back(draw);
    }
    const bool depth_test = options.full_pipeline || needs_depth_test(scene, plan.draws);
    plan.key = {scene.image.width * plan.supersample, scene.image.height, gl_samples,
                static_cast<GLenum>(plan.float_buffer ? GL_RGBA32F : GL_RGBA8), depth_test};
    plan.lights = eye_space_lights(scene, plan.view);
    return plan;
}

bool scene_renderer::impl::bind_target(const render_target::shape& key, render_result& result) {
    if (!target || target->key != key) {
        target.reset();
        target = make_target(key, result.error);
        if (!target) {
            result.error += gl_failure("framebuffer");
            return false;
        }
    }
    return true;
}

void scene_renderer::impl::clear_target(const protocol::scene& scene,
                                        const render_target::shape& key) {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, target->draw.id());
    glViewport(0, 0, static_cast<GLsizei>(key.width), static_cast<GLsizei>(key.height));
    const protocol::rgba& bg = scene.image.background;
    const std::array<float, 4> clear{static_cast<float>(bg.r * bg.a),
                                     static_cast<float>(bg.g * bg.a),
                                     static_cast<float>(bg.b * bg.a), static_cast<float>(bg.a)};
    glClearNamedFramebufferfv(target->draw.id(), GL_COLOR, 0, clear.data());
    if (key.depth) {
        const float far_depth = 0; // reversed Z
        glClearNamedFramebufferfv(target->draw.id(), GL_DEPTH, 0, &far_depth);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_GREATER);
    } else {
        glDisable(GL_DEPTH_TEST);
    }
}

bool scene_renderer::impl::draw_objects(const protocol::scene& scene, const render_options& options,
                                        const frame_plan& plan, const stop_poll& stop,
                                        render_result& result) {
    const auto program = program_for(variant_of(scene, plan.lights, options), false);
    if (const auto* failure = std::get_if<std::string>(&program)) {
        result.error = *failure;
        return false;
    }
    const GLuint id = std::get<GLuint>(program);
    glUseProgram(id);
    glBindVertexArray(vertex_layout.id());
    // The draws, and nothing else (the clears cover the whole image; the resolve and the
    // read-back are not scissored), are limited to the pixels the objects' boxes reach
    // (window_bounds).
    if (const auto reach =
            options.full_pipeline
                ? std::nullopt
                : window_bounds_of_objects(scene, plan.meshes, plan.view, plan.projection,
                                           plan.key.width, plan.key.height)) {
        glEnable(GL_SCISSOR_TEST);
        glScissor(reach->x, reach->y, reach->width, reach->height);
    }
    for (std::size_t i : draw_order(scene, plan)) {
        const uploaded_mesh& mesh = *plan.meshes[i];
        if (mesh.index_count == 0) {
            continue;
        }
        if (is_translucent(scene.objects[i])) {
            glEnable(GL_BLEND);
            glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA); // "over" on premultiplied colour
            glDepthMask(GL_FALSE);
        } else {
            glDisable(GL_BLEND);
            glDepthMask(GL_TRUE);
        }
        if (plan.draws[i].cull_back_faces) {
            glEnable(GL_CULL_FACE);
            glFrontFace(plan.draws[i].front_faces_clockwise ? GL_CW : GL_CCW);
        } else {
            glDisable(GL_CULL_FACE);
        }
        set_object_uniforms(id, scene, scene.objects[i], mesh, plan.view, plan.projection,
                            plan.lights);
        bind_mesh(vertex_layout.id(), mesh);
        draw_mesh(mesh, options, stop, result);
    }
    glDisable(GL_BLEND);
    glDepthMask(GL_TRUE);
    glDisable(GL_CULL_FACE);
    glFrontFace(GL_CCW);
    glDisable(GL_SCISSOR_TEST);
    glBindVertexArray(0);
    glUseProgram(0);
    return true;
}

std::vector<std::size_t> scene_renderer::impl::draw_order(const protocol::scene& scene,
                                                          const frame_plan& plan) {
    // Opaque objects first in scene order, then the translucent ones back to front by the
    // eye-space depth of their box centre (docs/protocol.md section 2).
    std::vector<std::size_t> order(scene.objects.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::vector<double> depth(scene.objects.size());
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        depth[i] = (plan.view * scene.objects[i].model * glm::dvec4(plan.meshes[i]->centre, 1)).z;
    }
    const auto translucent = [&](std::size_t i) {
        return is_translucent(scene.objects[i]);
    };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        if (translucent(a) != translucent(b)) {
            return !translucent(a);
        }
        return translucent(a) && depth[a] < depth[b]; // farther (more negative z) first
    });
    return order;
}

void scene_renderer::impl::draw_mesh(const uploaded_mesh& mesh, const render_options& options,
                                     const stop_poll& stop, render_result& result) {
    const auto batch_indices = static_cast<GLsizei>(
        std::min<std::uint64_t>(3 * std::uint64_t{options.draw_batch_triangles},
                                std::numeric_limits<GLsizei>::max() / 3 * 3));
    const bool batched =
        options.should_stop && batch_indices > 0 && mesh.index_count > batch_indices;
    if (!batched) {
        stop.check();
        glDrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
        ++result.draw_batches;
        return;
    }
    // Two batches in flight at most: batch k is binned while k - 1 rasterises, and k - 2 has
    // finished before k is drawn. A stop is heard before each batch.
    fence before_last;
    fence last;
    for (GLsizei first = 0; first < mesh.index_count; first += batch_indices) {
        if (before_last.sync != nullptr) {
            glClientWaitSync(before_last.sync, GL_SYNC_FLUSH_COMMANDS_BIT, fence_wait_ns);
        }
        // After the wait, which can take a batch's time: a stop that came meanwhile is heard
        // before more work is queued.
        stop.check();
        const GLsizei count = std::min(batch_indices, mesh.index_count - first);
        // The "pointer" is a byte offset into the bound index buffer.
        glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(static_cast<std::uintptr_t>(first) *
                                                     sizeof(std::uint32_t)));
        ++result.draw_batches;
        before_last = std::move(last);
        last.reset();
        last.sync = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
        glFlush(); // rasterise this batch while the next one is binned
    }
}

image scene_renderer::impl::read_back(const protocol::scene& scene, const render_options& options,
                                      const frame_plan& plan) {
    const render_target::shape& key = plan.key;
    const auto w = static_cast<GLsizei>(key.width);
    const auto h = static_cast<GLsizei>(key.height);
    if (target->resolved) {
        glBlitNamedFramebuffer(target->draw.id(), target->resolved.id(), 0, 0, w, h, 0, 0, w, h,
                               GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
    glBindFramebuffer(GL_READ_FRAMEBUFFER, target->read_framebuffer());
    image picture;
    picture.width = scene.image.width;
    picture.height = key.height;
    picture.channels = plan.opaque ? 3 : 4;
    const std::size_t row_pixels = key.width; // of the framebuffer: supersample x the image
    if (!plan.float_buffer) {
        readback_rgba.resize(row_pixels * key.height * 4);
        glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, readback_rgba.data());
        picture.samples_8bit.resize(row_pixels * key.height * 3);
        rgb_rows_top_down(readback_rgba.data(), row_pixels, key.height,
                          picture.samples_8bit.data());
    } else {
        std::vector<float> raw(row_pixels * key.height * 4);
        glReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, raw.data());
        resolve_float_samples(raw, scene.image.background, options.float_samples, plan.supersample,
                              picture);
    }
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    return picture;
}

std::variant<std::vector<glm::vec4>, std::string>
scene_renderer::impl::capture(const protocol::scene& scene, std::size_t object_index,
                              const render_options& options) {
    if (!context.usable()) {
        return "the GL context is unusable: " + context.unusable_reason();
    }
    if (object_index >= scene.objects.size()) {
        return std::string("no such object");
    }
    context.make_current();
    const glm::dmat4 view = look_at(scene.view.eye, scene.view.at, scene.view.up);
    const double aspect = double(scene.image.width) / double(scene.image.height);
    const glm::dmat4 projection = projection_matrix(scene.view, aspect);
    const std::vector<eye_light> lights = eye_space_lights(scene, view);
    shader_variant variant = variant_of(scene, lights, options);
    variant.shading = protocol::shading_mode::vertex;
    const auto program = program_for(variant, true);
    if (const auto* failure = std::get_if<std::string>(&program)) {
        return *failure;
    }
    const GLuint id = std::get<GLuint>(program);
    const protocol::object& object = scene.objects[object_index];
    const uploaded_mesh mesh = upload(build_mesh(object.shape));
    std::vector<glm::vec4> colours(static_cast<std::size_t>(mesh.vertex_count));
    if (mesh.vertex_count == 0) {
        return colours;
    }
    gl_buffer captured = create_buffer();
    glNamedBufferStorage(captured.id(), static_cast<GLsizeiptr>(colours.size() * sizeof(glm::vec4)),
                         nullptr, 0);
    // Even with the rasterizer discarding everything, a draw needs a complete framebuffer, and
    // a surfaceless context's default framebuffer is not one (GL_INVALID_FRAMEBUFFER_OPERATION
    // on Mesa 22.3.6): draw into whatever target the last render left, or a 1 x 1 one.
    if (!target) {
        std::string error;
        target = make_target({1, 1, 1, GL_RGB8, false}, error);
        if (!target) {
            return error;
        }
    }
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, target->draw.id());
    glUseProgram(id);
    set_object_uniforms(id, scene, object, mesh, view, projection, lights);
    glBindVertexArray(vertex_layout.id());
    bind_mesh(vertex_layout.id(), mesh);
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, captured.id());
    glEnable(GL_RASTERIZER_DISCARD);
    glBeginTransformFeedback(GL_POINTS);
    glDrawArrays(GL_POINTS, 0, mesh.vertex_count);
    glEndTransformFeedback();
    glDisable(GL_RASTERIZER_DISCARD);
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0);
    glBindVertexArray(0);
    glUseProgram(0);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    glGetNamedBufferSubData(captured.id(), 0,
                            static_cast<GLsizeiptr>(colours.size() * sizeof(glm::vec4)),
                            colours.data());
    if (auto failure = gl_failure("capturing vertex colours"); !failure.empty()) {
        return failure;
    }
    return colours;
}

scene_renderer::scene_renderer(gl_context context, std::uint64_t geometry_cache_bytes)
    : impl_(std::make_unique<impl>(std::move(context), geometry_cache_bytes)) {}
scene_renderer::~scene_renderer() = default;
scene_renderer::scene_renderer(scene_renderer&&) noexcept = default;
scene_renderer& scene_renderer::operator=(scene_renderer&&) noexcept = default;

render_result scene_renderer::render(const protocol::scene& scene, const render_options& options) {
    if (has_auto_tessellation(scene)) {
        protocol::scene resolved = scene;
        resolve_auto_tessellation(resolved);
        return impl_->render(resolved, options);
    }
    return impl_->render(scene, options);
}

std::variant<std::vector<glm::vec4>, std::string>
scene_renderer::capture_vertex_colours(const protocol::scene& scene, std::size_t object_index,
                                       const render_options& options) {
    if (has_auto_tessellation(scene)) {
        protocol::scene resolved = scene;
        resolve_auto_tessellation(resolved);
        return impl_->capture(resolved, object_index, options);
    }
    return impl_->capture(scene, object_index, options);
}

const backend_info& scene_renderer::info() const {
    return impl_->context.info();
}
bool scene_renderer::usable() const {
    return impl_->context.usable();
}
std::uint32_t scene_renderer::max_samples() const {
    return impl_->max_samples;
}
std::size_t scene_renderer::cached_program_count() const {
    return impl_->programs.size();
}

std::uint64_t scene_renderer::geometry_cache_bytes() const {
    return impl_->geometry.bytes();
}

} // namespace halfway::renderer
