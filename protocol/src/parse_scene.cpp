#include "enum_names.hpp"
#include "json_path.hpp"
#include "mesh_spans.hpp"
#include "sax_dom_builder.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/mesh_cache.hpp>
#include <halfway/protocol/mesh_size.hpp>
#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/nearest_name.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/protocol/transform.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <span>
#include <utility>

namespace halfway::protocol {

namespace {

using json = nlohmann::json;

std::string type_name(const json& value) {
    switch (value.type()) {
    case json::value_t::object:
        return "an object";
    case json::value_t::array:
        return "an array";
    case json::value_t::string:
        return "a string";
    case json::value_t::boolean:
        return "a boolean";
    case json::value_t::null:
        return "null";
    default:
        return "a number";
    }
}

std::string number_text(double value) {
    json j = value;
    return j.dump();
}

// Walks the JSON document once, building the scene and collecting faults. Each read_* function
// reads the value at the current path (the caller scopes into the key first), reports what is
// wrong there, and returns nullopt or leaves the default when the value is unusable. Rules that
// relate several fields run only when those fields read cleanly, so one mistake is reported
// once, not again by every rule that depends on it.
// Meshes a cache already holds, by object index: their text was replaced by {} in the text
// that is parsed, and the reader takes them as they are.
using known_meshes = std::map<std::size_t, std::shared_ptr<const explicit_mesh>>;

class scene_reader {
public:
    scene_reader(const limits& bounds, std::vector<fault>& faults, const known_meshes* known,
                 mesh_resolver* references)
        : bounds_(bounds), faults_(faults), known_(known), references_(references) {}

    scene read(const json& root);
    // A POST /v1/meshes body: one explicit mesh.
    std::optional<explicit_mesh> read_upload(const json& root);

private:
    // ---- paths and faults ------------------------------------------------------------------
    class scoped_segment {
    public:
        explicit scoped_segment(json_path& path) : path_(path) {}
        scoped_segment(const scoped_segment&) = delete;
        scoped_segment& operator=(const scoped_segment&) = delete;
        ~scoped_segment() { path_.pop(); }

    private:
        json_path& path_;
    };

    [[nodiscard]] scoped_segment at(std::string_view key) {
        path_.push(key);
        return scoped_segment(path_);
    }
    [[nodiscard]] scoped_segment at(std::size_t index) {
        path_.push(index);
        return scoped_segment(path_);
    }

    bool full() const { return faults_.size() >= max_reported_faults; }
    std::size_t mark() const { return faults_.size(); }
    bool clean_since(std::size_t mark) const { return faults_.size() == mark; }

    void report(error_code code, const std::string& message) {
        if (!full()) {
            faults_.push_back(fault{code, path_.pointer(), path_.dotted() + ": " + message});
        }
    }
    void report_at(std::string_view key, error_code code, const std::string& message) {
        auto scope = at(key);
        report(code, message);
    }
    void report_at(std::size_t index, error_code code, const std::string& message) {
        auto scope = at(index);
        report(code, message);
    }
    std::string limit_text(std::string_view name, auto value) const {
        json j = value;
        return "the limit " + std::string(name) + " is " + j.dump();
    }

    // ---- JSON shapes -----------------------------------------------------------------------
    bool expect_object(const json& value) {
        if (value.is_object()) {
            return true;
        }
        report(error_code::wrong_type, "expected an object, got " + type_name(value));
        return false;
    }
    bool expect_array(const json& value) {
        if (value.is_array()) {
            return true;
        }
        report(error_code::wrong_type, "expected an array, got " + type_name(value));
        return false;
    }
    // "; did you mean \"lights\"?" for an unknown key near enough to a known one
    // (nearest_name.hpp says how near), else nothing.
    static std::string did_you_mean(std::string_view unknown,
                                    std::span<const std::string_view> known) {
        const auto nearest = nearest_name(unknown, known);
        return nearest ? "; did you mean \"" + std::string(*nearest) + "\"?" : std::string();
    }
    // Reports every key of `object` that is not in `known`; true when there was none.
    template <typename Keys>
    bool only_known_keys(const json& object, const Keys& known) {
        bool clean = true;
        for (const auto& [key, value] : object.items()) {
            if (std::find(known.begin(), known.end(), key) == known.end()) {
                report_at(key, error_code::unknown_field,
                          "unknown field \"" + key + "\"" +
                              did_you_mean(key, std::span(known.begin(), known.size())));
                clean = false;
            }
        }
        return clean;
    }
    bool only_known_keys(const json& object, std::initializer_list<std::string_view> known) {
        return only_known_keys<std::initializer_list<std::string_view>>(object, known);
    }
    static const json* field(const json& object, std::string_view key) {
        const auto it = object.find(key);
        return it == object.end() ? nullptr : &*it;
    }

    // ---- scalars ---------------------------------------------------------------------------
    std::optional<double> number(const json& value) {
        if (!value.is_number()) {
            report(error_code::wrong_type, "expected a number, got " + type_name(value));
            return std::nullopt;
        }
        return value.get<double>();
    }

    // A number rule: a predicate and the sentence that says what it wants.
    struct rule {
        bool (*holds)(double);
        std::string_view wanted;
    };
    static constexpr rule any{[](double) { return true; }, ""};
    static constexpr rule positive{[](double v) { return v > 0; }, "must be > 0"};
    static constexpr rule non_negative{[](double v) { return v >= 0; }, "must be >= 0"};
    static constexpr rule unit_interval{[](double v) { return v >= 0 && v <= 1; },
                                        "must be in [0, 1]"};

    std::optional<double> number(const json& value, rule wanted) {
        const auto v = number(value);
        if (v && !wanted.holds(*v)) {
            report(error_code::invalid_value,
                   std::string(wanted.wanted) + ", got " + number_text(*v));
            return std::nullopt;
        }
        return v;
    }

    // A JSON number with no fractional part (512, 512.0, 5.12e2). Values past 2^64 saturate:
    // they exceed every limit, so the caller's range check rejects them; nothing wraps.
    std::optional<std::uint64_t> whole(const json& value,
                                       error_code negative_code = error_code::invalid_value) {
        if (value.is_number_unsigned()) {
            return value.get<std::uint64_t>();
        }
        if (value.is_number_integer()) { // nlohmann stores only negative integers as signed
            report(negative_code, "must not be negative, got " + value.dump());
            return std::nullopt;
        }
        if (value.is_number_float()) {
            const double v = value.get<double>();
            if (std::trunc(v) != v) {
                report(error_code::wrong_type, "expected an integer, got " + number_text(v));
                return std::nullopt;
            }
            if (v < 0) {
                report(negative_code, "must not be negative, got " + number_text(v));
                return std::nullopt;
            }
            if (v >= 18446744073709551616.0) {
                return std::numeric_limits<std::uint64_t>::max();
            }
            return static_cast<std::uint64_t>(v);
        }
        report(error_code::wrong_type, "expected an integer, got " + type_name(value));
        return std::nullopt;
    }

