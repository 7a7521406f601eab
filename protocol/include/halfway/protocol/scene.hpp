#pragma once

// The scene of docs/protocol.md section 2 as plain values: no GL, no I/O. A `scene` returned by
// parse_scene() is complete and valid: defaults are filled in, material names are resolved
// into each object, transforms are composed into one matrix, and every semantic rule and
// limit has been checked. Later layers never re-validate it.

#include <glm/glm.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace halfway::protocol {

using rgba = glm::dvec4; // colours: RGBA, an RGB array in JSON means alpha 1

struct image_options {
    std::uint32_t width = 512;
    std::uint32_t height = 512;
    rgba background{0, 0, 0, 1}; // each component in [0, 1]
    std::uint32_t samples = 1;   // 1, 2, 4 or 8
};

enum class projection_kind { perspective, orthographic };

struct camera {
    glm::dvec3 eye{0, 0, 3};
    glm::dvec3 at{0, 0, 0};
    glm::dvec3 up{0, 1, 0};
    projection_kind projection = projection_kind::perspective;
    double fovy = 45; // degrees, perspective only
    double near_plane = 0.1;
    double far_plane = 100;
    // Orthographic only, eye space; parse_scene fills the defaults -aspect, aspect, -1, 1.
    double left = -1, right = 1, bottom = -1, top = 1;
};

enum class shading_mode { vertex, fragment };
enum class lighting_model { blinn_phong, phong };
enum class light_frame { world, eye };

struct spotlight {
    glm::dvec3 direction{0, 0, -1}; // non-zero, in the light's frame
    double cutoff = 180;            // degrees, [0, 90]; 180 never reaches a parsed scene
    double exponent = 0;
};

struct light {
    glm::dvec4 position{0, 0, 1, 0}; // homogeneous; w == 0: directional from (x, y, z)
    light_frame frame = light_frame::world;
    rgba ambient{0, 0, 0, 1};
    rgba diffuse{1, 1, 1, 1};
    rgba specular{1, 1, 1, 1};
    glm::dvec3 attenuation{1, 0, 0}; // constant, linear, quadratic; [1, 0, 0] when directional
    // Absent when the light has none, and also when the request said cutoff 180 (no cone),
    // so the renderer never evaluates a spot term that cannot change the image.
    std::optional<spotlight> spot;

    bool is_directional() const { return position.w == 0; }
};

struct material {
    rgba ambient{0.2, 0.2, 0.2, 1};
    rgba diffuse{0.8, 0.8, 0.8, 1}; // diffuse.a is the surface alpha, in [0, 1]
    rgba specular{0, 0, 0, 1};
    rgba emission{0, 0, 0, 1};
    double shininess = 0;

    friend bool operator==(const material&, const material&) = default;
};

// Primitives: parameters and their defaults are documented in docs/scene.md.

// "slices" / "stacks": "auto" on a sphere or a torus. The count is the renderer's to choose
// (renderer/prediction/auto_tessellation.hpp): the cheapest its error predictor expects to keep the
// object's worst shading error within `max_error` 8-bit levels for the scene, and never more
// than most_auto_may_choose() (mesh_size.hpp) allows, the worst case every limit was checked
// against. That worst case depends on the max_tessellation the scene was parsed under, so the
// parser keeps it here: the renderer has no limits of its own. The parser gives both counts
// of one primitive the same value.
struct automatic_tessellation {
    double max_error = 1;                        // > 0 and <= 255
    std::uint64_t max_tessellation = 1ull << 20; // limits::max_tessellation at parse time

    friend bool operator==(const automatic_tessellation&, const automatic_tessellation&) = default;
};

// A sphere's or a torus's slices or stacks: either a fixed count or "auto". There is no
// conversion to a number: code that needs one asks fixed(), which an "auto" never answers.
class tessellation_count {
public:
    constexpr tessellation_count(std::uint32_t count) noexcept : value_(count) {}
    constexpr tessellation_count(automatic_tessellation automatic) noexcept : value_(automatic) {}

    constexpr bool is_automatic() const noexcept {
        return std::holds_alternative<automatic_tessellation>(value_);
    }
    // The count when fixed; nullopt for "auto".
    constexpr std::optional<std::uint32_t> fixed() const noexcept {
        if (const auto* count = std::get_if<std::uint32_t>(&value_)) {
            return *count;
        }
        return std::nullopt;
    }
    // The error budget when "auto"; nullptr for a fixed count.
    constexpr const automatic_tessellation* automatic() const noexcept {
        return std::get_if<automatic_tessellation>(&value_);
    }

    // Written out rather than defaulted: g++ 12 under -fsanitize=address reads the inactive
    // alternative of the defaulted variant comparison as maybe-uninitialized.
    friend constexpr bool operator==(const tessellation_count& a,
                                     const tessellation_count& b) noexcept {
        if (a.is_automatic() != b.is_automatic()) {
            return false;
        }
        return a.is_automatic() ? *a.automatic() == *b.automatic() : a.fixed() == b.fixed();
    }

private:
    std::variant<std::uint32_t, automatic_tessellation> value_;
};

