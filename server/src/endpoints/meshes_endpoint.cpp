#include "endpoints/endpoints.hpp"

#include <halfway/protocol/mesh_store.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/server/http/http_negotiation.hpp>
#include <halfway/server/http/pool_then_strand.hpp>
#include <halfway/server/http/responses.hpp>
#include <halfway/server/meshes/model_import_process.hpp>

#include <exception>
#include <string>

namespace halfway::server::endpoints {

namespace {

constexpr std::string_view meshes_prefix = "/v1/meshes/";

// The body types POST /v1/meshes takes today, for the 415's detail.
constexpr std::string_view supported_mesh_types =
    "application/json (the scene's explicit mesh: positions and faces or triangles)";
// And the model files the importer reads (docs/import.md, "As a mesh upload").
constexpr std::string_view supported_model_types =
    "model/obj, model/gltf-binary, model/gltf+json, model/stl or application/ply (a model file)";

std::string location_of(std::string_view id) {
    return std::string(meshes_prefix) + std::string(id);
}

response no_such_mesh(std::string_view id, unsigned version) {
    return problem_response(protocol::error_code::not_found,
                            protocol::mesh_store::well_formed(id)
                                ? "no mesh " + std::string(id) +
                                      " (never uploaded, deleted, or evicted)"
                                : "no mesh " + std::string(id.substr(0, 80)) +
                                      ": a mesh id is \"sha256:\" and 64 lower-case hex digits",
                            version);
}

nlohmann::json facts_json(std::string_view id, const protocol::explicit_mesh& shape) {
    const auto facts = protocol::facts_of(shape);
    const auto triple = [](const glm::dvec3& v) {
        return nlohmann::json::array({v.x, v.y, v.z});
    };
    return {{"id", id},
            {"vertices", facts.vertices},
            {"faces", facts.faces},
            {"triangles", facts.triangles},
            {"bounds", {{"min", triple(facts.low)}, {"max", triple(facts.high)}}},
            {"bytes", protocol::mesh_store::charge(shape)}};
}

// JSON bodies: parsed on the parse pool (a mesh can be megabytes), answered on the strand.
void post_json_mesh(const state_ptr& state, const exchange_ptr& request) {
    auto pending = std::make_shared<in_flight_token>(state->parses_pending);
    on_pool_then_strand(
        state->parsers, request->executor(),
        [state, request, pending = std::move(pending)]() mutable {
            const auto version = request->version();
            std::optional<response> answer;
            try {
                auto parsed = protocol::parse_mesh(request->message().body(), state->config.limits);
                answer = parsed.value ? store_mesh(*state, std::move(*parsed.value), version)
                                      : problem_response(parsed.faults, version);
            } catch (const std::exception& error) {
                // std::bad_alloc and the like: this request fails, nobody else.
                answer = problem_response(
                    protocol::error_code::render_failed,
                    std::string("the mesh could not be stored: ") + error.what(), version);
            }
            pending.reset();
            return std::move(*answer);
        },
        [request](response answer) { request->respond(std::move(answer)); });
}

} // namespace

std::optional<std::string> mesh_media_type_refusal(const app_state& state,
                                                   std::string_view content_type) {
    // Model files come through the importer subprocess (mesh_import.cpp), which hands its mesh
    // to store_mesh; a daemon without an importer takes JSON meshes only.
    if (is_json_media_type(content_type)) {
        return std::nullopt;
    }
    const bool imports = importer_configured(state);
    if (model_format_of_media_type(content_type)) {
        if (imports) {
            return std::nullopt;
        }
        return "this daemon has no model importer (no --importer, and no halfway-import-worker "
               "next to halfwayd or in ../tools/): send the mesh as " +
               std::string(supported_mesh_types);
    }
    return "a mesh is sent as " + std::string(supported_mesh_types) +
           (imports ? " or as " + std::string(supported_model_types) : std::string()) +
           "; got Content-Type '" + std::string(content_type.substr(0, 80)) + "'";
}

response store_mesh(app_state& state, protocol::explicit_mesh shape, unsigned version) {
    const std::uint64_t charged = protocol::mesh_store::charge(shape);
    auto stored = state.uploaded_meshes.put(std::move(shape));
    if (!stored.kept) {
        return problem_response(protocol::error_code::too_large,
                                "the mesh is charged " + std::to_string(charged) +
                                    " bytes, past the whole mesh store (--mesh-store-bytes " +
                                    std::to_string(state.uploaded_meshes.budget_bytes()) + ")",
                                version);
    }
    auto answer = json_response(stored.created ? http::status::created : http::status::ok,
                                facts_json(stored.id, *stored.mesh), version);
    answer.set(http::field::location, location_of(stored.id));
    return answer;
}

void post_mesh(const state_ptr& state, const exchange_ptr& request) {
    const auto content_type = request->message()[http::field::content_type];
    if (const auto refusal = mesh_media_type_refusal(*state, content_type)) {
        request->respond(problem_response(protocol::error_code::unsupported_media_type, *refusal,
                                          request->version()));
        return;
    }
    if (const auto format = model_format_of_media_type(content_type)) {
        post_model_mesh(state, request, *format);
        return;
    }
    post_json_mesh(state, request);
}

void mesh(const state_ptr& state, const exchange_ptr& request, std::string_view id) {
    const auto version = request->version();
    // A malformed id is never a key: 404 without a lookup, as for /v1/jobs/{id}.
    if (!protocol::mesh_store::well_formed(id)) {
        request->respond(no_such_mesh(id, version));
        return;
    }
    // On the parse pool: with a shared store, a lookup this replica misses and every DELETE
    // make a round trip to it (mesh_library.hpp).
    auto pending = std::make_shared<in_flight_token>(state->parses_pending);
    on_pool_then_strand(
        state->parsers, request->executor(),
        [state, request, key = std::string(id), version, pending = std::move(pending)]() mutable {
            std::optional<response> answer;
            if (request->method() == http::verb::delete_) {
                answer = state->uploaded_meshes.erase(key)
                             ? response{http::status::no_content, version}
                             : no_such_mesh(key, version);
            } else {
                const auto found = state->uploaded_meshes.resolve(key);
                answer = found ? json_response(http::status::ok, facts_json(key, *found), version)
                               : no_such_mesh(key, version);
            }
            pending.reset();
            return std::move(*answer);
        },
        [request](response answer) { request->respond(std::move(answer)); });
}

} // namespace halfway::server::endpoints
