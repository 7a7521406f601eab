#pragma once

// How the daemon measures its own durations: milliseconds on the steady clock, as the metrics,
// the access log, Server-Timing and the job outcomes report them.

#include <chrono>

namespace halfway::server {

// Milliseconds from `since` to now.
inline double milliseconds_since(std::chrono::steady_clock::time_point since) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
        .count();
}

} // namespace halfway::server
