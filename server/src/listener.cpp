#include <halfway/server/listener.hpp>

#include <iostream>

namespace halfway::server {

listener::listener(net::io_context& context, const tcp::endpoint& endpoint,
                   std::shared_ptr<const transport_settings> settings,
                   std::shared_ptr<const request_handler> handler)
    : context_(context), acceptor_(net::make_strand(context)), settings_(std::move(settings)),
      handler_(std::move(handler)) {
    acceptor_.open(endpoint.protocol());
    acceptor_.set_option(net::socket_base::reuse_address(true));
    acceptor_.bind(endpoint);
    acceptor_.listen(net::socket_base::max_listen_connections);
}

void listener::run() {
    net::dispatch(acceptor_.get_executor(),
                  beast::bind_front_handler(&listener::do_accept, shared_from_this()));
}

void listener::stop() {
    net::post(acceptor_.get_executor(), [self = shared_from_this()] {
        beast::error_code ignored;
        self->acceptor_.close(ignored);
    });
}

void listener::do_accept() {
    // The new connection gets its own strand here, before any of its handlers can run.
    acceptor_.async_accept(net::make_strand(context_),
                           beast::bind_front_handler(&listener::on_accept, shared_from_this()));
}

void listener::on_accept(beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) {
        return; // stop() closed the acceptor: no more connections
    }
    if (ec) {
        // Out of descriptors and the like: this connection is lost, the listener goes on.
        std::cerr << "halfwayd: accept: " << ec.message() << "\n";
    } else {
        std::make_shared<http_session<tcp>>(std::move(socket), settings_, handler_)->run();
    }
    do_accept();
}

} // namespace halfway::server
