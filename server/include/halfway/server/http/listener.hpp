#pragma once

#include <halfway/server/http/exchange.hpp>
#include <halfway/server/http/http_session.hpp>
#include <halfway/server/http/net.hpp>

#include <chrono>
#include <cstdint>
#include <memory>

namespace halfway::server {

// Accepts connections and starts a transport session (http_session) for each, as in Beast's
// async server examples.
//
// Executors: the acceptor runs on a strand of its own, and every accepted socket is given a
// fresh strand (make_strand) before the session exists, so a session cannot forget to use one.
//
// Limits: a connection past max_connections still gets a session, one that answers 503 and
// closes (transport_budget). When accept fails for want of descriptors or memory (EMFILE,
// ENFILE, ENOBUFS, ENOMEM) the connection stays in the kernel's backlog and accepting pauses,
// 50 ms at first and twice as long after each failure in a row up to 1 s, instead of retrying
// at once (which spins a core and fails again). Accept errors are logged at most once a
// second, with the count of those not logged.
class listener : public std::enable_shared_from_this<listener> {
public:
    // Opens, binds and listens at once (throws beast::system_error: a daemon that cannot bind
    // should die at start, loudly).
    listener(net::io_context& context, const tcp::endpoint& endpoint,
             std::shared_ptr<const transport_settings> settings,
             std::shared_ptr<const request_handler> handler);

    tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }
    void run();
    // Closes the acceptor on its strand; pending accepts end with operation_aborted.
    void stop();

    static constexpr std::chrono::milliseconds first_pause{50};
    static constexpr std::chrono::milliseconds longest_pause{1000};

private:
    void do_accept();
    void on_accept(beast::error_code ec, tcp::socket socket);
    // Logs an accept error, or counts it when a line was written less than a second ago.
    void log_accept_error(const beast::error_code& ec);

    net::io_context& context_;
    tcp::acceptor acceptor_;
    std::shared_ptr<const transport_settings> settings_;
    std::shared_ptr<const request_handler> handler_;
    std::shared_ptr<transport_budget> budget_;
    net::steady_timer pause_timer_;
    std::chrono::milliseconds next_pause_ = first_pause;
    std::chrono::steady_clock::time_point last_logged_{};
    std::uint64_t unlogged_errors_ = 0;
};

} // namespace halfway::server
