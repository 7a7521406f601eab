#include <halfway/server/app/app_state.hpp>
#include <halfway/server/jobs/local_job_service.hpp>
#include <halfway/server/jobs/redis_job_service.hpp>
#include <halfway/server/ops/build_info.hpp>

#include <algorithm>
#include <cstdio>
#include <random>
#include <unistd.h>

namespace halfway::server {

namespace {

// What no setting sets: the transport's body limit is the protocol's max_body_bytes, and its
// Server header names this build.
server_config completed(server_config config) {
    config.transport.max_body_bytes = config.limits.max_body_bytes;
    config.transport.server_header = "halfwayd/" + std::string(daemon_version());
    return config;
}

std::string instance_name(const server_config& config) {
    if (!config.instance.empty()) {
        return config.instance;
    }
    char host[256] = {};
    if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') {
        std::snprintf(host, sizeof host, "halfwayd");
    }
    return std::string(host) + "-" + std::to_string(::getpid());
}

} // namespace

app_state::app_state(server_config configuration)
    : config(completed(std::move(configuration))), instance(instance_name(config)),
      results(config.result_cache_bytes), meshes(config.mesh_cache_bytes),
      uploaded_meshes(config.mesh_store_bytes, config.limits),
      queue(job_queue::bounds{.jobs = config.limits.queue_capacity,
                              .cost_ms = config.max_queued_cost_ms,
                              .bytes = config.max_queued_bytes}),
      workers(queue, config.workers, config.worker, metrics),
      importers(std::max(1u, config.import_concurrency)),
      parsers(std::max(1u, config.parse_threads)) {
    std::random_device entropy;
    char prefix[9];
    std::snprintf(prefix, sizeof prefix, "%08x", static_cast<unsigned>(entropy()));
    id_prefix_ = prefix;
    const job_store::budget retention{.retention =
                                          std::chrono::seconds(config.limits.result_retention_s),
                                      .bytes = config.limits.result_retention_bytes};
    if (config.job_store.empty()) {
        jobs = std::make_unique<local_job_service>(retention, queue, metrics, renders_in_flight,
                                                   draining);
    } else {
        jobs = std::make_unique<redis_job_service>(
            redis_job_dependencies{.settings = {.url = config.job_store,
                                                .timeout = config.job_store_timeout,
                                                .claim_after = config.claim_after,
                                                .max_deliveries = config.max_deliveries,
                                                .stream_max_length = config.job_stream_max_length,
                                                .stream_max_bytes = config.job_stream_max_bytes,
                                                .shared_mesh_ttl = config.shared_mesh_ttl,
                                                .parse_threads = config.parse_threads,
                                                .retention = retention},
                                   .instance = instance,
                                   .queue = queue,
                                   .workers = workers,
                                   .metrics = metrics,
                                   .parsers = parsers,
                                   .scenes = scenes(),
                                   .draining = draining,
                                   .in_flight = renders_in_flight});
    }
    uploaded_meshes.share_through(jobs.get());
}

app_state::~app_state() {
    // First: the shared store's thread pushes into the queue and posts to the parsers.
    jobs->stop();
    // Before the members go: the workers' destructor joins threads that wait in pop() until
    // the queue is closed (a daemon that fails to bind ends here without any drain).
    queue.close();
}

std::string app_state::next_request_id() {
    return id_prefix_ + "-" + std::to_string(++id_counter_);
}

bool app_state::ready() const {
    return !draining.load() && workers.ready_count() == workers.size() && !queue.full() &&
           !jobs->unavailable_reason();
}

} // namespace halfway::server
