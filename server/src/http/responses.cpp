#include <halfway/server/http/responses.hpp>

#include <cstdio>

namespace halfway::server {

std::string format_ms(double ms) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", ms);
    return text;
}

std::string server_timing(std::initializer_list<std::pair<std::string_view, double>> metrics) {
    std::string value;
    for (const auto& [name, ms] : metrics) {
        if (!value.empty()) {
            value += ", ";
        }
        value += name;
        value += ";dur=";
        value += format_ms(ms);
    }
    return value;
}

response json_response(http::status status, const nlohmann::json& body, unsigned version,
                       std::string_view content_type) {
    response answer{status, version};
    answer.set(http::field::content_type, content_type);
    answer.body() = body.dump();
    answer.prepare_payload();
    return answer;
}

response text_response(std::string_view body, std::string_view content_type, unsigned version) {
    response answer{http::status::ok, version};
    answer.set(http::field::content_type, content_type);
    answer.body() = std::string(body);
    answer.prepare_payload();
    return answer;
}

response image_response(const image_answer& image, unsigned version) {
    response answer{http::status::ok, version};
    answer.set(http::field::content_type, renderer::media_type(image.format));
    answer.set(http::field::etag, image.etag);
    answer.set("Server-Timing", image.timing);
    if (!image.tessellation.empty()) {
        answer.set(tessellation_header, image.tessellation);
    }
    if (!image.shading_error.empty()) {
        answer.set(shading_error_header, image.shading_error);
    }
    answer.body() = std::string(image.bytes);
    answer.prepare_payload();
    return answer;
}

response not_modified_response(std::string_view etag, unsigned version) {
    response answer{http::status::not_modified, version};
    answer.set(http::field::etag, etag);
    return answer;
}

response queue_refused_response(bool draining, std::size_t queue_capacity, unsigned version) {
    auto answer = problem_response(protocol::error_code::queue_full,
                                   draining ? std::string("the daemon is shutting down")
                                            : "the render queue is full (" +
                                                  std::to_string(queue_capacity) + " jobs waiting)",
                                   version);
    answer.set(http::field::retry_after, "1");
    return answer;
}

} // namespace halfway::server