    // An integer count: at least `minimum` (else invalid_value), at most `limit` (else
    // too_large naming the limit). Fields without a limit of their own use the uint32 range.
    std::optional<std::uint32_t> count(const json& value, std::uint64_t minimum,
                                       std::uint64_t limit, std::string_view limit_name) {
        const auto v = whole(value);
        if (!v) {
            return std::nullopt;
        }
        if (*v < minimum) {
            report(error_code::invalid_value,
                   "must be >= " + std::to_string(minimum) + ", got " + std::to_string(*v));
            return std::nullopt;
        }
        if (*v > limit) {
            report(error_code::too_large,
                   "is " + std::to_string(*v) + ", past " + limit_text(limit_name, limit));
            return std::nullopt;
        }
        return static_cast<std::uint32_t>(*v);
    }
    std::optional<std::uint32_t> count(const json& value, std::uint64_t minimum) {
        return count(value, minimum, std::numeric_limits<std::uint32_t>::max(), "uint32");
    }

    std::optional<bool> boolean(const json& value) {
        if (!value.is_boolean()) {
            report(error_code::wrong_type, "expected true or false, got " + type_name(value));
            return std::nullopt;
        }
        return value.get<bool>();
    }

    template <typename Enum, std::size_t N>
    std::optional<Enum> one_of(const json& value, const std::array<enum_name<Enum>, N>& choices) {
        if (!value.is_string()) {
            report(error_code::wrong_type, "expected a string, got " + type_name(value));
            return std::nullopt;
        }
        const auto& text = value.get_ref<const std::string&>();
        std::string wanted;
        for (const auto& choice : choices) {
            if (choice.name == text) {
                return choice.value;
            }
            wanted += (wanted.empty() ? "\"" : ", \"") + std::string(choice.name) + "\"";
        }
        report(error_code::invalid_value, "must be one of " + wanted + ", got \"" + text + "\"");
        return std::nullopt;
    }

    // ---- arrays of numbers -----------------------------------------------------------------
    // Exactly `size` numbers (or `size` or `size - 1` with `optional_last`), each checked
    // against `element_rule` at its own pointer.
    template <std::size_t N>
    std::optional<std::array<double, N>> numbers(const json& value, rule element_rule = any,
                                                 bool optional_last = false) {
        if (!expect_array(value)) {
            return std::nullopt;
        }
        if (value.size() != N && !(optional_last && value.size() == N - 1)) {
            report(error_code::invalid_value,
                   optional_last
                       ? "expected " + std::to_string(N - 1) + " or " + std::to_string(N) +
                             " numbers, got " + std::to_string(value.size())
                       : "expected " + std::to_string(N) + " numbers, got " +
                             std::to_string(value.size()));
            return std::nullopt;
        }
        std::array<double, N> out{};
        out[N - 1] = 1; // the default of an omitted last element (colour alpha)
        bool clean = true;
        for (std::size_t i = 0; i < value.size(); ++i) {
            auto scope = at(i);
            const auto v = number(value[i], element_rule);
            clean = clean && v.has_value();
            if (v) {
                out[i] = *v;
            }
        }
        return clean ? std::optional(out) : std::nullopt;
    }

    std::optional<glm::dvec3> vector3(const json& value, rule element_rule = any) {
        const auto v = numbers<3>(value, element_rule);
        return v ? std::optional(glm::dvec3((*v)[0], (*v)[1], (*v)[2])) : std::nullopt;
    }

    std::optional<glm::dvec3> direction(const json& value) {
        const auto v = vector3(value);
        if (v && !unit_direction(*v)) {
            report(error_code::invalid_value, "must be a non-zero direction");
            return std::nullopt;
        }
        return v;
    }

    std::optional<rgba> colour(const json& value, rule element_rule = any) {
        const auto v = numbers<4>(value, element_rule, /*optional_last=*/true);
        return v ? std::optional(rgba((*v)[0], (*v)[1], (*v)[2], (*v)[3])) : std::nullopt;
    }

    // The lighting equation reads alpha from a material's diffuse term only; the alphas of
    // every other term are set to 1 so that they cannot split the content hash.
    static rgba opaque(rgba c) { return {c.r, c.g, c.b, 1.0}; }

    // Reads `object[key]` with `reader` into `target` when present.
    template <typename T, typename Reader>
    void optional_field(const json& object, std::string_view key, T& target, Reader reader) {
        if (const json* value = field(object, key)) {
            auto scope = at(key);
            if (auto v = reader(*value)) {
                target = std::move(*v);
            }
        }
    }
    // The same for a required key: missing_field at the pointer the key would have.
    template <typename T, typename Reader>
    bool required_field(const json& object, std::string_view key, T& target, Reader reader) {
        if (!field(object, key)) {
            report_at(key, error_code::missing_field, "required");
            return false;
        }
        optional_field(object, key, target, reader);
        return true;
    }

    // ---- the scene -------------------------------------------------------------------------
    image_options read_image(const json& value);
    camera read_camera(const json& value, const image_options& image);
    void check_camera_basis(const camera& view);
    std::vector<light> read_lights(const json& value);
    std::optional<light> read_light(const json& value);
    std::optional<spotlight> read_spot(const json& value);
    std::map<std::string, material, std::less<>> read_materials(const json& value);
    std::optional<material> read_material(const json& value);
    std::vector<object> read_objects(const json& value,
                                     const std::map<std::string, material, std::less<>>& named);
    std::optional<object> read_object(const json& value,
                                      const std::map<std::string, material, std::less<>>& named,
                                      std::size_t index);
    std::optional<mesh> read_mesh(const json& value);
    std::optional<mesh> read_primitive(std::string_view kind, const json& value);
    // A plane's "divisions": [x, z], each a whole number >= 1.
    void read_plane_divisions(const json& divisions, plane& p);
    std::optional<mesh> read_explicit_mesh(const json& value);
    // The parts of an explicit mesh, each under its own key's pointer; false where the mesh
    // cannot be read on (the fault reported).
    bool read_mesh_positions(const json& positions, explicit_mesh& result);
    bool read_mesh_faces(const json& faces, explicit_mesh& result);
    bool read_mesh_triangles(const json& triangles, explicit_mesh& result);
    bool read_mesh_normals(const json& normals, std::size_t position_numbers,
                           explicit_mesh& result);
    std::optional<mesh> read_reference(const json& value);
    std::optional<std::uint32_t> read_index(const json& value, std::size_t vertex_count);
    std::optional<glm::dmat4> read_transform(const json& value);
    std::optional<transform_step> read_step(const json& value);
    std::optional<glm::dmat4> read_matrix(const json& value);
    output_options read_output(const json& value);
    void check_totals(const std::vector<object>& objects, std::string_view drawer = "the objects");

