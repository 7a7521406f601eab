#include <halfway/server/app/server_config.hpp>

#include <algorithm>

namespace halfway::server {

unsigned default_worker_count(unsigned cores) {
    // Chosen by measurement (bench/load.py --sweep; docs/performance.md has the figures): a
    // second worker nearly doubles the throughput of a 2-core machine, since a single llvmpipe
    // context leaves the cores idle while it waits for its rasteriser threads, and parsing and
    // encoding run between its draws. One worker per 2 cores, at least 2, at most 8.
    return std::clamp(cores / 2, 2u, 8u);
}

unsigned rasteriser_threads(unsigned cores, unsigned workers) {
    // Two rasteriser threads per core over all workers: 2 workers of 2 threads beat 2 of 1 on 2
    // cores in the same sweep, for the same reason.
    return std::max(1u, 2 * cores / std::max(1u, workers));
}

} // namespace halfway::server
