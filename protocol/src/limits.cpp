#include <halfway/protocol/limits.hpp>

#include <array>
#include <charconv>
#include <cmath>
#include <limits>

namespace halfway::protocol {

namespace {

const std::array fields{
    limit_field{"max_body_bytes", "request body, bytes", &limits::max_body_bytes},
    limit_field{"max_json_depth", "nested JSON objects and arrays", &limits::max_json_depth},
    limit_field{"max_width", "image width, pixels", &limits::max_width},
    limit_field{"max_height", "image height, pixels", &limits::max_height},
    limit_field{"max_pixels", "image width x height", &limits::max_pixels},
    limit_field{"max_pixel_samples", "image width x height x MSAA samples",
                &limits::max_pixel_samples},
    limit_field{"max_samples", "MSAA samples per pixel (1, 2, 4 or 8)", &limits::max_samples},
    limit_field{"max_vertices", "vertices drawn per scene, all objects", &limits::max_vertices},
    limit_field{"max_triangles", "triangles drawn per scene, all objects", &limits::max_triangles},
    limit_field{"max_lights", "lights per scene", &limits::max_lights},
    limit_field{"max_objects", "objects per scene", &limits::max_objects},
    limit_field{"max_materials", "named materials per scene", &limits::max_materials},
    limit_field{"max_tessellation", "slices x stacks of one primitive (plane: divisions)",
                &limits::max_tessellation},
    limit_field{"max_face_vertices", "vertices of one explicit-mesh face",
                &limits::max_face_vertices},
    limit_field{"max_shininess", "material shininess exponent", &limits::max_shininess},
    limit_field{"queue_capacity", "render jobs waiting, beyond the running ones",
                &limits::queue_capacity},
    limit_field{"deadline_ms", "queue wait plus render per request, milliseconds",
                &limits::deadline_ms},
    limit_field{"result_retention_s", "how long /v1/jobs results are kept, seconds",
                &limits::result_retention_s},
    limit_field{"result_retention_bytes", "bytes of /v1/jobs results kept",
                &limits::result_retention_bytes},
};

template <typename T>
std::string parse_whole(std::string_view text, T& out) {
    T value{};
    const auto* end = text.data() + text.size();
    const auto [stop, error] = std::from_chars(text.data(), end, value);
    if (error == std::errc::result_out_of_range) {
        return "out of range";
    }
    if (error != std::errc() || stop != end || text.empty()) {
        return "not a number";
    }
    if constexpr (std::is_floating_point_v<T>) {
        if (!std::isfinite(value)) {
            return "not finite";
        }
    }
    if (!(value > T{0})) {
        return "must be positive";
    }
    out = value;
    return {};
}

} // namespace

std::span<const limit_field> limit_fields() {
    return fields;
}

std::string set_limit(limits& target, std::string_view name, std::string_view text) {
    for (const auto& field : fields) {
        if (field.name != name) {
            continue;
        }
        const std::string error = std::visit(
            [&](auto member) { return parse_whole(text, target.*member); }, field.member);
        return error.empty() ? error : std::string(name) + ": '" + std::string(text) + "' " + error;
    }
    return "unknown limit '" + std::string(name) + "'";
}

nlohmann::json to_json(const limits& values) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& field : fields) {
        std::visit([&](auto member) { out[std::string(field.name)] = values.*member; },
                   field.member);
    }
    return out;
}

} // namespace halfway::protocol