    // slices or stacks of a sphere or a torus: an integer >= minimum, or "auto" (its budget
    // filled in by read_auto_tessellation).
    void read_tessellation_count(const json& object, std::string_view key,
                                 tessellation_count& target, std::uint64_t minimum) {
        const json* value = field(object, key);
        if (value == nullptr) {
            return;
        }
        auto scope = at(key);
        if (value->is_string()) {
            if (value->get_ref<const std::string&>() == "auto") {
                target = automatic_tessellation{};
            } else {
                report(error_code::wrong_type,
                       "expected an integer or \"auto\", got " + type_name(*value));
            }
            return;
        }
        if (const auto c = count(*value, minimum)) {
            target = *c;
        }
    }

    // max_error beside "auto" slices or stacks (a teapot's subdivisions: the same count twice),
    // given to each "auto" count with the max_tessellation in force, which bounds what auto may
    // choose (most_auto_may_choose).
    void read_auto_tessellation(const json& object, tessellation_count& slices,
                                tessellation_count& stacks,
                                std::string_view counts = "slices or stacks") {
        automatic_tessellation automatic;
        automatic.max_tessellation = bounds_.max_tessellation;
        optional_field(object, "max_error", automatic.max_error, [&](const json& v) {
            return number(v, rule{[](double x) { return x > 0 && x <= 255; },
                                  "must be > 0 and <= 255 (8-bit levels)"});
        });
        if (field(object, "max_error") != nullptr && !slices.is_automatic() &&
            !stacks.is_automatic()) {
            report_at("max_error", error_code::invalid_value,
                      "max_error applies only when " + std::string(counts) + " is \"auto\"");
        }
        for (tessellation_count* each : {&slices, &stacks}) {
            if (each->is_automatic()) {
                *each = automatic;
            }
        }
    }

    template <typename Primitive>
    std::optional<mesh> checked_tessellation(Primitive p) {
        mesh shape = p;
        const auto t = tessellation(shape);
        if (!t || *t > bounds_.max_tessellation) {
            const char* product =
                std::is_same_v<Primitive, teapot> ? "32 x subdivisions^2" : "slices x stacks";
            report(error_code::too_large,
                   product + (" is " + (t ? std::to_string(*t) : std::string("past 2^64"))) +
                       ", past " + limit_text("max_tessellation", bounds_.max_tessellation));
            return std::nullopt;
        }
        return shape;
    }

