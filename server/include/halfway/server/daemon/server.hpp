#pragma once

#include <halfway/server/app/server_config.hpp>
#include <halfway/server/ops/exit_status.hpp>

#include <ostream>

namespace halfway::server {

// Runs the daemon until SIGTERM or SIGINT: starts the workers (each creates its context), binds,
// writes "listening on http://ADDR:PORT" to `announce` and flushes it, serves, and on the first
// signal drains (readiness 503, listener closed, queued and running jobs finish and are answered
// with Connection: close) for at most config.drain_timeout. A second signal exits at once.
// Returns the exit status.
int run_server(const server_config& config, std::ostream& announce);

} // namespace halfway::server
