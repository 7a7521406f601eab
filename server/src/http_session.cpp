#include <halfway/server/http_session.hpp>

#include <boost/beast/core/string.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>

namespace halfway::server {

namespace {

// How long a closing connection keeps reading (and dropping) what the client still sends.
constexpr std::chrono::seconds close_drain_time{1};

// An X-Request-Id from the client is echoed when it is short visible ASCII; anything else is
// replaced by a fresh id, so logs and headers never carry control characters.
bool acceptable_request_id(std::string_view id) {
    return !id.empty() && id.size() <= 128 &&
           std::all_of(id.begin(), id.end(), [](char c) { return c > ' ' && c <= '~'; });
}

std::string format_log_ms(double ms) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", ms);
    return text;
}

} // namespace

double exchange::elapsed_ms() const {
    return std::chrono::duration<double, std::milli>(clock::now() - started_).count();
}

template <typename Protocol>
http_session<Protocol>::http_session(socket_type&& socket,
                                     std::shared_ptr<const transport_settings> settings,
                                     std::shared_ptr<const request_handler> handler)
    : stream_(std::move(socket)), settings_(std::move(settings)), handler_(std::move(handler)) {}

template <typename Protocol>
void http_session<Protocol>::run() {
    // The acceptor handed us the socket on its own thread; start on the session's strand so
    // that every handler from here on runs there.
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&http_session::do_read_header,
                                                                    this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::do_read_header() {
    parser_.emplace();
    parser_->body_limit(settings_->max_body_bytes);
    parser_->header_limit(settings_->max_header_bytes);
    // One timer covers waiting for the request and receiving its headers: the header timeout
    // on a fresh connection, the keep-alive idle timeout between requests.
    stream_.expires_after(first_request_ ? settings_->header_timeout : settings_->idle_timeout);
    first_request_ = false;
    http::async_read_header(
        stream_, buffer_, *parser_,
        beast::bind_front_handler(&http_session::on_read_header, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_read_header(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == net::error::operation_aborted || ec == net::error::connection_reset) {
        // The client went away or idled past the timeout (the stream is closed by then).
        return;
    }
    ++serial_;
    answered_ = false;
    started_ = std::chrono::steady_clock::now();
    request_id_ = handler_->next_request_id();
    method_ = "-";
    path_ = "-";
    route_ = "other";
    version_ = 11;
    keep_alive_ = false;
    head_ = false;
    if (ec == http::error::header_limit) {
        send(problem_response(protocol::error_code::too_large,
                              "the request headers exceed the limit of " +
                                  std::to_string(settings_->max_header_bytes) + " bytes",
                              version_, http::status::request_header_fields_too_large),
             true);
        return;
    }
    if (ec && ec != http::error::body_limit) {
        send(problem_response(protocol::error_code::invalid_value,
                              "malformed HTTP request: " + ec.message(), version_),
             true);
        return;
    }
    const auto& message = parser_->get();
    method_ = std::string(message.method_string());
    path_ = std::string(message.target().substr(0, message.target().find('?')));
    version_ = message.version();
    keep_alive_ = message.keep_alive();
    head_ = message.method() == http::verb::head;
    if (const auto id = message["X-Request-Id"]; acceptable_request_id(id)) {
        request_id_ = std::string(id);
    }
    if (ec == http::error::body_limit) {
        // Beast checks Content-Length against body_limit as soon as the headers are parsed:
        // answer before the body is read.
        send_body_too_large();
        return;
    }
    if (parser_->is_done()) {
        dispatch();
        return;
    }
    if (beast::iequals(message[http::field::expect], "100-continue")) {
        // Beast never answers Expect itself; curl waits a second for it on larger bodies.
        continue_ = http::response<http::empty_body>{http::status::continue_, version_};
        stream_.expires_after(settings_->write_timeout);
        http::async_write(stream_, continue_,
                          beast::bind_front_handler(&http_session::on_continue_written,
                                                    this->shared_from_this()));
        return;
    }
    do_read_body();
}

template <typename Protocol>
void http_session<Protocol>::on_continue_written(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec) {
        return;
    }
    do_read_body();
}

template <typename Protocol>
void http_session<Protocol>::send_body_too_large() {
    send(problem_response(protocol::error_code::too_large,
                          "the request body exceeds max_body_bytes = " +
                              std::to_string(settings_->max_body_bytes),
                          version_),
         true);
}

template <typename Protocol>
void http_session<Protocol>::do_read_body() {
    stream_.expires_after(settings_->body_timeout);
    http::async_read(
        stream_, buffer_, *parser_,
        beast::bind_front_handler(&http_session::on_read_body, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_read_body(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::body_limit) {
        send_body_too_large(); // a chunked body (no Content-Length) grew past the limit
        return;
    }
    if (ec) {
        return;
    }
    dispatch();
}

template <typename Protocol>
void http_session<Protocol>::dispatch() {
    // No stream timeout while the handler works: a pending answer is bounded by its own
    // deadline (the render's), and the disconnect watch, when asked for, sets none either.
    stream_.expires_never();
    handler_->handle(std::make_shared<const exchange>(this->shared_from_this(), serial_,
                                                      parser_->get(), request_id_, started_));
}

template <typename Protocol>
void http_session<Protocol>::label(std::uint64_t serial, std::string_view route) {
    if (current(serial)) {
        route_ = std::string(route);
    }
}

template <typename Protocol>
void http_session<Protocol>::respond(std::uint64_t serial, response answer, bool close) {
    if (!current(serial)) {
        return;
    }
    answered_ = true;
    on_gone_ = nullptr;
    if (watching_) {
        // A read is pending on the socket and the parser needs it back: cancel it and answer
        // from its handler (on_watch).
        parked_answer_.emplace(std::move(answer), close);
        beast::error_code ignored;
        stream_.socket().cancel(ignored);
        return;
    }
    send(std::move(answer), close);
}

template <typename Protocol>
void http_session<Protocol>::hold_until_written(std::uint64_t serial, std::shared_ptr<void> held) {
    if (serial == serial_) {
        held_ = std::move(held);
    }
}

template <typename Protocol>
void http_session<Protocol>::log(std::uint64_t serial, std::string_view text) {
    if (serial != serial_) {
        return;
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    std::cerr << (method_ + " " + path_ + " - " + format_log_ms(ms) + " ms id=" + request_id_ +
                  " " + std::string(text) + "\n")
              << std::flush;
}

template <typename Protocol>
void http_session<Protocol>::send(response answer, bool close) {
    answered_ = true;
    response_ = std::move(answer);
    response_.version(version_);
    response_.set(http::field::server, settings_->server_header);
    response_.set("X-Request-Id", request_id_);
    // While draining every answer ends its connection, so clients move to another instance.
    response_.keep_alive(keep_alive_ && !close && !handler_->draining());
    if (head_) {
        // The headers of the GET answer, Content-Length included, without its body.
        const auto length = response_.body().size();
        response_.body().clear();
        response_.content_length(length);
    }

    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    // One line per request, written with one call so that lines never interleave.
    const std::string line = method_ + " " + path_ + " " + std::to_string(response_.result_int()) +
                             " " + format_log_ms(ms) + " ms id=" + request_id_ + "\n";
    std::cerr << line << std::flush;
    // Counted here, once per answer, before it is written: a client that has read an answer
    // finds it in the next scrape.
    handler_->answered(route_, response_.result_int(), ms);

    stream_.expires_after(settings_->write_timeout);
    http::async_write(stream_, response_,
                      beast::bind_front_handler(&http_session::on_write, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_write(beast::error_code ec, std::size_t /*bytes*/) {
    held_.reset();
    if (ec) {
        return;
    }
    if (response_.need_eof()) {
        do_close();
        return;
    }
    do_read_header();
}

template <typename Protocol>
void http_session<Protocol>::watch_for_disconnect(std::uint64_t serial,
                                                  std::function<void()> on_gone) {
    if (!current(serial)) {
        return;
    }
    on_gone_ = std::move(on_gone);
    if (!watching_) {
        do_watch();
    }
}

template <typename Protocol>
void http_session<Protocol>::do_watch() {
    watching_ = true;
    stream_.async_read_some(
        buffer_.prepare(1024),
        beast::bind_front_handler(&http_session::on_watch, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_watch(beast::error_code ec, std::size_t bytes) {
    watching_ = false;
    if (!ec) {
        buffer_.commit(bytes);
    }
    if (parked_answer_) {
        auto [answer, close] = std::move(*parked_answer_);
        parked_answer_.reset();
        send(std::move(answer), close);
        return;
    }
    if (!on_gone_) {
        return;
    }
    if (!ec) {
        // A pipelining client: its next request waits in buffer_. Keep watching while that
        // stays small; past it the wait goes on unwatched, bounded by the handler's deadline.
        if (buffer_.size() < settings_->max_header_bytes) {
            do_watch();
        }
        return;
    }
    // End of stream or a reset: the client has gone. The handler hears of it, and the
    // connection closes now.
    answered_ = true;
    const auto on_gone = std::move(on_gone_);
    on_gone_ = nullptr;
    on_gone();
    held_.reset();
    beast::error_code ignored;
    stream_.socket().shutdown(socket_type::shutdown_both, ignored);
    stream_.close();
}

template <typename Protocol>
void http_session<Protocol>::do_close() {
    beast::error_code ignored;
    stream_.socket().shutdown(socket_type::shutdown_send, ignored);
    stream_.expires_after(close_drain_time);
    stream_.async_read_some(
        net::buffer(discard_),
        beast::bind_front_handler(&http_session::on_drain, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_drain(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec) {
        // End of stream, the drain timeout or a reset: the session ends and closes the socket.
        return;
    }
    stream_.async_read_some(
        net::buffer(discard_),
        beast::bind_front_handler(&http_session::on_drain, this->shared_from_this()));
}

template class http_session<tcp>;
template class http_session<net::local::stream_protocol>;

} // namespace halfway::server