    const limits& bounds_;
    std::vector<fault>& faults_;
    const known_meshes* known_;
    mesh_resolver* references_;
    json_path path_;
};

scene scene_reader::read(const json& root) {
    scene result;
    if (!expect_object(root)) {
        return result;
    }
    only_known_keys(root, {"image", "camera", "shading", "model", "ambient", "lights", "materials",
                           "objects", "output"});
    if (const json* v = field(root, "image")) {
        auto scope = at("image");
        result.image = read_image(*v);
    }
    // The camera's orthographic defaults follow the image's aspect ratio.
    {
        const json* v = field(root, "camera");
        auto scope = at("camera");
        result.view = read_camera(v ? *v : json::object(), result.image);
    }
    optional_field(root, "shading", result.shading,
                   [&](const json& v) { return one_of(v, shading_names); });
    optional_field(root, "model", result.model,
                   [&](const json& v) { return one_of(v, model_names); });
    optional_field(root, "ambient", result.ambient, [&](const json& v) {
        const auto c = colour(v);
        return c ? std::optional(opaque(*c)) : std::nullopt;
    });
    if (const json* v = field(root, "lights")) {
        auto scope = at("lights");
        result.lights = read_lights(*v);
    }
    std::map<std::string, material, std::less<>> named;
    if (const json* v = field(root, "materials")) {
        auto scope = at("materials");
        named = read_materials(*v);
    }
    if (const json* v = field(root, "objects")) {
        auto scope = at("objects");
        result.objects = read_objects(*v, named);
    } else {
        report_at("objects", error_code::missing_field,
                  "required: the list of objects to draw (it may be empty)");
    }
    if (const json* v = field(root, "output")) {
        auto scope = at("output");
        result.output = read_output(*v);
    }
    return result;
}

image_options scene_reader::read_image(const json& value) {
    image_options image;
    if (!expect_object(value)) {
        return image;
    }
    const std::size_t start = mark();
    only_known_keys(value, {"width", "height", "background", "samples"});
    optional_field(value, "width", image.width,
                   [&](const json& v) { return count(v, 1, bounds_.max_width, "max_width"); });
    optional_field(value, "height", image.height,
                   [&](const json& v) { return count(v, 1, bounds_.max_height, "max_height"); });
    optional_field(value, "background", image.background,
                   [&](const json& v) { return colour(v, unit_interval); });
    optional_field(
        value, "samples", image.samples, [&](const json& v) -> std::optional<std::uint32_t> {
            const auto s = whole(v);
            if (!s) {
                return std::nullopt;
            }
            if (*s != 1 && *s != 2 && *s != 4 && *s != 8) {
                report(error_code::invalid_value,
                       "must be 1, 2, 4 or 8, got " + std::to_string(*s));
                return std::nullopt;
            }
            if (*s > bounds_.max_samples) {
                report(error_code::too_large, "is " + std::to_string(*s) + ", past " +
                                                  limit_text("max_samples", bounds_.max_samples));
                return std::nullopt;
            }
            return static_cast<std::uint32_t>(*s);
        });
    if (clean_since(start)) {
        // Both factors are below 2^32 and samples <= 8, so these products cannot overflow.
        const std::uint64_t pixels = std::uint64_t{image.width} * image.height;
        if (pixels > bounds_.max_pixels) {
            report(error_code::too_large, "width x height is " + std::to_string(pixels) +
                                              ", past " +
                                              limit_text("max_pixels", bounds_.max_pixels));
        } else if (pixels * image.samples > bounds_.max_pixel_samples) {
            report(error_code::too_large,
                   "width x height x samples is " + std::to_string(pixels * image.samples) +
                       ", past " + limit_text("max_pixel_samples", bounds_.max_pixel_samples));
        }
    }
    return image;
}

camera scene_reader::read_camera(const json& value, const image_options& image) {
    camera view;
    const double aspect = double(image.width) / double(image.height);
    view.left = -aspect;
    view.right = aspect;
    if (!expect_object(value)) {
        return view;
    }
    const std::size_t start = mark();
    only_known_keys(value, {"eye", "at", "up", "projection", "fovy", "near", "far", "left", "right",
                            "bottom", "top"});
    optional_field(value, "eye", view.eye, [&](const json& v) { return vector3(v); });
    optional_field(value, "at", view.at, [&](const json& v) { return vector3(v); });
    optional_field(value, "up", view.up, [&](const json& v) { return vector3(v); });
    optional_field(value, "projection", view.projection,
                   [&](const json& v) { return one_of(v, projection_names); });
    const bool orthographic = view.projection == projection_kind::orthographic;
    // A field of the other projection would be silently ignored; a typo must never be.
    if (orthographic && field(value, "fovy")) {
        report_at("fovy", error_code::invalid_value,
                  "applies to perspective projection only; this camera is orthographic");
    } else {
        optional_field(value, "fovy", view.fovy, [&](const json& v) {
            return number(v, {[](double f) { return f > 0 && f < 180; }, "must be in (0, 180)"});
        });
    }
    for (std::string_view side : {"left", "right", "bottom", "top"}) {
        if (!field(value, side)) {
            continue;
        }
        if (!orthographic) {
            report_at(side, error_code::invalid_value,
                      "applies to orthographic projection only; this camera is perspective");
            continue;
        }
        double& target = side == "left"     ? view.left
                         : side == "right"  ? view.right
                         : side == "bottom" ? view.bottom
                                            : view.top;
        optional_field(value, side, target, [&](const json& v) { return number(v); });
    }
    optional_field(value, "near", view.near_plane,
                   [&](const json& v) { return number(v, positive); });
    optional_field(value, "far", view.far_plane, [&](const json& v) { return number(v); });
    if (!clean_since(start)) {
        return view;
    }
    if (!(view.far_plane > view.near_plane)) {
        report_at("far", error_code::invalid_value,
                  "must be greater than near (" + number_text(view.near_plane) + "), got " +
                      number_text(view.far_plane));
    }
    if (orthographic && !(view.left < view.right)) {
        report_at("right", error_code::invalid_value,
                  "must be greater than left (" + number_text(view.left) + ")");
    }
    if (orthographic && !(view.bottom < view.top)) {
        report_at("top", error_code::invalid_value,
                  "must be greater than bottom (" + number_text(view.bottom) + ")");
    }
    check_camera_basis(view);
    return view;
}

void scene_reader::check_camera_basis(const camera& view) {
    const glm::dvec3 forward = view.at - view.eye;
    if (!std::isfinite(forward.x) || !std::isfinite(forward.y) || !std::isfinite(forward.z)) {
        report(error_code::degenerate_camera, "at - eye overflows a double");
        return;
    }
    const double scale = std::max(glm::length(view.eye), glm::length(view.at));
    const auto f = unit_direction(forward);
    // A separation below 1e-12 of the coordinates' size is rounding, not a direction.
    if (!f || std::max({std::abs(forward.x), std::abs(forward.y), std::abs(forward.z)}) <=
                  1e-12 * scale) {
        report(error_code::degenerate_camera, "eye and at are the same point");
        return;
    }
    const auto u = unit_direction(view.up);
    if (!u) {
        report(error_code::degenerate_camera, "up is the zero vector");
        return;
    }
    // |f x u| is the sine of the angle between them; LookAt needs it well away from 0.
    if (glm::length(glm::cross(*f, *u)) < 1e-9) {
        report(error_code::degenerate_camera, "up is parallel to the view direction at - eye");
    }
}

std::vector<light> scene_reader::read_lights(const json& value) {
    std::vector<light> lights;
    if (!expect_array(value)) {
        return lights;
    }
    if (value.size() > bounds_.max_lights) {
        report(error_code::too_large, std::to_string(value.size()) + " lights, past " +
                                          limit_text("max_lights", bounds_.max_lights));
        return lights;
    }
    for (std::size_t i = 0; i < value.size() && !full(); ++i) {
        auto scope = at(i);
        if (auto l = read_light(value[i])) {
            lights.push_back(*l);
        }
    }
    return lights;
}

std::optional<light> scene_reader::read_light(const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    light result;
    only_known_keys(value,
                    {"position", "frame", "ambient", "diffuse", "specular", "attenuation", "spot"});
    required_field(
        value, "position", result.position, [&](const json& v) -> std::optional<glm::dvec4> {
            const auto p = numbers<4>(v);
            if (!p) {
                return std::nullopt;
            }
            const glm::dvec4 position((*p)[0], (*p)[1], (*p)[2], (*p)[3]);
            const glm::dvec3 xyz(position);
            if (position.w == 0 && !unit_direction(xyz)) {
                report(error_code::invalid_value,
                       "a directional light (w = 0) needs a non-zero direction");
                return std::nullopt;
            }
            const glm::dvec3 point = xyz / position.w;
            if (position.w != 0 &&
                !(std::isfinite(point.x) && std::isfinite(point.y) && std::isfinite(point.z))) {
                report(error_code::invalid_value,
                       "(x, y, z) / w is not finite: the point is out of range");
                return std::nullopt;
            }
            return position;
        });
    optional_field(value, "frame", result.frame,
                   [&](const json& v) { return one_of(v, frame_names); });
    for (auto [key, target] :
         {std::pair{"ambient", &result.ambient}, std::pair{"diffuse", &result.diffuse},
          std::pair{"specular", &result.specular}}) {
        optional_field(value, key, *target, [&](const json& v) {
            const auto c = colour(v);
            return c ? std::optional(opaque(*c)) : std::nullopt;
        });
    }
    optional_field(value, "attenuation", result.attenuation,
                   [&](const json& v) -> std::optional<glm::dvec3> {
                       const auto a = vector3(v, non_negative);
                       if (a && *a == glm::dvec3(0)) {
                           report(error_code::invalid_value,
                                  "all three terms are 0: the light would be infinite");
                           return std::nullopt;
                       }
                       return a;
                   });
    if (const json* spot = field(value, "spot")) {
        auto scope = at("spot");
        if (clean_since(start) && result.is_directional()) {
            report(error_code::invalid_value,
                   "a spot needs a point light (position w != 0); this light is directional");
        } else {
            result.spot = read_spot(*spot);
        }
    }
    if (!clean_since(start)) {
        return std::nullopt;
    }
    if (result.is_directional()) {
        // docs/protocol.md section 2: attenuation applies to point lights only.
        result.attenuation = {1, 0, 0};
    }
    return result;
}

std::optional<spotlight> scene_reader::read_spot(const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    spotlight spot;
    only_known_keys(value, {"direction", "cutoff", "exponent"});
    required_field(value, "direction", spot.direction, [&](const json& v) { return direction(v); });
    required_field(value, "cutoff", spot.cutoff, [&](const json& v) {
        return number(v, {[](double c) { return (c >= 0 && c <= 90) || c == 180; },
                          "must be in [0, 90] or exactly 180"});
    });
    optional_field(value, "exponent", spot.exponent,
                   [&](const json& v) { return number(v, non_negative); });
    // Cutoff 180 is no cone at all, and OpenGL then ignores the exponent: the light is a plain
    // point light, and the renderer should not pay for a spot term.
    if (!clean_since(start) || spot.cutoff == 180) {
        return std::nullopt;
    }
    return spot;
}

std::map<std::string, material, std::less<>> scene_reader::read_materials(const json& value) {
    std::map<std::string, material, std::less<>> named;
    if (!expect_object(value)) {
        return named;
    }
    if (value.size() > bounds_.max_materials) {
        report(error_code::too_large, std::to_string(value.size()) + " materials, past " +
                                          limit_text("max_materials", bounds_.max_materials));
        return named;
    }
    for (const auto& [name, definition] : value.items()) {
        if (full()) {
            break;
        }
        auto scope = at(name);
        if (auto m = read_material(definition)) {
            named.emplace(name, *m);
        }
    }
    return named;
}

std::optional<material> scene_reader::read_material(const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    material result;
    only_known_keys(value, {"ambient", "diffuse", "specular", "emission", "shininess"});
    for (auto [key, target] :
         {std::pair{"ambient", &result.ambient}, std::pair{"specular", &result.specular},
          std::pair{"emission", &result.emission}}) {
        optional_field(value, key, *target, [&](const json& v) {
            const auto c = colour(v);
            return c ? std::optional(opaque(*c)) : std::nullopt;
        });
    }
    optional_field(value, "diffuse", result.diffuse, [&](const json& v) -> std::optional<rgba> {
        const auto c = colour(v);
        if (c && !(c->a >= 0 && c->a <= 1)) {
            report_at(3, error_code::invalid_value,
                      "the surface alpha must be in [0, 1], got " + number_text(c->a));
            return std::nullopt;
        }
        return c;
    });
    optional_field(value, "shininess", result.shininess,
                   [&](const json& v) -> std::optional<double> {
                       const auto s = number(v, non_negative);
                       if (s && *s > bounds_.max_shininess) {
                           report(error_code::too_large,
                                  "is " + number_text(*s) + ", past " +
                                      limit_text("max_shininess", bounds_.max_shininess));
                           return std::nullopt;
                       }
                       return s;
                   });
    return clean_since(start) ? std::optional(result) : std::nullopt;
}

std::vector<object>
scene_reader::read_objects(const json& value,
                           const std::map<std::string, material, std::less<>>& named) {
    std::vector<object> objects;
    if (!expect_array(value)) {
        return objects;
    }
    if (value.size() > bounds_.max_objects) {
        report(error_code::too_large, std::to_string(value.size()) + " objects, past " +
                                          limit_text("max_objects", bounds_.max_objects));
        return objects;
    }
    const std::size_t start = mark();
    objects.reserve(value.size());
    for (std::size_t i = 0; i < value.size() && !full(); ++i) {
        auto scope = at(i);
        if (auto o = read_object(value[i], named, i)) {
            objects.push_back(std::move(*o));
        }
    }
    if (clean_since(start)) {
        check_totals(objects);
    }
    return objects;
}

void scene_reader::check_totals(const std::vector<object>& objects, std::string_view drawer) {
    std::uint64_t vertices = 0;
    std::uint64_t triangles = 0;
    bool overflow = false;
    for (const auto& o : objects) {
        const auto size = drawn_size(o.shape);
        overflow = overflow || !size ||
                   __builtin_add_overflow(vertices, size->vertices, &vertices) ||
                   __builtin_add_overflow(triangles, size->triangles, &triangles);
    }
    if (overflow || vertices > bounds_.max_vertices) {
        report(error_code::too_large,
               std::string(drawer) + " draw " +
                   (overflow ? std::string("more than 2^64") : std::to_string(vertices)) +
                   " vertices, past " + limit_text("max_vertices", bounds_.max_vertices));
    } else if (triangles > bounds_.max_triangles) {
        report(error_code::too_large, std::string(drawer) + " draw " + std::to_string(triangles) +
                                          " triangles, past " +
                                          limit_text("max_triangles", bounds_.max_triangles));
    }
}

std::optional<object>
scene_reader::read_object(const json& value,
                          const std::map<std::string, material, std::less<>>& named,
                          std::size_t index) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    object result;
    only_known_keys(value, {"mesh", "material", "transform"});
    const auto known = known_ ? known_->find(index) : known_meshes::const_iterator{};
    if (known_ && known != known_->end()) {
        result.shape = *known->second;
    } else {
        required_field(value, "mesh", result.shape, [&](const json& v) { return read_mesh(v); });
    }
    optional_field(value, "material", result.surface,
                   [&](const json& v) -> std::optional<material> {
                       if (v.is_string()) {
                           const auto& name = v.get_ref<const std::string&>();
                           const auto it = named.find(name);
                           if (it == named.end()) {
                               report(error_code::invalid_value,
                                      "no material named \"" + name + "\" in materials");
                               return std::nullopt;
                           }
                           return it->second;
                       }
                       if (v.is_object()) {
                           return read_material(v);
                       }
                       report(error_code::wrong_type,
                              "expected a material name or a material object, got " + type_name(v));
                       return std::nullopt;
                   });
    optional_field(value, "transform", result.model,
                   [&](const json& v) { return read_transform(v); });
    return clean_since(start) ? std::optional(std::move(result)) : std::nullopt;
}

constexpr std::array primitive_kinds{std::string_view("sphere"), std::string_view("box"),
                                     std::string_view("plane"),  std::string_view("cylinder"),
                                     std::string_view("cone"),   std::string_view("torus"),
                                     std::string_view("teapot")};
constexpr std::array explicit_mesh_keys{std::string_view("positions"), std::string_view("faces"),
                                        std::string_view("triangles"), std::string_view("normals"),
                                        std::string_view("normals_mode")};

// What a mesh object's keys may be: a primitive's name or an explicit mesh's field.
std::span<const std::string_view> mesh_keys() {
    static const auto keys = [] {
        std::vector<std::string_view> all(primitive_kinds.begin(), primitive_kinds.end());
        all.insert(all.end(), explicit_mesh_keys.begin(), explicit_mesh_keys.end());
        return all;
    }();
    return keys;
}

std::optional<mesh> scene_reader::read_mesh(const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    for (std::string_view key : explicit_mesh_keys) {
        if (field(value, key)) {
            return read_explicit_mesh(value);
        }
    }
    if (field(value, "ref")) {
        return read_reference(value);
    }
    std::optional<std::string_view> kind;
    bool clean = true;
    for (const auto& [key, parameters] : value.items()) {
        if (std::find(primitive_kinds.begin(), primitive_kinds.end(), key) ==
            primitive_kinds.end()) {
            report_at(
                key, error_code::unknown_field,
                "unknown field \"" + key +
                    "\": a mesh is one of sphere, box, plane, cylinder, cone, torus, teapot, or "
                    "an explicit mesh with positions" +
                    did_you_mean(key, mesh_keys()));
            clean = false;
        } else if (kind) {
            // Reported at the mesh: the parsed document keeps keys sorted, not in request
            // order, so "the second key" would not be the one the client wrote second.
            report(error_code::invalid_value, "has both \"" + std::string(*kind) + "\" and \"" +
                                                  key + "\"; a mesh has exactly one primitive");
            clean = false;
        } else {
            kind = *std::find(primitive_kinds.begin(), primitive_kinds.end(), key);
        }
    }
    if (!clean) {
        return std::nullopt;
    }
    if (!kind) {
        report(error_code::missing_field,
               "a mesh needs one of sphere, box, plane, cylinder, cone, torus, teapot, or "
               "positions");
        return std::nullopt;
    }
    auto scope = at(*kind);
    return read_primitive(*kind, value.at(std::string(*kind)));
}

std::optional<mesh> scene_reader::read_primitive(std::string_view kind, const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    const auto radius = [&](const json& v) {
        return number(v, positive);
    };
    if (kind == "sphere") {
        sphere s;
        only_known_keys(value, {"radius", "slices", "stacks", "max_error"});
        optional_field(value, "radius", s.radius, radius);
        read_tessellation_count(value, "slices", s.slices, sphere::min_slices);
        read_tessellation_count(value, "stacks", s.stacks, sphere::min_stacks);
        read_auto_tessellation(value, s.slices, s.stacks);
        return clean_since(start) ? checked_tessellation(s) : std::nullopt;
    }
    if (kind == "box") {
        box b;
        only_known_keys(value, {"size"});
        optional_field(value, "size", b.size, [&](const json& v) { return vector3(v, positive); });
        return clean_since(start) ? std::optional<mesh>(b) : std::nullopt;
    }
    if (kind == "plane") {
        plane p;
        only_known_keys(value, {"size", "divisions"});
        optional_field(value, "size", p.size, [&](const json& v) -> std::optional<glm::dvec2> {
            const auto s = numbers<2>(v, positive);
            return s ? std::optional(glm::dvec2((*s)[0], (*s)[1])) : std::nullopt;
        });
        if (const json* divisions = field(value, "divisions")) {
            read_plane_divisions(*divisions, p);
        }
        return clean_since(start) ? checked_tessellation(p) : std::nullopt;
    }
    if (kind == "cylinder" || kind == "cone") {
        const bool is_cone = kind == "cone";
        double r = 0.5;
        double h = 1;
        std::uint32_t slices = 32;
        std::uint32_t stacks = 1;
        bool closed = true;
        only_known_keys(value, {"radius", "height", "slices", "stacks", is_cone ? "cap" : "caps"});
        optional_field(value, "radius", r, radius);
        optional_field(value, "height", h, radius);
        optional_field(value, "slices", slices, [&](const json& v) { return count(v, 3); });
        optional_field(value, "stacks", stacks, [&](const json& v) { return count(v, 1); });
        optional_field(value, is_cone ? "cap" : "caps", closed,
                       [&](const json& v) { return boolean(v); });
        if (!clean_since(start)) {
            return std::nullopt;
        }
        return is_cone ? checked_tessellation(cone{r, h, slices, stacks, closed})
                       : checked_tessellation(cylinder{r, h, slices, stacks, closed});
    }
    if (kind == "teapot") {
        teapot pot;
        only_known_keys(value, {"size", "subdivisions", "max_error"});
        optional_field(value, "size", pot.size, radius);
        read_tessellation_count(value, "subdivisions", pot.subdivisions, teapot::min_subdivisions);
        read_auto_tessellation(value, pot.subdivisions, pot.subdivisions, "subdivisions");
        return clean_since(start) ? checked_tessellation(pot) : std::nullopt;
    }
    torus t;
    only_known_keys(value, {"major_radius", "minor_radius", "slices", "stacks", "max_error"});
    optional_field(value, "major_radius", t.major_radius, radius);
    optional_field(value, "minor_radius", t.minor_radius, radius);
    read_tessellation_count(value, "slices", t.slices, torus::min_slices);
    read_tessellation_count(value, "stacks", t.stacks, torus::min_stacks);
    read_auto_tessellation(value, t.slices, t.stacks);
    return clean_since(start) ? checked_tessellation(t) : std::nullopt;
}

void scene_reader::read_plane_divisions(const json& divisions, plane& p) {
    auto scope = at("divisions");
    if (!expect_array(divisions)) {
        return;
    }
    if (divisions.size() != 2) {
        report(error_code::invalid_value,
               "expected 2 integers, got " + std::to_string(divisions.size()));
        return;
    }
    for (std::size_t i = 0; i < 2; ++i) {
        auto element = at(i);
        if (const auto d = count(divisions[i], 1)) {
            (i == 0 ? p.divisions_x : p.divisions_z) = *d;
        }
    }
}

std::optional<std::uint32_t> scene_reader::read_index(const json& value, std::size_t vertex_count) {
    const auto index = whole(value, error_code::index_out_of_range);
    if (index && *index >= vertex_count) {
        report(error_code::index_out_of_range, "index " + std::to_string(*index) +
                                                   " is not below the vertex count " +
                                                   std::to_string(vertex_count));
        return std::nullopt;
    }
    return index ? std::optional(static_cast<std::uint32_t>(*index)) : std::nullopt;
}

std::optional<mesh> scene_reader::read_explicit_mesh(const json& value) {
    const std::size_t start = mark();
    explicit_mesh result;
    only_known_keys(value, explicit_mesh_keys);

    const json* positions = field(value, "positions");
    if (!positions) {
        report_at("positions", error_code::missing_field,
                  "required: the vertex positions x0, y0, z0, x1, ...");
        return std::nullopt;
    }
    if (!read_mesh_positions(*positions, result) || !clean_since(start)) {
        return std::nullopt;
    }
    // Vertex indices fit in 32 bits, as the renderer draws them.
    if (result.vertex_count() > std::numeric_limits<std::uint32_t>::max()) {
        report_at("positions", error_code::too_large, "more than 2^32 vertices");
        return std::nullopt;
    }

    const json* faces = field(value, "faces");
    const json* triangles = field(value, "triangles");
    if (faces && triangles) {
        report_at("triangles", error_code::invalid_value, "give faces or triangles, not both");
        return std::nullopt;
    }
    if (!faces && !triangles) {
        report_at("faces", error_code::missing_field,
                  "required: faces (polygons of vertex indices) or triangles");
        return std::nullopt;
    }
    if (!(faces ? read_mesh_faces(*faces, result) : read_mesh_triangles(*triangles, result))) {
        return std::nullopt;
    }

    optional_field(value, "normals_mode", result.mode,
                   [&](const json& v) { return one_of(v, normals_mode_names); });
    if (const json* normals = field(value, "normals")) {
        if (!read_mesh_normals(*normals, positions->size(), result)) {
            return std::nullopt;
        }
    }
    return clean_since(start) ? std::optional<mesh>(std::move(result)) : std::nullopt;
}

bool scene_reader::read_mesh_positions(const json& positions, explicit_mesh& result) {
    auto scope = at("positions");
    if (!expect_array(positions)) {
        return false;
    }
    if (positions.size() % 3 != 0) {
        report(error_code::invalid_value, "holds " + std::to_string(positions.size()) +
                                              " numbers, not a multiple of 3 (x, y, z per vertex)");
        return false;
    }
    result.positions.reserve(positions.size());
    for (std::size_t i = 0; i < positions.size() && !full(); ++i) {
        auto element = at(i);
        if (const auto v = number(positions[i])) {
            result.positions.push_back(*v);
        }
    }
    return true;
}

bool scene_reader::read_mesh_faces(const json& faces, explicit_mesh& result) {
    auto scope = at("faces");
    if (!expect_array(faces)) {
        return false;
    }
    const std::size_t vertex_count = result.vertex_count();
    result.face_sizes.reserve(faces.size());
    for (std::size_t f = 0; f < faces.size() && !full(); ++f) {
        auto face_scope = at(f);
        const json& face = faces[f];
        if (!expect_array(face)) {
            continue;
        }
        if (face.size() < 3) {
            report(error_code::invalid_value,
                   "a face needs at least 3 vertices, got " + std::to_string(face.size()));
            continue;
        }
        if (face.size() > bounds_.max_face_vertices) {
            report(error_code::too_large,
                   "a face of " + std::to_string(face.size()) + " vertices, past " +
                       limit_text("max_face_vertices", bounds_.max_face_vertices));
            continue;
        }
        result.face_sizes.push_back(static_cast<std::uint32_t>(face.size()));
        for (std::size_t k = 0; k < face.size() && !full(); ++k) {
            auto index_scope = at(k);
            if (const auto index = read_index(face[k], vertex_count)) {
                result.indices.push_back(*index);
            }
        }
    }
    return true;
}

bool scene_reader::read_mesh_triangles(const json& triangles, explicit_mesh& result) {
    auto scope = at("triangles");
    if (!expect_array(triangles)) {
        return false;
    }
    if (triangles.size() % 3 != 0) {
        report(error_code::invalid_value,
               "holds " + std::to_string(triangles.size()) + " indices, not a multiple of 3");
        return false;
    }
    const std::size_t vertex_count = result.vertex_count();
    result.indices.reserve(triangles.size());
    for (std::size_t k = 0; k < triangles.size() && !full(); ++k) {
        auto index_scope = at(k);
        if (const auto index = read_index(triangles[k], vertex_count)) {
            result.indices.push_back(*index);
        }
    }
    result.face_sizes.assign(triangles.size() / 3, 3);
    return true;
}

bool scene_reader::read_mesh_normals(const json& normals, std::size_t position_numbers,
                                     explicit_mesh& result) {
    auto scope = at("normals");
    if (result.mode == normals_mode::flat) {
        report(error_code::invalid_value,
               "flat normals are computed per face; give normals with normals_mode "
               "\"smooth\" only");
        return false;
    }
    if (!expect_array(normals)) {
        return false;
    }
    if (normals.size() != position_numbers) {
        report(error_code::invalid_value, "holds " + std::to_string(normals.size()) +
                                              " numbers; one normal per " + "position needs " +
                                              std::to_string(position_numbers));
        return false;
    }
    std::vector<double> given;
    given.reserve(normals.size());
    const std::size_t normals_start = mark();
    for (std::size_t i = 0; i < normals.size() && !full(); ++i) {
        auto element = at(i);
        if (const auto v = number(normals[i])) {
            given.push_back(*v);
        }
    }
    if (clean_since(normals_start)) {
        const std::size_t vertex_count = result.vertex_count();
        for (std::size_t n = 0; n < vertex_count && !full(); ++n) {
            if (!unit_direction({given[3 * n], given[3 * n + 1], given[3 * n + 2]})) {
                report_at(3 * n, error_code::invalid_value,
                          "normal " + std::to_string(n) + " is zero");
            }
        }
    }
    result.normals = std::move(given);
    return true;
}

std::optional<mesh> scene_reader::read_reference(const json& value) {
    if (!only_known_keys(value, {"ref"})) {
        return std::nullopt;
    }
    auto scope = at("ref");
    const json& ref = value.at("ref");
    if (!ref.is_string()) {
        report(error_code::wrong_type, "expected a mesh id string, got " + type_name(ref));
        return std::nullopt;
    }
    const auto& id = ref.get_ref<const std::string&>();
    if (!mesh_store::well_formed(id)) {
        report(error_code::invalid_value,
               "a mesh id is \"sha256:\" and 64 lower-case hex digits, as POST /v1/meshes "
               "answers it");
        return std::nullopt;
    }
    if (references_ == nullptr) {
        report(error_code::unknown_mesh,
               "no mesh store here to find " + id +
                   " in: references are resolved by halfwayd, which keeps the meshes POST "
                   "/v1/meshes uploads; send the mesh inline instead");
        return std::nullopt;
    }
    auto found = references_->resolve(id);
    if (!found) {
        report(error_code::unknown_mesh,
               "no mesh " + id +
                   " in the mesh store (never uploaded, deleted, or evicted): POST it to "
                   "/v1/meshes again");
        return std::nullopt;
    }
    return mesh(*found);
}

std::optional<explicit_mesh> scene_reader::read_upload(const json& root) {
    if (!expect_object(root)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    auto shape = read_explicit_mesh(root);
    if (!shape || !clean_since(start)) {
        return std::nullopt;
    }
    std::vector<object> alone(1);
    alone[0].shape = std::move(*shape);
    check_totals(alone, "the mesh would");
    if (!clean_since(start)) {
        return std::nullopt;
    }
    return std::get<explicit_mesh>(std::move(alone[0].shape));
}

std::optional<glm::dmat4> scene_reader::read_transform(const json& value) {
    if (value.is_object()) {
        if (!only_known_keys(value, {"matrix"})) {
            return std::nullopt;
        }
        if (!field(value, "matrix")) {
            report_at("matrix", error_code::missing_field,
                      "required: 16 numbers, column-major (or give a list of steps)");
            return std::nullopt;
        }
        auto scope = at("matrix");
        return read_matrix(value.at("matrix"));
    }
    if (!value.is_array()) {
        report(error_code::wrong_type,
               "expected a list of steps or {\"matrix\": [...]}, got " + type_name(value));
        return std::nullopt;
    }
    const std::size_t start = mark();
    std::vector<transform_step> steps;
    steps.reserve(value.size());
    for (std::size_t i = 0; i < value.size() && !full(); ++i) {
        auto scope = at(i);
        if (auto step = read_step(value[i])) {
            steps.push_back(*step);
        }
    }
    if (!clean_since(start)) {
        return std::nullopt;
    }
    const glm::dmat4 model = compose(steps);
    for (int column = 0; column < 4; ++column) {
        for (int row = 0; row < 4; ++row) {
            if (!std::isfinite(model[column][row])) {
                report(error_code::invalid_value,
                       "the steps compose to a matrix that overflows a double");
                return std::nullopt;
            }
        }
    }
    return model;
}

std::optional<transform_step> scene_reader::read_step(const json& value) {
    if (!expect_object(value)) {
        return std::nullopt;
    }
    if (!only_known_keys(value, {"translate", "rotate", "scale"})) {
        return std::nullopt;
    }
    if (value.empty()) {
        report(error_code::missing_field, "a step needs one of translate, rotate, scale");
        return std::nullopt;
    }
    if (value.size() != 1) {
        report(error_code::invalid_value, "a step has exactly one of translate, rotate, scale");
        return std::nullopt;
    }
    const std::string& kind = value.begin().key();
    const json& argument = value.begin().value();
    auto scope = at(kind);
    if (kind == "translate") {
        const auto offset = vector3(argument);
        return offset ? std::optional<transform_step>(translate_step{*offset}) : std::nullopt;
    }
    if (kind == "scale") {
        const auto factors = vector3(argument);
        return factors ? std::optional<transform_step>(scale_step{*factors}) : std::nullopt;
    }
    if (!expect_object(argument)) {
        return std::nullopt;
    }
    const std::size_t start = mark();
    rotate_step turn{0, {0, 0, 1}};
    only_known_keys(argument, {"angle", "axis"});
    required_field(argument, "angle", turn.angle_degrees, [&](const json& v) { return number(v); });
    required_field(argument, "axis", turn.axis, [&](const json& v) { return direction(v); });
    return clean_since(start) ? std::optional<transform_step>(turn) : std::nullopt;
}

std::optional<glm::dmat4> scene_reader::read_matrix(const json& value) {
    const auto elements = numbers<16>(value);
    if (!elements) {
        return std::nullopt;
    }
    // The lighting equation takes P = (ModelView p).xyz with no perspective divide, and large
    // coordinates are re-centred by translation: both need an affine model matrix.
    bool affine = true;
    for (std::size_t i : {3, 7, 11, 15}) {
        const double wanted = i == 15 ? 1.0 : 0.0;
        if ((*elements)[i] != wanted) {
            report_at(i, error_code::invalid_value,
                      "must be " + number_text(wanted) +
                          ": the matrix must be affine (bottom row 0, 0, 0, 1)");
            affine = false;
        }
    }
    if (!affine) {
        return std::nullopt;
    }
    glm::dmat4 m;
    for (std::size_t i = 0; i < 16; ++i) {
        m[static_cast<int>(i / 4)][static_cast<int>(i % 4)] = (*elements)[i];
    }
    return m;
}

output_options scene_reader::read_output(const json& value) {
    output_options output;
    if (!expect_object(value)) {
        return output;
    }
    only_known_keys(value, {"compression", "quality"});
    optional_field(value, "compression", output.compression,
                   [&](const json& v) { return one_of(v, compression_names); });
    optional_field(value, "quality", output.quality, [&](const json& v) {
        const auto q = whole(v);
        if (q && (*q < min_output_quality || *q > max_output_quality)) {
            report(error_code::invalid_value, "must be from " + std::to_string(min_output_quality) +
                                                  " to " + std::to_string(max_output_quality) +
                                                  ", got " + std::to_string(*q));
            return std::optional<std::uint32_t>{};
        }
        return q ? std::optional<std::uint32_t>(static_cast<std::uint32_t>(*q)) : std::nullopt;
    });
    return output;
}

// Checks the body's size, builds the document and hands it to `read` (which reports into the
// faults it is given and returns the value), or records why not.
template <typename Result, typename Read>
Result parse_document(std::string_view json_text, const limits& bounds, Read read) noexcept {
    Result result;
    try {
        if (json_text.size() > bounds.max_body_bytes) {
            result.faults.push_back(fault{error_code::too_large, std::nullopt,
                                          "the body is " + std::to_string(json_text.size()) +
                                              " bytes, past the limit max_body_bytes " +
                                              std::to_string(bounds.max_body_bytes)});
            return result;
        }
        sax_dom_builder builder(json_text, bounds.max_json_depth);
        auto document = builder.build();
        if (!document) {
            result.faults.push_back(*builder.failure());
            return result;
        }
        auto value = read(*document, result.faults);
        if (result.faults.empty()) {
            result.value = std::move(value);
        }
    } catch (const std::exception& error) {
        // Nothing above throws on any input by design (every access is type-checked first);
        // this is the last line for allocation failure, so the caller still gets a fault.
        result.value.reset();
        result.faults.assign(1, fault{error_code::too_large, std::nullopt,
                                      std::string("the scene could not be held: ") + error.what()});
    }
    return result;
}

parse_result parse(std::string_view json_text, const limits& bounds, const known_meshes* known,
                   mesh_resolver* references) noexcept {
    return parse_document<parse_result>(
        json_text, bounds, [&](const json& document, std::vector<fault>& faults) {
            return scene_reader(bounds, faults, known, references).read(document);
        });
}

void fill_digests(scene& value) {
    for (object& o : value.objects) {
        if (auto* shape = std::get_if<explicit_mesh>(&o.shape)) {
            shape->digest = mesh_digest(*shape);
        }
    }
}

} // namespace

parse_result parse_scene(std::string_view json_text, const limits& bounds) noexcept {
    return parse(json_text, bounds, nullptr, nullptr);
}

mesh_parse_result parse_mesh(std::string_view json_text, const limits& bounds) noexcept {
    auto result = parse_document<mesh_parse_result>(
        json_text, bounds, [&](const json& document, std::vector<fault>& faults) {
            return scene_reader(bounds, faults, nullptr, nullptr).read_upload(document);
        });
    if (result.value) {
        result.value->digest = mesh_digest(*result.value);
    }
    return result;
}

parse_result parse_scene(std::string_view json_text, const limits& bounds, mesh_cache* meshes,
                         mesh_resolver* references) noexcept {
    if (meshes == nullptr || json_text.size() > bounds.max_body_bytes) {
        return parse(json_text, bounds, nullptr, references);
    }
    try {
        std::vector<mesh_span> large;
        for (const mesh_span& span : find_mesh_spans(json_text)) {
            if (span.end - span.begin >= mesh_cache::min_text_bytes) {
                large.push_back(span);
            }
        }
        const auto text_of = [&](const mesh_span& span) {
            return json_text.substr(span.begin, span.end - span.begin);
        };
        known_meshes known;
        for (const mesh_span& span : large) {
            if (auto cached = meshes->find(text_of(span), bounds.max_face_vertices)) {
                known.emplace(span.object, std::move(cached));
            }
        }
        if (!known.empty()) {
            std::string rest;
            rest.reserve(json_text.size());
            std::size_t copied = 0;
            for (const mesh_span& span : large) {
                if (known.count(span.object) != 0) {
                    rest.append(json_text.substr(copied, span.begin - copied)).append("{}");
                    copied = span.end;
                }
            }
            rest.append(json_text.substr(copied));
            auto result = parse(rest, bounds, &known, references);
            if (result.value) {
                fill_digests(*result.value);
                return result;
            }
            // A fault elsewhere: parsed again as sent, so that its line and column are the
            // sender's.
            return parse(json_text, bounds, nullptr, references);
        }
        auto result = parse(json_text, bounds, nullptr, references);
        if (!result.value) {
            return result;
        }
        fill_digests(*result.value);
        for (const mesh_span& span : large) {
            if (const auto* parsed =
                    std::get_if<explicit_mesh>(&result.value->objects[span.object].shape)) {
                meshes->insert(text_of(span), bounds.max_face_vertices,
                               std::make_shared<const explicit_mesh>(*parsed));
            }
        }
        return result;
    } catch (const std::exception&) {
        // Allocation failure in the cache's own work: the plain parse reports what it can.
        return parse(json_text, bounds, nullptr, references);
    }
}

} // namespace halfway::protocol
