// POST /v1/meshes with a model body (model/obj, model/gltf-binary, model/gltf+json, model/stl,
// application/ply): the model is read by the importer in a process of its own
// (model_import_process.hpp), on an importer thread, and what it writes is parsed as a JSON
// mesh body is and stored the same way (store_mesh). docs/import.md, "As a mesh upload".

#include "endpoints/endpoints.hpp"

#include <halfway/protocol/parse.hpp>
#include <halfway/server/http/http_problem.hpp>
#include <halfway/server/http/pool_then_strand.hpp>
#include <halfway/server/meshes/model_import_process.hpp>
#include <halfway/server/ops/clock.hpp>
#include <halfway/server/ops/logger.hpp>

#include <chrono>
#include <exception>
#include <string>
#include <vector>

namespace halfway::server::endpoints {

namespace {

model_import_bounds import_bounds_of(const server_config& config) {
    model_import_bounds bounds;
    bounds.program = config.importer;
    bounds.timeout = config.import_timeout;
    bounds.memory_mib = config.import_memory_mib;
    bounds.max_output_bytes = config.import_max_output_bytes;
    bounds.max_face_vertices = config.limits.max_face_vertices;
    return bounds;
}

response import_and_store(app_state& state, const exchange& request, const std::string& format) {
    const auto version = request.version();
    const auto started = std::chrono::steady_clock::now();
    const auto outcome =
        run_model_import(import_bounds_of(state.config), format, request.message().body());
    using kind = model_import_outcome::kind;
    using counted = metrics_registry::import_outcome;
    const counted result = outcome.result == kind::imported  ? counted::imported
                           : outcome.result == kind::refused ? counted::refused
                           : outcome.result == kind::bounded ? counted::stopped
                                                             : counted::not_started;
    state.metrics.observe_model_import(result, milliseconds_since(started));
    switch (outcome.result) {
    case kind::not_started:
        log_event(log_level::error, "importer_not_started", "halfwayd: " + outcome.message);
        return problem_response(protocol::error_code::render_failed,
                                "the model could not be imported: " + outcome.message, version);
    case kind::refused:
        return problem_response(protocol::error_code::bad_model,
                                "the " + format + " model cannot be imported: " + outcome.message,
                                version);
    case kind::bounded:
        // A hostile file, or a bound too tight for honest ones: the operator should know which.
        log_event(log_level::warning, "importer_stopped", "halfwayd: " + outcome.message,
                  {{"format", format},
                   {"bytes", static_cast<std::int64_t>(request.message().body().size())}});
        return problem_response(protocol::error_code::bad_model, outcome.message, version);
    case kind::imported:
        break;
    }
    // The importer's output is judged as a client's JSON mesh would be, with the daemon's
    // limits; only the body limit is the output cap instead (a binary model's mesh as JSON is
    // several times the model's bytes).
    auto bounds = state.config.limits;
    bounds.max_body_bytes = state.config.import_max_output_bytes;
    auto parsed = protocol::parse_mesh(outcome.mesh_json, bounds);
    if (!parsed.value) {
        for (auto& fault : parsed.faults) {
            fault.detail = "the mesh imported from the " + format + " model: " + fault.detail;
        }
        return problem_response(parsed.faults, version);
    }
    return store_mesh(state, std::move(*parsed.value), version);
}

} // namespace

bool importer_configured(const app_state& state) {
    return !state.config.importer.empty();
}

void post_model_mesh(const state_ptr& state, const exchange_ptr& request, std::string_view format) {
    // The importers' backlog needs no bound of its own, as the parsers' does not: each body
    // waiting holds a connection (--max-connections) and its bytes (--max-inflight-body-bytes).
    on_pool_then_strand(
        state->importers, request->executor(),
        [state, request, format = std::string(format)]() {
            std::optional<response> answer;
            try {
                answer = import_and_store(*state, *request, format);
            } catch (const std::exception& error) {
                answer = problem_response(protocol::error_code::render_failed,
                                          std::string("the model could not be imported: ") +
                                              error.what(),
                                          request->version());
            }
            return std::move(*answer);
        },
        [request](response answer) { request->respond(std::move(answer)); });
}

} // namespace halfway::server::endpoints
