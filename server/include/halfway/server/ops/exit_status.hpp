#pragma once

namespace halfway::server {

// Exit statuses of halfwayd (docs/daemon.md).
inline constexpr int exit_ok = 0;
inline constexpr int exit_drain_timeout = 1;
inline constexpr int exit_usage = 2;
inline constexpr int exit_no_context = 3;
// --abort-on-hang: a render ran past --render-timeout-ms (jobs/worker_pool.hpp).
inline constexpr int exit_render_hung = 4;

} // namespace halfway::server
