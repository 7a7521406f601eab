#include "ops/sanitizer_build.hpp"

#include <halfway/server/ops/build_info.hpp>
#include <halfway/server/ops/metrics.hpp>

#include <charconv>
#include <filesystem>
#include <fstream>
#include <iterator>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <sstream>
#include <sys/resource.h>
#include <unistd.h>
#include <vector>

namespace halfway::server {

namespace {

// The shortest text that reads back as the same double ("2.5", "10000"), which Prometheus
// parses as a float.
std::string number_text(double value) {
    std::array<char, 64> text{};
    const auto result = std::to_chars(text.data(), text.data() + text.size(), value);
    return std::string(text.data(), result.ptr);
}

void write_header(std::string& out, std::string_view name, std::string_view type,
                  std::string_view help) {
    out.append("# HELP ").append(name).append(" ").append(help).append("\n");
    out.append("# TYPE ").append(name).append(" ").append(type).append("\n");
}

void write_sample(std::string& out, std::string_view name, std::string_view labels,
                  std::string_view value) {
    out.append(name);
    if (!labels.empty()) {
        out.append("{").append(labels).append("}");
    }
    out.append(" ").append(value).append("\n");
}

// A metric of one unlabelled sample: its HELP and TYPE lines, then the sample.
void write_single(std::string& out, std::string_view name, std::string_view type,
                  std::string_view help, std::string_view value) {
    write_header(out, name, type, help);
    write_sample(out, name, "", value);
}

// The cache="NAME" label of halfway_cache_hits_total and halfway_cache_misses_total.
std::string cache_label(std::string_view name) {
    return "cache=\"" + std::string(name) + "\"";
}

// A label value in the exposition format: backslash, double quote and newline escaped.
std::string escape_label(std::string_view value) {
    std::string escaped;
    for (const char c : value) {
        if (c == '\\' || c == '"') {
            escaped += '\\';
            escaped += c;
        } else if (c == '\n') {
            escaped += "\\n";
        } else {
            escaped += c;
        }
    }
    return escaped;
}

std::string compiler_text() {
#if defined(__clang__)
    return "clang " __clang_version__;
#elif defined(__GNUC__)
    return "gcc " __VERSION__;
#else
    return "unknown";
#endif
}

std::string file_text(const char* path) {
    std::ifstream file(path);
    return {std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
}

// The fields of /proc/self/stat after "pid (comm)" (comm may hold spaces and parentheses, so
// the fields start after the last ')'): fields[0] is field 3 of proc(5), the state.
std::vector<std::string> stat_fields_after_comm(const std::string& stat) {
    const auto end_of_comm = stat.rfind(')');
    if (end_of_comm == std::string::npos) {
        return {};
    }
    std::istringstream rest(stat.substr(end_of_comm + 1));
    return {std::istream_iterator<std::string>(rest), std::istream_iterator<std::string>()};
}

// What glibc's malloc has handed out and what it holds from the system for that, all arenas
// together: RSS alone cannot tell memory still in use from freed memory the allocator keeps
// (fragmentation), which is what an operator, or the soak, needs to know to call growth a leak.
void append_heap_exposition(std::string& out) {
#if defined(__GLIBC__)
    if constexpr (allocator_is_glibc_malloc) {
        const struct mallinfo2 heap = mallinfo2();
        write_single(out, "halfway_heap_in_use_bytes", "gauge",
                     "Bytes allocated by malloc and not freed (glibc mallinfo2: uordblks + "
                     "hblkhd).",
                     std::to_string(heap.uordblks + heap.hblkhd));
        write_single(out, "halfway_heap_held_bytes", "gauge",
                     "Bytes malloc holds from the system, in use or free (glibc mallinfo2: "
                     "arena + hblkhd).",
                     std::to_string(heap.arena + heap.hblkhd));
    }
#else
    (void)out;
#endif
}

} // namespace

std::string process_exposition() {
    const auto fields = stat_fields_after_comm(file_text("/proc/self/stat"));
    // proc(5) numbers the fields from 1; fields[0] is field 3.
    const auto field = [&fields](std::size_t number) {
        return std::stod(fields.at(number - 3));
    };
    if (fields.size() < 22) {
        return {};
    }
    const double ticks_per_second = static_cast<double>(sysconf(_SC_CLK_TCK));
    const double page_bytes = static_cast<double>(sysconf(_SC_PAGESIZE));
    std::string out;
    write_single(out, "process_cpu_seconds_total", "counter",
                 "Total user and system CPU time spent in seconds.",
                 number_text((field(14) + field(15)) / ticks_per_second));
    write_single(out, "process_virtual_memory_bytes", "gauge", "Virtual memory size in bytes.",
                 number_text(field(23)));
    write_single(out, "process_resident_memory_bytes", "gauge", "Resident memory size in bytes.",
                 number_text(field(24) * page_bytes));
    // The boot time, to which the process's start (in clock ticks since boot) is relative.
    std::istringstream machine_stat(file_text("/proc/stat"));
    for (std::string line; std::getline(machine_stat, line);) {
        if (line.starts_with("btime ")) {
            write_single(out, "process_start_time_seconds", "gauge",
                         "Start time of the process since unix epoch in seconds.",
                         number_text(std::stod(line.substr(6)) + field(22) / ticks_per_second));
            break;
        }
    }
    write_single(out, "process_threads", "gauge", "Number of OS threads in the process.",
                 number_text(field(20)));
    std::error_code error;
    std::size_t open_fds = 0;
    // As the client libraries count: the listing's own descriptor included.
    for (std::filesystem::directory_iterator entry("/proc/self/fd", error), end;
         !error && entry != end; entry.increment(error)) {
        ++open_fds;
    }
    if (!error) {
        write_single(out, "process_open_fds", "gauge", "Number of open file descriptors.",
                     std::to_string(open_fds));
    }
    rlimit descriptors{};
    if (getrlimit(RLIMIT_NOFILE, &descriptors) == 0) {
        write_single(out, "process_max_fds", "gauge", "Maximum number of open file descriptors.",
                     descriptors.rlim_cur == RLIM_INFINITY
                         ? std::string("+Inf")
                         : std::to_string(static_cast<std::uint64_t>(descriptors.rlim_cur)));
    }
    append_heap_exposition(out);
    return out;
}

void metrics_registry::histogram::observe_ms(double ms) {
    const double seconds = ms / 1000.0;
    std::size_t bucket = 0;
    while (bucket < bucket_bounds_seconds.size() && seconds > bucket_bounds_seconds[bucket]) {
        ++bucket;
    }
    ++counts[bucket];
    sum += seconds;
    ++count;
}

void metrics_registry::count_request(std::string_view route, unsigned code, double ms) {
    const std::lock_guard lock(mutex_);
    ++requests_[{std::string(route), code}];
    auto found = request_by_route_.find(route);
    if (found == request_by_route_.end()) {
        found = request_by_route_.emplace(std::string(route), histogram{}).first;
    }
    found->second.observe_ms(ms);
}

void metrics_registry::count_rejected() {
    const std::lock_guard lock(mutex_);
    ++jobs_rejected_;
}

void metrics_registry::observe_queue_wait(double ms) {
    const std::lock_guard lock(mutex_);
    queue_wait_.observe_ms(ms);
}

void metrics_registry::count_finished(const finished_job& job) {
    const std::lock_guard lock(mutex_);
    switch (job.end) {
    case finished_job::ending::deadline_exceeded:
        ++jobs_deadline_exceeded_;
        break;
    case finished_job::ending::failed:
        ++jobs_failed_;
        break;
    case finished_job::ending::done:
        ++jobs_done_;
        render_.observe_ms(job.render_ms);
        encode_.observe_ms(job.encode_ms);
        break;
    }
    geometry_cache_hits_ += job.geometry_cache_hits;
    geometry_cache_misses_ += job.geometry_cache_misses;
    if (job.program_cache_hit) {
        ++(*job.program_cache_hit ? program_cache_hits_ : program_cache_misses_);
    }
}

void metrics_registry::count_deadline_exceeded() {
    const std::lock_guard lock(mutex_);
    ++jobs_deadline_exceeded_;
}

void metrics_registry::count_cancelled(cancel_reason reason) {
    const std::lock_guard lock(mutex_);
    switch (reason) {
    case cancel_reason::disconnect:
        ++jobs_cancelled_disconnect_;
        break;
    case cancel_reason::deleted:
        ++jobs_cancelled_deleted_;
        break;
    case cancel_reason::shutdown:
        ++jobs_cancelled_shutdown_;
        break;
    }
}

void metrics_registry::count_worker_restart() {
    const std::lock_guard lock(mutex_);
    ++worker_restarts_;
}

void metrics_registry::count_worker_hung() {
    const std::lock_guard lock(mutex_);
    ++worker_hangs_;
}

void metrics_registry::count_render_stopped() {
    const std::lock_guard lock(mutex_);
    ++renders_stopped_;
}

void metrics_registry::count_worker_fault(fault_stage stage) {
    const std::lock_guard lock(mutex_);
    ++worker_faults_.at(static_cast<std::size_t>(stage));
}

void metrics_registry::count_canary(bool passed) {
    const std::lock_guard lock(mutex_);
    ++(passed ? canaries_passed_ : canaries_failed_);
}

void metrics_registry::count_result_cache(bool hit) {
    const std::lock_guard lock(mutex_);
    ++(hit ? result_cache_hits_ : result_cache_misses_);
}

void metrics_registry::add_connections(int change) {
    const std::lock_guard lock(mutex_);
    connections_ += change;
}

void metrics_registry::count_single_flight(bool joined) {
    std::lock_guard lock(mutex_);
    ++(joined ? flight_joins_ : flight_leads_);
}

void metrics_registry::count_job_claimed() {
    std::lock_guard lock(mutex_);
    ++jobs_claimed_;
}

void metrics_registry::count_deliveries_exhausted() {
    std::lock_guard lock(mutex_);
    ++deliveries_exhausted_;
}

void metrics_registry::observe_model_import(import_outcome outcome, double ms) {
    std::lock_guard lock(mutex_);
    ++model_imports_.at(static_cast<std::size_t>(outcome));
    model_import_.observe_ms(ms);
}

void metrics_registry::observe_job_store_round_trip(double ms, bool ok) {
    std::lock_guard lock(mutex_);
    job_store_round_trip_.observe_ms(ms);
    if (!ok) {
        ++job_store_errors_;
    }
}

void metrics_registry::write_histogram_samples(std::string& out, std::string_view name,
                                               std::string_view labels, const histogram& values) {
    const std::string bucket_name = std::string(name) + "_bucket";
    const std::string bucket_labels = labels.empty() ? "" : std::string(labels) + ",";
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < values.counts.size(); ++i) {
        cumulative += values.counts[i];
        const std::string bound =
            i < bucket_bounds_seconds.size() ? number_text(bucket_bounds_seconds[i]) : "+Inf";
        write_sample(out, bucket_name, bucket_labels + "le=\"" + bound + "\"",
                     std::to_string(cumulative));
    }
    write_sample(out, std::string(name) + "_sum", labels, number_text(values.sum));
    write_sample(out, std::string(name) + "_count", labels, std::to_string(values.count));
}

void metrics_registry::write_histogram(std::string& out, std::string_view name,
                                       std::string_view help, const histogram& values) {
    write_header(out, name, "histogram", help);
    write_histogram_samples(out, name, "", values);
}

void metrics_registry::write_request_counts(std::string& out) const {
    write_header(out, "halfway_http_requests_total", "counter",
                 "HTTP requests answered, by route template (other: no route) and status code.");
    for (const auto& [key, count] : requests_) {
        write_sample(out, "halfway_http_requests_total",
                     "route=\"" + escape_label(key.first) + "\",code=\"" +
                         std::to_string(key.second) + "\"",
                     std::to_string(count));
    }
}

void metrics_registry::write_job_counts(std::string& out) const {
    write_header(out, "halfway_jobs_total", "counter",
                 "Render jobs by final status (rejected: refused by a full or closed queue).");
    write_sample(out, "halfway_jobs_total", "status=\"done\"", std::to_string(jobs_done_));
    write_sample(out, "halfway_jobs_total", "status=\"failed\"", std::to_string(jobs_failed_));
    write_sample(out, "halfway_jobs_total", "status=\"rejected\"", std::to_string(jobs_rejected_));
    write_sample(out, "halfway_jobs_total", "status=\"cancelled\"",
                 std::to_string(jobs_cancelled_disconnect_ + jobs_cancelled_deleted_ +
                                jobs_cancelled_shutdown_));
    write_sample(out, "halfway_jobs_total", "status=\"deadline_exceeded\"",
                 std::to_string(jobs_deadline_exceeded_));
    write_header(out, "halfway_jobs_cancelled_total", "counter",
                 "Jobs cancelled while queued or running, by why: disconnect (a /v1/render "
                 "client went away), delete (DELETE /v1/jobs/{id}), shutdown (a queued "
                 "/v1/jobs job when SIGTERM came).");
    write_sample(out, "halfway_jobs_cancelled_total", "reason=\"disconnect\"",
                 std::to_string(jobs_cancelled_disconnect_));
    write_sample(out, "halfway_jobs_cancelled_total", "reason=\"delete\"",
                 std::to_string(jobs_cancelled_deleted_));
    write_sample(out, "halfway_jobs_cancelled_total", "reason=\"shutdown\"",
                 std::to_string(jobs_cancelled_shutdown_));
}

void metrics_registry::write_worker_counts(std::string& out) const {
    write_single(out, "halfway_worker_restarts_total", "counter",
                 "Render workers whose GL context was destroyed and created anew (context "
                 "lost, failed canary).",
                 std::to_string(worker_restarts_));
    write_single(out, "halfway_worker_hangs_total", "counter",
                 "Render workers whose render ran past --render-timeout-ms: each was marked not "
                 "ready, its job failed, and a new thread with a new context took its place.",
                 std::to_string(worker_hangs_));
    write_single(out, "halfway_renders_stopped_total", "counter",
                 "Renders stopped part-way because their job ended meanwhile (deadline, client "
                 "gone, DELETE); the worker went on to the next job.",
                 std::to_string(renders_stopped_));
    write_header(out, "halfway_worker_faults_total", "counter",
                 "Exceptions a worker caught while handling a job, by stage (render, encode, "
                 "complete); each failed its job with render_failed and the worker went on.");
    const std::array<const char*, 3> stages{"render", "encode", "complete"};
    for (std::size_t i = 0; i < stages.size(); ++i) {
        write_sample(out, "halfway_worker_faults_total", std::string("stage=\"") + stages[i] + "\"",
                     std::to_string(worker_faults_[i]));
    }
    write_header(out, "halfway_canary_renders_total", "counter",
                 "Canary renders that check each worker's output, by result.");
    write_sample(out, "halfway_canary_renders_total", "result=\"pass\"",
                 std::to_string(canaries_passed_));
    write_sample(out, "halfway_canary_renders_total", "result=\"fail\"",
                 std::to_string(canaries_failed_));
}

void metrics_registry::write_durations(std::string& out) const {
    write_histogram(out, "halfway_queue_wait_seconds",
                    "Time a job waited in the queue before a worker took it.", queue_wait_);
    write_histogram(out, "halfway_render_seconds", "Render and read-back time of done jobs.",
                    render_);
    write_histogram(out, "halfway_encode_seconds", "Image encoding time of done jobs.", encode_);
    write_header(out, "halfway_http_request_duration_seconds", "histogram",
                 "Time from a request's headers to its answer being queued for writing, by "
                 "route template (other: no route, and every 404).");
    for (const auto& [route, values] : request_by_route_) {
        write_histogram_samples(out, "halfway_http_request_duration_seconds",
                                "route=\"" + escape_label(route) + "\"", values);
    }
}

void metrics_registry::write_identity(std::string& out, const metrics_gauges& gauges) const {
    write_header(out, "halfway_build_info", "gauge",
                 "The daemon's build: its version, the renderer version in every ETag and the "
                 "compiler; always 1.");
    write_sample(out, "halfway_build_info",
                 "version=\"" + escape_label(daemon_version()) + "\",renderer_version=\"" +
                     escape_label(renderer_version()) + "\",compiler=\"" +
                     escape_label(compiler_text()) + "\"",
                 "1");
    write_header(out, "halfway_instance_info", "gauge",
                 "This replica (--instance) and where its /v1/jobs live (job_store: memory or "
                 "redis); always 1.");
    write_sample(out, "halfway_instance_info",
                 "instance=\"" + escape_label(gauges.instance) + "\",job_store=\"" +
                     escape_label(gauges.job_store) + "\"",
                 "1");
}

void metrics_registry::write_shared_store(std::string& out, const metrics_gauges& gauges) const {
    write_single(out, "halfway_jobs_claimed_total", "counter",
                 "Jobs this replica claimed from another replica that held them past "
                 "--claim-after-ms without renewing its claim (it died or stalled).",
                 std::to_string(jobs_claimed_));
    write_single(out, "halfway_jobs_deliveries_exhausted_total", "counter",
                 "Jobs this replica failed instead of rendering: handed to renderers "
                 "--max-deliveries times already, none of which finished them.",
                 std::to_string(deliveries_exhausted_));
    write_header(out, "halfway_model_imports_total", "counter",
                 "Model bodies of POST /v1/meshes read by the importer process, by outcome: "
                 "imported, refused (the importer's reason), stopped (a time, memory or output "
                 "bound, or a crash), not_started (the program could not be run).");
    constexpr std::array<std::string_view, 4> import_outcomes{"imported", "refused", "stopped",
                                                              "not_started"};
    for (std::size_t i = 0; i < import_outcomes.size(); ++i) {
        write_sample(out, "halfway_model_imports_total",
                     "outcome=\"" + std::string(import_outcomes[i]) + "\"",
                     std::to_string(model_imports_[i]));
    }
    write_histogram(out, "halfway_model_import_seconds",
                    "Wall time of each importer process, from its start to its end.",
                    model_import_);
    write_single(out, "halfway_job_store_errors_total", "counter",
                 "Round trips to the shared job store that failed (refused, reset, timed out).",
                 std::to_string(job_store_errors_));
    write_histogram(out, "halfway_job_store_round_trip_seconds",
                    "Round trips to the shared job store (a command or a pipeline).",
                    job_store_round_trip_);
    if (gauges.job_store_up) {
        write_single(out, "halfway_job_store_up", "gauge",
                     "1 while the shared job store can be reached, else 0.",
                     *gauges.job_store_up ? "1" : "0");
    }
    if (gauges.job_stream_length) {
        write_single(out, "halfway_job_stream_length", "gauge",
                     "Jobs queued or running over every replica (the shared stream's length), "
                     "as last sampled (once a second).",
                     std::to_string(*gauges.job_stream_length));
    }
}

void metrics_registry::write_load_gauges(std::string& out, const metrics_gauges& gauges) const {
    write_single(out, "halfway_connections", "gauge",
                 "Client connections being served (those refused past --max-connections not "
                 "included).",
                 std::to_string(connections_));
    write_single(out, "halfway_queue_depth", "gauge", "Jobs waiting in the queue.",
                 std::to_string(gauges.queue_depth));
    write_single(out, "halfway_busy_workers", "gauge", "Render workers running a job.",
                 std::to_string(gauges.busy_workers));
    write_single(out, "halfway_ready_workers", "gauge",
                 "Render workers whose context passed its last canary.",
                 std::to_string(gauges.ready_workers));
    write_single(out, "halfway_result_store_bytes", "gauge",
                 "Bytes charged by ended /v1/jobs jobs (images plus a fixed overhead each).",
                 std::to_string(gauges.result_store_bytes));
    write_single(out, "halfway_stored_jobs", "gauge", "/v1/jobs records, live and ended.",
                 std::to_string(gauges.stored_jobs));
}

std::array<metrics_registry::cache_count, 5>
metrics_registry::cache_counts(const metrics_gauges& gauges) const {
    return {{{"program", program_cache_hits_, program_cache_misses_},
             {"result", result_cache_hits_, result_cache_misses_},
             {"flight", flight_joins_, flight_leads_},
             {"mesh", gauges.mesh_cache_hits, gauges.mesh_cache_misses},
             {"geometry", geometry_cache_hits_, geometry_cache_misses_}}};
}

void metrics_registry::write_cache_figures(std::string& out, const metrics_gauges& gauges) const {
    write_single(out, "halfway_result_cache_bytes", "gauge",
                 "Bytes charged by the /v1/render result cache (images, keys, overhead).",
                 std::to_string(gauges.result_cache_bytes));

    write_single(out, "halfway_mesh_cache_bytes", "gauge",
                 "Bytes charged by the parsed-mesh cache (mesh text, arrays, overhead).",
                 std::to_string(gauges.mesh_cache_bytes));
    write_single(out, "halfway_geometry_cache_bytes", "gauge",
                 "Bytes charged by the workers' uploaded-geometry caches, all workers together.",
                 std::to_string(gauges.geometry_cache_bytes));

    write_single(out, "halfway_mesh_store_bytes", "gauge",
                 "Bytes charged by the meshes POST /v1/meshes stored (arrays plus a fixed "
                 "overhead each), at most --mesh-store-bytes.",
                 std::to_string(gauges.mesh_store_bytes));
    write_single(out, "halfway_mesh_store_entries", "gauge", "Meshes in the mesh store.",
                 std::to_string(gauges.mesh_store_entries));
    write_single(out, "halfway_mesh_store_hits_total", "counter",
                 "Mesh lookups (a scene's {\"ref\"}, GET /v1/meshes/{id}) that found the mesh.",
                 std::to_string(gauges.mesh_store_hits));
    write_single(out, "halfway_mesh_store_misses_total", "counter",
                 "Mesh lookups that did not find the mesh (unknown_mesh, or 404).",
                 std::to_string(gauges.mesh_store_misses));
    write_single(out, "halfway_mesh_store_evictions_total", "counter",
                 "Meshes pushed out of the mesh store, least recently used first, to make room.",
                 std::to_string(gauges.mesh_store_evictions));

    write_header(out, "halfway_cache_hits_total", "counter",
                 "Cache hits; program: a render found its shader program compiled; result: a "
                 "/v1/render answered from the result cache; flight: a /v1/render that joined "
                 "an identical render in flight; mesh: an explicit mesh "
                 "taken parsed from the mesh cache; geometry: an object drawn from geometry "
                 "its worker had uploaded.");
    const auto caches = cache_counts(gauges);
    for (const auto& cache : caches) {
        write_sample(out, "halfway_cache_hits_total", cache_label(cache.name),
                     std::to_string(cache.hits));
    }
    write_header(out, "halfway_cache_misses_total", "counter",
                 "Cache misses; program: a render had to compile its shader program; result: a "
                 "/v1/render had to be rendered; flight: a /v1/render that led its own render; "
                 "mesh: an explicit "
                 "mesh of at least 64 KiB of text parsed; geometry: an object's mesh built and "
                 "uploaded.");
    for (const auto& cache : caches) {
        write_sample(out, "halfway_cache_misses_total", cache_label(cache.name),
                     std::to_string(cache.misses));
    }
}

std::string metrics_registry::exposition(const metrics_gauges& gauges) const {
    std::string out;
    const std::lock_guard lock(mutex_);
    write_request_counts(out);
    write_job_counts(out);
    write_worker_counts(out);
    write_durations(out);
    write_identity(out, gauges);
    write_shared_store(out, gauges);
    write_load_gauges(out, gauges);
    write_cache_figures(out, gauges);
    out += process_exposition();
    return out;
}

} // namespace halfway::server
