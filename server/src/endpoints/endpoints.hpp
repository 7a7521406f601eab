#pragma once

// The handlers behind halfway's routes (halfway_routes.cpp holds the table). Each answers
// through its exchange, at once or later on the exchange's executor.

#include <halfway/server/app/app_state.hpp>
#include <halfway/server/http/exchange.hpp>
#include <halfway/server/http/route_table.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace halfway::server::endpoints {

using state_ptr = std::shared_ptr<app_state>;

// What POST /v1/render and POST /v1/jobs both check before anything is queued: the media
// types, the deadline header and the scene.
struct render_request {
    protocol::scene scene;
    renderer::image_format format = renderer::image_format::png;
    std::string etag;
    std::chrono::milliseconds deadline{0};
    double cost_ms = 0;      // predicted, renderer::estimate_render_ms
    std::uint64_t bytes = 0; // of the request body
};
using accepted_handler = std::function<void(render_request)>;
// Checks the headers at once; then parses, validates, hashes and prices the scene on the
// parse pool (never on the I/O thread) and runs `on_accepted` on the exchange's strand. When a
// check fails the request has been answered and `on_accepted` never runs.
void accept_render_request(const state_ptr& state, const exchange_ptr& request,
                           accepted_handler on_accepted);

// render_endpoint.cpp: POST /v1/render.
void render(const state_ptr& state, const exchange_ptr& request);

// jobs_endpoint.cpp: POST /v1/jobs, GET/HEAD/DELETE /v1/jobs/{id}, GET/HEAD .../image.
void post_job(const state_ptr& state, const exchange_ptr& request);
void job(const state_ptr& state, const exchange_ptr& request, std::string_view id);
void job_image(const state_ptr& state, const exchange_ptr& request, std::string_view id);
// The body of GET /v1/jobs/{id} for the job `id`, however the job service keeps it.
nlohmann::json job_status_document(std::string_view id, const job_store::job_view& job);

// meshes_endpoint.cpp: POST /v1/meshes, GET/HEAD/DELETE /v1/meshes/{id}.
void post_mesh(const state_ptr& state, const exchange_ptr& request);
void mesh(const state_ptr& state, const exchange_ptr& request, std::string_view id);
// Why POST /v1/meshes refuses a body of this Content-Type (415, before the body is read), or
// nullopt when it takes it. The one list of the upload's media types.
std::optional<std::string> mesh_media_type_refusal(const app_state& state,
                                                   std::string_view content_type);
// Keeps a parsed mesh (a JSON body's, or what the importer made of a model file) in the mesh
// store and makes the answer: 201 with its facts and Location, 200 when the store held it
// already, 413 too_large when it is past the store's whole budget.
response store_mesh(app_state& state, protocol::explicit_mesh shape, unsigned version);

// operations_endpoint.cpp
void healthz(const exchange_ptr& request);
void readyz(const state_ptr& state, const exchange_ptr& request);
void info(const state_ptr& state, const exchange_ptr& request);
void metrics(const state_ptr& state, const exchange_ptr& request);
void openapi(const exchange_ptr& request);
void scene_schema(const exchange_ptr& request);
void default_scene(const exchange_ptr& request);
// GET/HEAD /errors/{code}: the page of a problem's type URI (error_pages.hpp), 404 for an
// unknown code.
void error_page(const exchange_ptr& request, std::string_view code);

// mesh_import.cpp: POST /v1/meshes with a model body of `format` (the importer's "obj", "glb",
// ...: model_format_of_media_type): imported in a process of its own on an importer thread,
// then stored as store_mesh stores a JSON mesh; 422 bad_model when the importer refuses the
// model or a bound stops it. Only when importer_configured().
void post_model_mesh(const state_ptr& state, const exchange_ptr& request, std::string_view format);
bool importer_configured(const app_state& state);

// static_endpoint.cpp: a file of --static for GET and HEAD, else 404. Labels the request.
void static_file_or_not_found(const state_ptr& state, const exchange_ptr& request);

} // namespace halfway::server::endpoints
