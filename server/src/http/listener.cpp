#include <halfway/server/http/listener.hpp>
#include <halfway/server/ops/logger.hpp>

#include <algorithm>
#include <iostream>
#include <string>

namespace halfway::server {

namespace {

// Accept failures that the next accept would meet again at once: the process or the system is
// out of descriptors, or the kernel out of memory for sockets.
bool out_of_resources(const beast::error_code& ec) {
    return ec == net::error::no_descriptors || ec == net::error::no_buffer_space ||
           ec == net::error::no_memory || ec == beast::error_code(ENFILE, beast::system_category());
}

} // namespace

listener::listener(net::io_context& context, const tcp::endpoint& endpoint,
                   std::shared_ptr<const transport_settings> settings,
                   std::shared_ptr<const request_handler> handler)
    : context_(context), acceptor_(net::make_strand(context)), settings_(std::move(settings)),
      handler_(std::move(handler)),
      budget_(std::make_shared<transport_budget>(settings_->max_connections,
                                                 settings_->max_inflight_body_bytes, handler_)),
      pause_timer_(acceptor_.get_executor()) {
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
        self->pause_timer_.cancel();
    });
}

void listener::do_accept() {
    // The new connection gets its own strand here, before any of its handlers can run.
    acceptor_.async_accept(net::make_strand(context_),
                           beast::bind_front_handler(&listener::on_accept, shared_from_this()));
}

void listener::log_accept_error(const beast::error_code& ec) {
    const auto now = std::chrono::steady_clock::now();
    if (last_logged_ != std::chrono::steady_clock::time_point{} &&
        now - last_logged_ < std::chrono::seconds(1)) {
        ++unlogged_errors_;
        return;
    }
    std::string line = "halfwayd: accept: " + ec.message();
    if (unlogged_errors_ != 0) {
        line += " (and " + std::to_string(unlogged_errors_) + " accept errors not logged)";
    }
    if (out_of_resources(ec)) {
        line += "; accepting paused for " + std::to_string(next_pause_.count()) + " ms";
    }
    log_event(log_level::error, "accept_error", line,
              {{"error", ec.message()},
               {"unlogged_errors", static_cast<std::int64_t>(unlogged_errors_)}});
    last_logged_ = now;
    unlogged_errors_ = 0;
}

void listener::on_accept(beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) {
        return; // stop() closed the acceptor: no more connections
    }
    if (ec) {
        log_accept_error(ec);
        if (out_of_resources(ec)) {
            // The connection waits in the backlog; retrying now would fail again and spin.
            pause_timer_.expires_after(next_pause_);
            next_pause_ = std::min(next_pause_ * 2, longest_pause);
            pause_timer_.async_wait([self = shared_from_this()](beast::error_code wait_ec) {
                if (!wait_ec && self->acceptor_.is_open()) {
                    self->do_accept();
                }
            });
            return;
        }
        // Another failure (the client reset the connection before accept): it is lost, the
        // listener goes on.
    } else {
        next_pause_ = first_pause;
        std::make_shared<http_session<tcp>>(std::move(socket), settings_, handler_, budget_,
                                            budget_->try_admit_connection())
            ->run();
    }
    do_accept();
}

} // namespace halfway::server
