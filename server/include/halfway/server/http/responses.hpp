#pragma once

// The answers several endpoints give, written once: JSON, an image with its validators and
// timings, 304, 503 queue_full, and the Server-Timing header's pieces.

#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/server/http/http_problem.hpp>

#include <nlohmann/json.hpp>

#include <chrono>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

namespace halfway::server {

// What "auto" slices and stacks became: "objects/0=146x73;predicted=0.81;max_error=1".
inline constexpr std::string_view tessellation_header = "Halfway-Tessellation";
// The shading error predicted for the image, in 8-bit levels: "max=0.81, rms=0.2", or
// "unknown" where an object has no predictor (renderer::predict_shading_error).
inline constexpr std::string_view shading_error_header = "Halfway-Error";
// "hit" when a /v1/render was answered from the result cache, "miss" when it was rendered,
// "joined" when it shared an identical render in flight.
inline constexpr std::string_view cache_header = "Halfway-Cache";
// The per-request deadline, in whole milliseconds from 1 to limits.deadline_ms (the default).
inline constexpr std::string_view deadline_header = "Halfway-Deadline-Ms";

// Milliseconds as Server-Timing and the access log write them: three decimals.
std::string format_ms(double ms);

// A Server-Timing value from (metric, milliseconds) pairs: "queue;dur=0.012, render;dur=5.1".
std::string server_timing(std::initializer_list<std::pair<std::string_view, double>> metrics);

// `body` serialised, with `content_type`.
response json_response(http::status status, const nlohmann::json& body, unsigned version,
                       std::string_view content_type = "application/json");
// A fixed text body (the OpenAPI document, the schema, the default scene).
response text_response(std::string_view body, std::string_view content_type, unsigned version);

// What every image answer carries: the bytes, their media type, the strong ETag, the
// Server-Timing, the tessellation "auto" chose (when there was any) and the predicted shading
// error.
struct image_answer {
    std::string_view bytes;
    renderer::image_format format = renderer::image_format::png;
    std::string_view etag;
    std::string timing;
    std::string_view tessellation;
    std::string_view shading_error;
};
response image_response(const image_answer& image, unsigned version);

// 304 for a matching If-None-Match: no body, the ETag repeated (RFC 9110 section 15.4.5).
response not_modified_response(std::string_view etag, unsigned version);

// 503 queue_full with Retry-After, for a job the queue refused: full, or shutting down.
response queue_refused_response(bool draining, std::size_t queue_capacity, unsigned version);

} // namespace halfway::server
