#include "endpoints.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/server/http_negotiation.hpp>
#include <halfway/server/responses.hpp>

namespace halfway::server::endpoints {

std::optional<render_request> accept_render_request(app_state& state, const exchange& request) {
    const auto& message = request.message();
    const auto version = request.version();
    if (!is_json_media_type(message[http::field::content_type])) {
        request.respond(problem_response(protocol::error_code::unsupported_media_type,
                                         "a scene is sent as Content-Type: application/json",
                                         version));
        return std::nullopt;
    }
    const auto format = negotiate_format(message[http::field::accept]);
    if (!format) {
        request.respond(
            problem_response(protocol::error_code::not_acceptable,
                             "supported media types: image/png, image/x-exr, image/tiff", version));
        return std::nullopt;
    }
    const std::uint32_t deadline_limit = state.config.limits.deadline_ms;
    std::uint32_t deadline_ms = deadline_limit;
    if (const auto text = message[deadline_header]; !text.empty()) {
        const auto asked = parse_deadline_ms(text, deadline_limit);
        if (!asked) {
            request.respond(
                problem_response(protocol::error_code::invalid_value,
                                 std::string(deadline_header) +
                                     " must be a whole number of milliseconds from 1 to " +
                                     std::to_string(deadline_limit) + " (deadline_ms), got '" +
                                     std::string(text.substr(0, 64)) + "'",
                                 version));
            return std::nullopt;
        }
        deadline_ms = *asked;
    }
    // Validated before anything is queued: a worker only sees good scenes.
    auto parsed = protocol::parse_scene(message.body(), state.config.limits, &state.meshes);
    if (!parsed.value) {
        request.respond(problem_response(parsed.faults, version));
        return std::nullopt;
    }
    render_request accepted;
    accepted.etag =
        make_etag(protocol::content_hash(*parsed.value), *format, app_state::renderer_version());
    accepted.scene = std::move(*parsed.value);
    accepted.format = *format;
    accepted.deadline = std::chrono::milliseconds(deadline_ms);
    return accepted;
}

} // namespace halfway::server::endpoints
