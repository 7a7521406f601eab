#pragma once

#include <halfway/server/server_config.hpp>

#include <ostream>

namespace halfway::server {

// Exit statuses of halfwayd.
inline constexpr int exit_ok = 0;
inline constexpr int exit_drain_timeout = 1;
inline constexpr int exit_usage = 2;
inline constexpr int exit_no_context = 3;
// --abort-on-hang: a render ran past --render-timeout-ms (worker_pool.hpp).
inline constexpr int exit_render_hung = 4;

// Runs the daemon until SIGTERM or SIGINT: starts the workers (each creates its context), binds,
// writes "listening on http://ADDR:PORT" to `announce` and flushes it, serves, and on the first
// signal drains (readiness 503, listener closed, queued and running jobs finish and are answered
// with Connection: close) for at most config.drain_timeout. A second signal exits at once.
// Returns the exit status.
int run_server(const server_config& config, std::ostream& announce);

} // namespace halfway::server
