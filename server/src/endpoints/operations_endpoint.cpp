#include "endpoints/endpoints.hpp"
#include "ops/embedded.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/server/app/settings.hpp>
#include <halfway/server/http/http_problem.hpp>
#include <halfway/server/http/responses.hpp>
#include <halfway/server/ops/build_info.hpp>
#include <halfway/server/ops/error_pages.hpp>
#include <halfway/server/ops/openapi_document.hpp>

namespace halfway::server::endpoints {

namespace {

nlohmann::json media_types_json() {
    nlohmann::json types = nlohmann::json::array();
    for (const auto format : renderer::all_formats()) {
        types.push_back(renderer::media_type(format));
    }
    return types;
}

} // namespace

void healthz(const exchange_ptr& request) {
    request->respond(json_response(http::status::ok, {{"status", "ok"}}, request->version()));
}

void readyz(const state_ptr& state, const exchange_ptr& request) {
    const nlohmann::json report{{"workers", state->workers.size()},
                                {"ready_workers", state->workers.ready_count()},
                                {"busy_workers", state->workers.busy_count()},
                                {"queue_depth", state->queue.depth()},
                                {"queue_capacity", state->queue.capacity()},
                                {"draining", state->draining.load()},
                                {"job_store", state->jobs->describe()}};
    if (state->ready()) {
        request->respond(json_response(http::status::ok, {{"status", "ready"}, {"report", report}},
                                       request->version()));
        return;
    }
    const auto store_down = state->jobs->unavailable_reason();
    request->respond(
        problem_response(protocol::error_code::not_ready,
                         "not ready: " + (store_down ? *store_down + "; " : "") + report.dump(),
                         request->version(), http::status::service_unavailable));
}

void info(const state_ptr& state, const exchange_ptr& request) {
    const auto backend = state->workers.backend();
    nlohmann::json report{{"version", daemon_version()},
                          {"renderer_version", renderer_version()},
                          {"gl_vendor", backend.gl_vendor},
                          {"gl_renderer", backend.gl_renderer},
                          {"gl_version", backend.gl_version},
                          {"egl_platform", backend.platform},
                          {"device", backend.device},
                          {"workers", state->workers.size()},
                          {"instance", state->instance},
                          {"job_store", state->jobs->describe()},
                          {"queue_capacity", state->queue.capacity()},
                          {"render_cost_model", renderer::to_json(state->cost_model)},
                          {"limits", protocol::to_json(state->config.limits)},
                          {"media_types", media_types_json()},
                          {"deadline_header", deadline_header}};
    // The admission bounds, as the settings table reports them (max_render_cost_ms, ...).
    report.update(info_settings(state->config));
    request->respond(json_response(http::status::ok, report, request->version()));
}

void metrics(const state_ptr& state, const exchange_ptr& request) {
    const auto store = state->jobs->describe();
    const std::string store_kind = store.value("kind", std::string("memory"));
    const auto uploads = state->uploaded_meshes.counters();
    request->respond(text_response(
        state->metrics.exposition(
            {.queue_depth = state->queue.depth(),
             .busy_workers = state->workers.busy_count(),
             .ready_workers = state->workers.ready_count(),
             .result_store_bytes = state->jobs->stored_bytes(),
             .stored_jobs = state->jobs->stored_jobs(),
             .result_cache_bytes = state->results.bytes(),
             .mesh_cache_bytes = state->meshes.bytes(),
             .mesh_cache_hits = state->meshes.hits(),
             .mesh_cache_misses = state->meshes.misses(),
             .geometry_cache_bytes = state->workers.geometry_cache_bytes(),
             .mesh_store_bytes = uploads.bytes,
             .mesh_store_entries = uploads.entries,
             .mesh_store_hits = uploads.hits,
             .mesh_store_misses = uploads.misses,
             .mesh_store_evictions = uploads.evictions,
             .instance = state->instance,
             .job_store = store_kind,
             .job_store_up =
                 store.contains("up") ? std::optional(store.value("up", false)) : std::nullopt,
             .job_stream_length =
                 store.contains("stream_length")
                     ? std::optional(store.value("stream_length", std::uint64_t{0}))
                     : std::nullopt}),
        "text/plain; version=0.0.4; charset=utf-8", request->version()));
}

void openapi(const exchange_ptr& request) {
    request->respond(text_response(bundled_openapi_json(), "application/json", request->version()));
}

void scene_schema(const exchange_ptr& request) {
    request->respond(text_response(protocol::scene_schema_json(), "application/schema+json",
                                   request->version()));
}

void default_scene(const exchange_ptr& request) {
    request->respond(
        text_response(protocol::default_scene_json(), "application/json", request->version()));
}

void error_page(const exchange_ptr& request, std::string_view code) {
    const auto known = protocol::error_code_from_name(code);
    if (!known) {
        request->respond(problem_response(protocol::error_code::not_found,
                                          "no error code " + std::string(code) +
                                              " (docs/protocol.md section 5 lists them)",
                                          request->version()));
        return;
    }
    const auto format = negotiate_error_page(request->message()[http::field::accept]);
    auto answer = text_response(server::error_page(protocol::describe(*known), format),
                                media_type(format), request->version());
    // The representation depends on Accept (HTML or Markdown), so a cache must key on it.
    answer.set(http::field::vary, "Accept");
    request->respond(std::move(answer));
}

} // namespace halfway::server::endpoints
