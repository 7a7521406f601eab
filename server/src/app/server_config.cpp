#include <halfway/server/app/server_config.hpp>

#include <algorithm>

namespace halfway::server {

unsigned default_worker_count(unsigned cores) {
    // Measured on this project's 2-core machines (bench/load.py, docs/performance.md): a second
    // worker nearly doubles S1 throughput through the daemon (77 -> 141 requests/s at
    // concurrency 4), since a single llvmpipe context leaves the cores idle while it waits for
    // its rasteriser threads, and parsing and encoding run between its draws. One worker per
    // 2 cores, at least 2, at most 8.
    return std::clamp(cores / 2, 2u, 8u);
}

unsigned rasteriser_threads(unsigned cores, unsigned workers) {
    // Two rasteriser threads per core over all workers: 2 workers x 2 threads beat 2 x 1 on 2
    // cores (141 against 114 requests/s, the same sweep), for the same reason.
    return std::max(1u, 2 * cores / std::max(1u, workers));
}

} // namespace halfway::server
