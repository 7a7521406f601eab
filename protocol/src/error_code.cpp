#include <halfway/protocol/error_code.hpp>

#include <array>

namespace halfway::protocol {

namespace {

// Ordered as the enum: describe() indexes by the enumerator. too_large is 413 whatever limit
// was passed (RFC 9110: content larger than the server is willing to process), so one code
// always means one status.
constexpr std::array table{
    error_code_info{
        error_code::invalid_json, "invalid_json", "Invalid JSON", 400,
        "The request body is not JSON, or an object in it has the same key twice.",
        "Fix the syntax at the line and column (1-based, in bytes) that detail gives; a JSON "
        "linter shows the same place."},
    error_code_info{error_code::unknown_field, "unknown_field", "Unknown field", 400,
                    "The scene has a field the format does not define, at pointer. Unknown "
                    "fields are refused everywhere, so a typo never passes silently.",
                    "Rename or remove the field; detail names the nearest known field when one "
                    "is close (did you mean ...?). GET /v1/scene.schema.json lists every field."},
    error_code_info{error_code::missing_field, "missing_field", "Missing field", 400,
                    "A required field is absent at pointer (objects at the top, a light's "
                    "position, an explicit mesh's positions...).",
                    "Add the field; docs/scene.md gives every field and its default."},
    error_code_info{error_code::wrong_type, "wrong_type", "Wrong type", 400,
                    "A field has the wrong JSON type at pointer, such as a string where a number "
                    "or an array of four numbers is expected.",
                    "Send the type detail names; integers may be written 512 or 512.0."},
    error_code_info{error_code::invalid_value, "invalid_value", "Invalid value", 400,
                    "A value is outside what the field allows (a negative radius, far <= near, "
                    "an unknown enum), or the HTTP request itself is malformed (no Host, a bad "
                    "chunked body, a bad Halfway-Deadline-Ms).",
                    "Change the value at pointer to one detail allows; for a malformed request, "
                    "fix the client or proxy that sent it."},
    error_code_info{error_code::degenerate_camera, "degenerate_camera", "Degenerate camera", 400,
                    "The camera has no view direction: eye equals at, or up is parallel to "
                    "at - eye.",
                    "Move eye away from at, or choose an up that is not along the view "
                    "direction."},
    error_code_info{error_code::index_out_of_range, "index_out_of_range", "Index out of range", 400,
                    "A face or triangle index of an explicit mesh is not less than its vertex "
                    "count.",
                    "Indices count vertices (three numbers each) from 0; fix the index at "
                    "pointer or add the vertices it names."},
    error_code_info{error_code::too_large, "too_large", "Too large", 413,
                    "A limit was passed: the body, the image size, lights, objects, vertices, "
                    "triangles, JSON depth... (431 with this code: the request headers). detail "
                    "names the limit and its value.",
                    "Stay within the limit (GET /v1/info reports the values in force), or run "
                    "halfwayd with a larger one (docs/limits.md)."},
    error_code_info{error_code::unsupported_media_type, "unsupported_media_type",
                    "Unsupported media type", 415,
                    "The request body is not sent as application/json.",
                    "Send the scene with Content-Type: application/json."},
    error_code_info{error_code::not_acceptable, "not_acceptable", "Not acceptable", 406,
                    "Accept allows none of the image formats the daemon produces.",
                    "Accept one of the media types detail lists (GET /v1/info has them too), or "
                    "send no Accept for PNG."},
    error_code_info{error_code::method_not_allowed, "method_not_allowed", "Method not allowed", 405,
                    "The path exists but does not serve this method.",
                    "Use a method the Allow header lists."},
    error_code_info{error_code::queue_full, "queue_full", "Queue full", 503,
                    "The daemon cannot take the request now: its render queue is full, it is "
                    "shutting down, or it holds as many connections or request bodies as it "
                    "may.",
                    "Retry after the seconds Retry-After gives, with backoff; another replica "
                    "may take it at once."},
    error_code_info{error_code::deadline_exceeded, "deadline_exceeded", "Deadline exceeded", 504,
                    "Queue wait plus render did not end within the request's deadline "
                    "(Halfway-Deadline-Ms, or the deadline_ms limit); the job was cancelled.",
                    "Allow a longer deadline, send a cheaper scene, or retry when the daemon is "
                    "less busy."},
    error_code_info{error_code::not_ready, "not_ready", "Not ready", 409,
                    "The job's image is asked for before the job is done (or, from /readyz, the "
                    "daemon is not ready to render).",
                    "Poll GET /v1/jobs/{id} until its status is done, waiting Retry-After "
                    "seconds between tries."},
    error_code_info{error_code::not_found, "not_found", "Not found", 404,
                    "Nothing is at this path: an unknown path, an unknown or expired job, a "
                    "cancelled job's image, or an unknown error code's page.",
                    "Check the path; a job's result is kept for result_retention_s "
                    "(GET /v1/info), so fetch it sooner or submit it again."},
    error_code_info{error_code::render_failed, "render_failed", "Render failed", 500,
                    "The renderer could not produce the image; detail has its reason.",
                    "Retry once; if it fails again, report it with the scene and the "
                    "X-Request-Id, since a valid scene is meant to render."},
    // The scene is valid but its predicted render cost (renderer/prediction/render_cost.hpp) is
    // past halfwayd's --max-render-cost: 422, the request is understood and refused as it stands.
    error_code_info{error_code::too_costly, "too_costly", "Too costly", 422,
                    "The scene is valid but predicted to cost more than --max-render-cost-ms of "
                    "one worker; detail has the estimate and the limit.",
                    "Send fewer pixels, samples, triangles or lights (GET /v1/info has the cost "
                    "model), or ask the operator for a larger limit."},
    // halfwayd --job-store names a shared store (Redis) that cannot be reached: /v1/jobs cannot
    // be served by this replica now, while /v1/render still is.
    error_code_info{error_code::job_store_unavailable, "job_store_unavailable",
                    "Job store unavailable", 503,
                    "The shared job store (halfwayd --job-store) cannot be reached, so /v1/jobs "
                    "is not served by this replica now; /v1/render still is.",
                    "Retry after Retry-After seconds, or render synchronously with POST "
                    "/v1/render meanwhile."},
    // {"mesh": {"ref": ...}} names a mesh the store does not hold: the client uploads it
    // again, which is why this is its own code and not invalid_value.
    error_code_info{error_code::unknown_mesh, "unknown_mesh", "Unknown mesh", 400,
                    "The scene names a mesh by reference (a mesh object with only ref, "
                    "sha256:..., at pointer) that the daemon's mesh store does not hold: never "
                    "uploaded, deleted, or evicted to make room (it is byte-bounded, least "
                    "recently used first).",
                    "POST the mesh to /v1/meshes again (the same mesh gets the same id) and "
                    "resend the scene, or send the mesh inline."},
    // A model body of POST /v1/meshes that the importer process refused, or that made it pass
    // a bound (time, memory, output) or crash: the model as sent cannot become a mesh. 422:
    // the request is well formed, its content cannot be processed.
    error_code_info{error_code::bad_model, "bad_model", "Bad model", 422,
                    "A model file sent to POST /v1/meshes (OBJ, glTF, GLB, STL, PLY) cannot be "
                    "imported: the importer refused it (detail has its reason), or it was "
                    "stopped by the daemon's time, memory or output bound for one import, or it "
                    "crashed reading the file.",
                    "Check the file with `halfway import FILE` (the same reader, with its own "
                    "bounds), fix or re-export it, or send the mesh as JSON; if a bound stopped "
                    "an honest model, ask the operator (--import-timeout-ms, "
                    "--import-memory-mib, --import-max-output-bytes)."},
};

constexpr bool table_follows_enum() {
    for (std::size_t i = 0; i < table.size(); ++i) {
        if (static_cast<std::size_t>(table[i].code) != i) {
            return false;
        }
    }
    return true;
}
static_assert(table_follows_enum(), "error code table must list the enumerators in order");

} // namespace

const error_code_info& describe(error_code code) {
    return table[static_cast<std::size_t>(code)];
}

std::span<const error_code_info> all_error_codes() {
    return table;
}

std::optional<error_code> error_code_from_name(std::string_view name) {
    for (const auto& info : table) {
        if (info.name == name) {
            return info.code;
        }
    }
    return std::nullopt;
}

} // namespace halfway::protocol
