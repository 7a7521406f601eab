#include <halfway/server/server_config.hpp>

#include <algorithm>

namespace halfway::server {

unsigned default_worker_count(unsigned cores) {
    // One worker per 4 cores, at least one, at most 8: each llvmpipe context already spreads
    // its rasterisation over several threads (see rasteriser_threads).
    return std::clamp(cores / 4, 1u, 8u);
}

unsigned rasteriser_threads(unsigned cores, unsigned workers) {
    return std::max(1u, cores / std::max(1u, workers));
}

} // namespace halfway::server
