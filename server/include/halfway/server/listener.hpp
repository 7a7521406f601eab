#pragma once

#include <halfway/server/exchange.hpp>
#include <halfway/server/http_session.hpp>
#include <halfway/server/net.hpp>

#include <memory>

namespace halfway::server {

// Accepts connections and starts a transport session (http_session) for each, as in Beast's
// async server examples.
//
// Executors: the acceptor runs on a strand of its own, and every accepted socket is given a
// fresh strand (make_strand) before the session exists, so a session cannot forget to use one.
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

private:
    void do_accept();
    void on_accept(beast::error_code ec, tcp::socket socket);

    net::io_context& context_;
    tcp::acceptor acceptor_;
    std::shared_ptr<const transport_settings> settings_;
    std::shared_ptr<const request_handler> handler_;
};

} // namespace halfway::server
