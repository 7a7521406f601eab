#include "endpoints/endpoints.hpp"

#include <halfway/server/http/static_files.hpp>

namespace halfway::server::endpoints {

namespace {

// The /metrics route label of every file answer of --static: one label for the whole folder,
// so the label set stays bounded whatever paths clients ask for.
constexpr std::string_view static_route = "static";

} // namespace

void static_file_or_not_found(const state_ptr& state, const exchange_ptr& request) {
    const auto method = request->method();
    const std::string path(request->path());
    if (!state->config.static_dir.empty() &&
        (method == http::verb::get || method == http::verb::head)) {
        if (auto file = load_static_file(state->config.static_dir, path)) {
            request->label(static_route);
            response answer{http::status::ok, request->version()};
            answer.set(http::field::content_type, file->content_type);
            answer.set("X-Content-Type-Options", "nosniff");
            answer.set(http::field::cache_control, "no-cache");
            answer.body() = std::move(file->body);
            answer.prepare_payload();
            request->respond(std::move(answer));
            return;
        }
        // Also for a refused path (traversal, a symlink out of the folder): 404 says nothing
        // about what exists outside.
    }
    request->respond(problem_response(protocol::error_code::not_found, "no resource at " + path,
                                      request->version()));
}

} // namespace halfway::server::endpoints
