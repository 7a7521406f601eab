// libFuzzer target for a whole connection through the HTTP layer: the input is every byte a
// client sends on one connection (any number of pipelined requests, then end of stream). The
// transport (http_session over a local socket pair, in memory) hands what it parses to the
// daemon's own route table and handlers; no render worker runs, so a render waits for its
// deadline (50 ms here) and answers 504. Properties:
//   - the session ends by itself within a bounded time: every request is answered or the
//     connection closed, and nothing waits forever;
//   - what comes back is HTTP/1.x responses: empty, or starting with a status line;
//   - nothing crashes, leaks or trips ASan/UBSan, whatever the bytes.

#include "fuzz_check.hpp"

#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/http/http_session.hpp>

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace {

namespace server = halfway::server;
namespace net = server::net;
using local = net::local::stream_protocol;
using halfway::fuzz::require;

struct daemon_parts {
    net::io_context context{1};
    std::shared_ptr<server::app_state> state;
    std::shared_ptr<const server::transport_settings> settings;
    std::shared_ptr<const server::request_handler> handler;
    std::shared_ptr<server::transport_budget> budget;

    daemon_parts() {
        server::server_config config;
        config.workers = 1; // made, never started: no GL context
        config.limits.deadline_ms = 50;
        config.transport.header_timeout = config.transport.idle_timeout =
            config.transport.body_timeout = config.transport.write_timeout =
                std::chrono::milliseconds(200);
        config.limits.max_body_bytes = 64 * 1024;
        config.parse_threads = 1;
        state = std::make_shared<server::app_state>(config);
        settings = std::make_shared<const server::transport_settings>(state->config.transport);
        handler = server::make_request_handler(state);
        budget = std::make_shared<server::transport_budget>(
            settings->max_connections, settings->max_inflight_body_bytes, handler);
    }
};

daemon_parts& parts() {
    static daemon_parts instance;
    return instance;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    auto& daemon = parts();
    local::socket client(daemon.context);
    local::socket server_end(daemon.context);
    net::local::connect_pair(client, server_end);
    std::make_shared<server::http_session<local>>(std::move(server_end), daemon.settings,
                                                  daemon.handler, daemon.budget,
                                                  daemon.budget->try_admit_connection())
        ->run();

    net::async_write(client, net::buffer(data, size),
                     [&client](boost::system::error_code, std::size_t) {
                         boost::system::error_code ignored;
                         client.shutdown(local::socket::shutdown_send, ignored);
                     });
    std::string answer;
    bool ended = false;
    std::array<char, 4096> chunk{};
    std::function<void(boost::system::error_code, std::size_t)> on_read =
        [&](boost::system::error_code ec, std::size_t bytes) {
            answer.append(chunk.data(), bytes);
            if (ec) {
                ended = true;
                return;
            }
            client.async_read_some(net::buffer(chunk), on_read);
        };
    client.async_read_some(net::buffer(chunk), on_read);

    daemon.context.restart();
    const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!ended && std::chrono::steady_clock::now() < limit) {
        daemon.context.run_for(std::chrono::milliseconds(20));
        daemon.context.restart();
    }
    require(ended, "the session ends by itself: answered or closed within 10 s");
    require(answer.empty() || answer.rfind("HTTP/1.1 ", 0) == 0 ||
                answer.rfind("HTTP/1.0 ", 0) == 0,
            "the connection carries HTTP/1.x responses");
    // Whatever the session left behind (a timer's cancelled wait) runs out here, so the next
    // input starts clean.
    client.close();
    daemon.context.run_for(std::chrono::milliseconds(1));
    return 0;
}