struct sphere {
    static constexpr std::uint32_t min_slices = 3;
    static constexpr std::uint32_t min_stacks = 2;

    double radius = 1;
    tessellation_count slices = 32u; // >= 3, around the y axis
    tessellation_count stacks = 16u; // >= 2, pole to pole
};

struct box {
    glm::dvec3 size{1, 1, 1}; // full extents, centred on the origin
};

struct plane {
    glm::dvec2 size{2, 2};         // extents along x and z, centred, facing +y
    std::uint32_t divisions_x = 1; // >= 1
    std::uint32_t divisions_z = 1; // >= 1
};

struct cylinder {
    double radius = 0.5;
    double height = 1;         // along y, centred on the origin
    std::uint32_t slices = 32; // >= 3
    std::uint32_t stacks = 1;  // >= 1
    bool caps = true;
};

struct cone {
    double radius = 0.5; // of the base, at y = -height / 2; the apex is at y = +height / 2
    double height = 1;
    std::uint32_t slices = 32; // >= 3
    std::uint32_t stacks = 1;  // >= 1
    bool cap = true;
};

struct torus {
    static constexpr std::uint32_t min_slices = 3;
    static constexpr std::uint32_t min_stacks = 3;

    double major_radius = 0.75;      // centre of the tube from the y axis
    double minor_radius = 0.25;      // radius of the tube
    tessellation_count slices = 48u; // >= 3, around the y axis
    tessellation_count stacks = 24u; // >= 3, around the tube
};

// The "auto" of a sphere or a torus: that of its slices when "auto", else that of its stacks;
// nullptr when both are fixed.
template <typename Primitive>
constexpr const automatic_tessellation* automatic_of(const Primitive& shape) noexcept {
    return shape.slices.is_automatic() ? shape.slices.automatic() : shape.stacks.automatic();
}

// Newell's teapot (renderer/geometry/teapot_patches.hpp): its 32 bicubic patches, each cut into
// subdivisions x subdivisions cells (docs/geometry.md has the counts), scaled to `size` high and
// centred on its bounding box, the lid up (+y) and the spout towards +x.
struct teapot {
    static constexpr std::uint32_t min_subdivisions = 1;

    double size = 1;                      // height
    tessellation_count subdivisions = 8u; // >= 1, or "auto"
};

// The "auto" of a teapot: that of its subdivisions; nullptr when fixed.
constexpr const automatic_tessellation* automatic_of(const teapot& shape) noexcept {
    return shape.subdivisions.automatic();
}

enum class normals_mode { smooth, flat };

// An explicit mesh, already checked: positions.size() is a multiple of 3, every index is in
// range, every face has at least 3 and at most max_face_vertices indices, and normals (when
// given) has one finite non-zero normal per position.
struct explicit_mesh {
    std::vector<double> positions;         // x0, y0, z0, x1, ...
    std::vector<std::uint32_t> indices;    // the faces' vertex indices, concatenated
    std::vector<std::uint32_t> face_sizes; // vertices per face; a "triangles" list gives all 3s
    std::optional<std::vector<double>> normals;
    normals_mode mode = normals_mode::smooth;
    // mesh_digest(*this) when known, else empty. parse_scene fills it when it is given a
    // mesh_cache (mesh_cache.hpp); content_hash and the renderer's geometry cache then use it
    // instead of hashing megabytes of vertices again.
    std::string digest{};

    std::size_t vertex_count() const { return positions.size() / 3; }
};

using mesh = std::variant<sphere, box, plane, cylinder, cone, torus, teapot, explicit_mesh>;

struct object {
    mesh shape;
    material surface;      // resolved: a named material is copied in
    glm::dmat4 model{1.0}; // the composed transform steps, or the given matrix
};

enum class compression_preset { fast, balanced, small };

// output.quality's range: libjpeg's and libwebp's scale, without their useless 0.
constexpr std::uint32_t min_output_quality = 1;
constexpr std::uint32_t max_output_quality = 100;

struct output_options {
    compression_preset compression = compression_preset::fast;
    // 1..100 for the lossy formats (JPEG, WebP); absent: the format's measured default
    // (renderer::effective_quality). Lossless formats ignore it, and so does the content hash:
    // the ETag carries the quality a lossy format used.
    std::optional<std::uint32_t> quality;
};

struct scene {
    image_options image;
    camera view;
    shading_mode shading = shading_mode::vertex;
    lighting_model model = lighting_model::blinn_phong;
    rgba ambient{0, 0, 0, 1};
    std::vector<light> lights;
    std::vector<object> objects;
    output_options output;
};

} // namespace halfway::protocol
