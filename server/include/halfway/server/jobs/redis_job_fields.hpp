#pragma once

#include <halfway/server/jobs/job_store.hpp>
#include <halfway/server/jobs/job_ticket.hpp>
#include <halfway/server/jobs/render_job.hpp>

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace halfway::server {

// What the shared job store keeps in Redis, and how (docs/scaling.md, "The shared job store").
// Pure functions, tested without a Redis server.
namespace redis_jobs {

// The key layout. Every key starts with `prefix` ("halfway"); the DB of the URL separates
// deployments that share a server.
struct keys {
    explicit keys(std::string prefix = "halfway");
    std::string stream;        // PREFIX:jobs, the stream every replica consumes
    std::string group;         // "renderers", its consumer group (a consumer per --instance)
    std::string stream_bytes;  // PREFIX:jobs:bytes, scene bytes of the stream's entries
    std::string results;       // PREFIX:results, ended jobs by end time (ms), a sorted set
    std::string results_bytes; // PREFIX:results:bytes, what ended jobs are charged
    std::string charges;       // PREFIX:results:charges, each ended job's charge (a hash)
    std::string job_prefix;    // PREFIX:job:, followed by the id: a job's record (a hash)
    std::string job(std::string_view id) const { return job_prefix + std::string(id); }
    // PREFIX:mesh:, followed by a mesh id (sha256:...): an uploaded mesh's canonical JSON (a
    // string, TTL --shared-mesh-ttl-ms, renewed by every upload and every read)
    std::string mesh_prefix;
    std::string mesh(std::string_view id) const { return mesh_prefix + std::string(id); }
};

// A job id as POST /v1/jobs makes them: 32 lower-case hex digits. Anything else is 404 without
// a round trip (and never becomes part of a key).
bool is_job_id(std::string_view id);

// The record's `status` field: job_phase_table's `stored` spelling (job_ticket.hpp), and back.
std::string_view status_field(job_phase phase);
std::optional<job_phase> phase_from_status_field(std::string_view text);

// The fields an ended job's record gets from its worker's outcome (the image among them when
// done), as the finish script writes them.
std::vector<std::pair<std::string, std::string>> finished_fields(job_phase phase,
                                                                 const job_outcome& outcome);
// The fields GET reads, in order; `with_image` adds "image" last.
std::span<const std::string_view> view_fields(bool with_image);
// A job_view from the values of view_fields (nullopt: the field is not set). Throws redis_error
// for a record that is not one this code writes.
job_store::job_view decode_view(std::string id, std::span<const std::optional<std::string>> values);

} // namespace redis_jobs

} // namespace halfway::server
