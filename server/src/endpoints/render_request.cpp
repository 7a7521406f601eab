#include "endpoints/endpoints.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/server/http/http_negotiation.hpp>
#include <halfway/server/http/pool_then_strand.hpp>
#include <halfway/server/http/responses.hpp>
#include <halfway/server/jobs/scene_pricing.hpp>
#include <halfway/server/ops/build_info.hpp>

#include <cmath>
#include <exception>

namespace halfway::server::endpoints {

namespace {

// What the parse pool hands back to the strand: the accepted request or the answer refusing it.
struct parse_result {
    std::optional<render_request> accepted;
    std::optional<response> refusal;
};

parse_result accept_scene(app_state& state, const exchange& request, renderer::image_format format,
                          std::chrono::milliseconds deadline) {
    const auto version = request.version();
    const auto& body = request.message().body();
    auto [parsed, cost] = parse_and_price(body, format, state.scenes());
    if (!parsed.value) {
        return {.accepted = std::nullopt, .refusal = problem_response(parsed.faults, version)};
    }
    if (cost > state.config.max_render_cost_ms) {
        const protocol::fault fault{
            protocol::error_code::too_costly, std::string(),
            "the scene is predicted to cost " + std::to_string(std::lround(cost)) +
                " ms of one worker, past max_render_cost_ms = " +
                std::to_string(std::lround(state.config.max_render_cost_ms)) +
                " (fewer pixels, samples, triangles or lights cost less; /v1/info has the model)"};
        return {.accepted = std::nullopt,
                .refusal = problem_response(std::span(&fault, 1), version)};
    }
    render_request accepted;
    accepted.etag =
        make_etag(protocol::content_hash(*parsed.value), format,
                  renderer::effective_quality(format, parsed.value->output), renderer_version());
    accepted.scene = std::move(*parsed.value);
    accepted.format = format;
    accepted.deadline = deadline;
    accepted.cost_ms = cost;
    accepted.bytes = body.size();
    return {.accepted = std::move(accepted), .refusal = std::nullopt};
}

} // namespace

void accept_render_request(const state_ptr& state, const exchange_ptr& request,
                           accepted_handler on_accepted) {
    const auto& message = request->message();
    const auto version = request->version();
    if (!is_json_media_type(message[http::field::content_type])) {
        request->respond(problem_response(protocol::error_code::unsupported_media_type,
                                          "a scene is sent as Content-Type: application/json",
                                          version));
        return;
    }
    const auto format = negotiate_format(message[http::field::accept]);
    if (!format) {
        request->respond(problem_response(protocol::error_code::not_acceptable,
                                          "supported media types: " + supported_media_types(),
                                          version));
        return;
    }
    const std::uint32_t deadline_limit = state->config.limits.deadline_ms;
    std::uint32_t deadline_ms = deadline_limit;
    if (const auto text = message[deadline_header]; !text.empty()) {
        const auto asked = parse_deadline_ms(text, deadline_limit);
        if (!asked) {
            request->respond(
                problem_response(protocol::error_code::invalid_value,
                                 std::string(deadline_header) +
                                     " must be a whole number of milliseconds from 1 to " +
                                     std::to_string(deadline_limit) + " (deadline_ms), got '" +
                                     std::string(text.substr(0, 64)) + "'",
                                 version));
            return;
        }
        deadline_ms = *asked;
    }
    // The parsers' backlog needs no bound of its own: each body waiting holds a connection
    // (--max-connections) and its bytes (--max-inflight-body-bytes). A bound by count would
    // answer 503 to a bad scene or a conditional request before it could be judged.
    auto pending = std::make_shared<in_flight_token>(state->parses_pending);
    on_pool_then_strand(
        state->parsers, request->executor(),
        [state, request, format = *format, deadline = std::chrono::milliseconds(deadline_ms),
         pending = std::move(pending)]() mutable {
            parse_result result;
            try {
                result = accept_scene(*state, *request, format, deadline);
            } catch (const std::exception& error) {
                // std::bad_alloc on a huge body and the like: this request fails, nobody else.
                result.refusal =
                    problem_response(protocol::error_code::render_failed,
                                     std::string("the scene could not be parsed: ") + error.what(),
                                     request->version());
            }
            pending.reset();
            return result;
        },
        [request, on_accepted = std::move(on_accepted)](parse_result result) {
            if (result.refusal) {
                request->respond(std::move(*result.refusal));
                return;
            }
            on_accepted(std::move(*result.accepted));
        });
}

} // namespace halfway::server::endpoints
