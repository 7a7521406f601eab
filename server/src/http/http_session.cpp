#include <halfway/server/http/http_session.hpp>
#include <halfway/server/http/responses.hpp>
#include <halfway/server/ops/clock.hpp>
#include <halfway/server/ops/logger.hpp>

#include <boost/beast/core/string.hpp>

#include <algorithm>
#include <cstdio>
#include <iterator>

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

// "127.0.0.1:40312" for TCP ("[::1]:40312" for IPv6); a local socket's path (empty for the
// fuzzer's socket pairs).
std::string peer_text(const tcp::socket& socket) {
    beast::error_code ec;
    const auto peer = socket.remote_endpoint(ec);
    if (ec) {
        return "";
    }
    const auto address = peer.address().to_string();
    return (peer.address().is_v6() ? "[" + address + "]" : address) + ":" +
           std::to_string(peer.port());
}

std::string peer_text(const net::local::stream_protocol::socket& socket) {
    beast::error_code ec;
    const auto peer = socket.remote_endpoint(ec);
    return ec ? "" : std::string(peer.path());
}

// Room in the read buffer beyond max_header_bytes: one read's worth of body bytes, a pipelined
// request, the disconnect watch's reads.
constexpr std::size_t read_buffer_slack = 64 * 1024;
// The most one read asks for.
constexpr std::size_t read_size = 64 * 1024;

// Whether a header line of `raw` (the request line, the fields and the empty line after them)
// starts with a space or a tab: obsolete line folding (RFC 9112 section 5.2), which Beast
// accepts and folds into the value, and which a server must reject or replace. Also a first
// field line that starts with white space (RFC 9112 section 2.2).
bool has_obsolete_line_folding(std::string_view raw) {
    for (auto end = raw.find("\r\n"); end != std::string_view::npos && end + 2 < raw.size();
         end = raw.find("\r\n", end + 2)) {
        if (raw[end + 2] == ' ' || raw[end + 2] == '\t') {
            return true;
        }
    }
    return false;
}

// Errors that mean the client went away or was too slow: nobody to answer.
bool client_went_away(const beast::error_code& ec) {
    return ec == http::error::end_of_stream || ec == http::error::partial_message ||
           ec == net::error::eof || ec == beast::error::timeout ||
           ec == net::error::operation_aborted || ec == net::error::connection_reset ||
           ec == net::error::broken_pipe;
}

} // namespace

transport_budget::transport_budget(std::size_t max_connections,
                                   std::uint64_t max_inflight_body_bytes,
                                   std::shared_ptr<const request_handler> handler)
    : max_connections_(max_connections), max_body_bytes_(max_inflight_body_bytes),
      handler_(std::move(handler)) {}

std::optional<transport_budget::connection_slot> transport_budget::try_admit_connection() {
    auto live = connections_.load();
    do {
        if (live >= max_connections_) {
            return std::nullopt;
        }
    } while (!connections_.compare_exchange_weak(live, live + 1));
    if (handler_) {
        handler_->connections_changed(+1);
    }
    return connection_slot(shared_from_this());
}

transport_budget::connection_slot::~connection_slot() {
    if (budget_) {
        --budget_->connections_;
        if (budget_->handler_) {
            budget_->handler_->connections_changed(-1);
        }
    }
}

bool transport_budget::body_reservation::grow(std::uint64_t bytes) {
    auto& held = budget_->body_bytes_;
    auto current = held.load();
    do {
        if (bytes > budget_->max_body_bytes_ || current > budget_->max_body_bytes_ - bytes) {
            return false;
        }
    } while (!held.compare_exchange_weak(current, current + bytes));
    bytes_ += bytes;
    return true;
}

void transport_budget::body_reservation::release() {
    if (bytes_ != 0) {
        budget_->body_bytes_ -= bytes_;
        bytes_ = 0;
    }
}

double exchange::elapsed_ms() const {
    return milliseconds_since(started_);
}

template <typename Protocol>
http_session<Protocol>::http_session(socket_type&& socket,
                                     std::shared_ptr<const transport_settings> settings,
                                     std::shared_ptr<const request_handler> handler,
                                     std::shared_ptr<transport_budget> budget,
                                     std::optional<transport_budget::connection_slot> slot)
    : stream_(std::move(socket)), buffer_(settings->max_header_bytes + read_buffer_slack),
      settings_(std::move(settings)), handler_(std::move(handler)), budget_(std::move(budget)),
      slot_(std::move(slot)), body_bytes_(budget_),
      chunk_header_(
          [this](std::uint64_t size, beast::string_view extensions, beast::error_code& ec) {
              on_chunk_header(size, std::string_view(extensions.data(), extensions.size()), ec);
          }),
      client_(peer_text(stream_.socket())) {}

template <typename Protocol>
void http_session<Protocol>::run() {
    // The acceptor handed us the socket on its own thread; start on the session's strand so
    // that every handler from here on runs there.
    if (!slot_) {
        net::dispatch(
            stream_.get_executor(),
            beast::bind_front_handler(&http_session::refuse_connection, this->shared_from_this()));
        return;
    }
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&http_session::do_read_header,
                                                                    this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::refuse_connection() {
    // Answered before the request is read, so that a connection past the limit costs no parser
    // and no body; do_close then reads and drops the request for up to a second, so that the
    // client sees the 503 rather than a reset.
    begin_request();
    auto answer = problem_response(
        protocol::error_code::queue_full,
        "the daemon serves max_connections = " + std::to_string(settings_->max_connections) +
            " connections already",
        version_);
    answer.set(http::field::retry_after, "1");
    send(std::move(answer), true);
}

template <typename Protocol>
void http_session<Protocol>::do_read_header() {
    parser_.emplace();
    body_bytes_.release(); // the previous request's body went with its parser
    parser_->body_limit(settings_->max_body_bytes);
    parser_->header_limit(settings_->max_header_bytes);
    parser_->on_chunk_header(chunk_header_);
    body_refusal_ = body_refusal::none;
    header_searched_ = 0;
    // One timer covers waiting for the request and receiving its headers: the header timeout
    // on a fresh connection, the keep-alive idle timeout between requests.
    stream_.expires_after(first_request_ ? settings_->header_timeout : settings_->idle_timeout);
    first_request_ = false;
    read_header_bytes();
}

template <typename Protocol>
void http_session<Protocol>::read_header_bytes() {
    const auto data = buffer_.data();
    const std::string_view text(static_cast<const char*>(data.data()), data.size());
    // A pipelined request may be in the buffer already; the search goes on where it stopped.
    const auto end = text.find("\r\n\r\n", header_searched_ < 3 ? 0 : header_searched_ - 3);
    if (end != std::string_view::npos) {
        on_read_header(end + 4);
        return;
    }
    header_searched_ = text.size();
    if (text.size() >= settings_->max_header_bytes) {
        begin_request();
        send_headers_too_large("headers");
        return;
    }
    stream_.async_read_some(
        buffer_.prepare(std::min(read_size, buffer_.max_size() - buffer_.size())),
        beast::bind_front_handler(&http_session::on_header_bytes, this->shared_from_this()));
}

template <typename Protocol>
void http_session<Protocol>::on_header_bytes(beast::error_code ec, std::size_t bytes) {
    if (ec) {
        // The client went away (also half-way through a request) or idled past the timeout:
        // the stream is closed by then.
        return;
    }
    buffer_.commit(bytes);
    read_header_bytes();
}

template <typename Protocol>
void http_session<Protocol>::begin_request() {
    ++serial_;
    answered_ = false;
    started_ = std::chrono::steady_clock::now();
    request_id_ = handler_->next_request_id();
    method_ = "-";
    path_ = "-";
    origin_.clear();
    route_ = "other";
    version_ = 11;
    keep_alive_ = false;
    head_ = false;
}

template <typename Protocol>
void http_session<Protocol>::on_read_header(std::size_t header_end) {
    begin_request();
    const bool folded = has_obsolete_line_folding(
        std::string_view(static_cast<const char*>(buffer_.data().data()), header_end));
    beast::error_code ec;
    // The whole header is in the buffer, so the parser takes it in one call and stops at the
    // body (it is not eager).
    header_bytes_ = parser_->put(buffer_.data(), ec);
    buffer_.consume(header_bytes_);
    if (ec == http::error::header_limit) {
        send_headers_too_large("headers");
        return;
    }
    // On body_limit Beast stops short of marking the header done, but every field is in.
    const bool parsed = (!ec && parser_->is_header_done()) || ec == http::error::body_limit;
    const auto& message = parser_->get();
    if (parsed) {
        method_ = std::string(message.method_string());
        path_ = std::string(message.target().substr(0, message.target().find('?')));
        version_ = message.version();
        keep_alive_ = message.keep_alive();
        head_ = message.method() == http::verb::head;
        origin_ = std::string(message[http::field::origin]);
        if (const auto id = message["X-Request-Id"]; acceptable_request_id(id)) {
            request_id_ = std::string(id);
        }
    }
    // Named for what it is even where Beast fails on it (white space before the first field).
    if (folded) {
        send_malformed("obsolete line folding (a header line that starts with a space or a tab) "
                       "is not accepted (RFC 9112 section 5.2)");
        return;
    }
    if (!parsed) {
        send_malformed("malformed HTTP request: " + ec.message());
        return;
    }
    // RFC 9112 section 3.2: HTTP/1.1 requires exactly one Host; HTTP/1.0 may omit it.
    const auto hosts = message.count(http::field::host);
    if (hosts > 1 || (hosts == 0 && version_ >= 11)) {
        send_malformed(hosts > 1
                           ? "more than one Host header (RFC 9112 section 3.2)"
                           : "an HTTP/1.1 request needs a Host header (RFC 9112 section 3.2)");
        return;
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
    // A body follows. Nothing of it is read (and no 100 Continue sent) before the route it is
    // for is known to take it.
    if (auto refused = handler_->screen(message)) {
        route_ = std::string(refused->route);
        send(std::move(refused->answer), true);
        return;
    }
    if (const auto length = parser_->content_length(); length && !body_bytes_.grow(*length)) {
        send_over_budget(*length);
        return;
    }
    header_fields_ = static_cast<std::size_t>(std::distance(message.begin(), message.end()));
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
void http_session<Protocol>::on_chunk_header(std::uint64_t size, std::string_view extensions,
                                             beast::error_code& ec) {
    if (extensions.size() > settings_->max_chunk_extension_bytes) {
        body_refusal_ = body_refusal::chunk_extension;
        ec = http::error::bad_chunk_extension;
        return;
    }
    // A chunked body has no Content-Length: its bytes are taken from the budget chunk by chunk,
    // each before it is read (Beast has checked it against body_limit already).
    if (size != 0 && !body_bytes_.grow(size)) {
        body_refusal_ = body_refusal::budget;
        refused_chunk_bytes_ = size;
        ec = http::error::bad_chunk;
    }
}

template <typename Protocol>
void http_session<Protocol>::on_continue_written(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec) {
        return;
    }
    do_read_body();
}

template <typename Protocol>
void http_session<Protocol>::send_malformed(std::string detail) {
    log(serial_, detail);
    send(problem_response(protocol::error_code::invalid_value, std::move(detail), version_), true);
}

template <typename Protocol>
void http_session<Protocol>::send_headers_too_large(std::string_view what) {
    send(problem_response(protocol::error_code::too_large,
                          "the request " + std::string(what) + " exceed the limit of " +
                              std::to_string(settings_->max_header_bytes) + " bytes",
                          version_, http::status::request_header_fields_too_large),
         true);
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
void http_session<Protocol>::send_over_budget(std::uint64_t asked) {
    auto answer = problem_response(
        protocol::error_code::queue_full,
        "request bodies being received and held would pass max_inflight_body_bytes = " +
            std::to_string(budget_->max_inflight_body_bytes()) + " with " + std::to_string(asked) +
            " more bytes (" + std::to_string(budget_->inflight_body_bytes()) + " held now)",
        version_);
    answer.set(http::field::retry_after, "1");
    send(std::move(answer), true);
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
    if (body_refusal_ == body_refusal::budget) {
        send_over_budget(refused_chunk_bytes_);
        return;
    }
    if (body_refusal_ == body_refusal::chunk_extension) {
        send_malformed("a chunk extension is longer than " +
                       std::to_string(settings_->max_chunk_extension_bytes) + " bytes");
        return;
    }
    if (ec == http::error::buffer_overflow) {
        // A chunk header line or the trailer section did not end within the read buffer.
        send_malformed("a chunk header line or the trailer section is longer than " +
                       std::to_string(buffer_.max_size()) + " bytes");
        return;
    }
    if (client_went_away(ec)) {
        log(serial_, "request body not received: " + ec.message());
        return;
    }
    if (ec) {
        send_malformed("malformed request body: " + ec.message());
        return;
    }
    // Beast adds a chunked body's trailer fields to the headers: they count against the same
    // limit, as the field lines they are.
    const auto& message = parser_->get();
    std::size_t index = 0;
    std::size_t trailer_bytes = 0;
    for (const auto& field : message) {
        if (index++ >= header_fields_) {
            trailer_bytes += field.name_string().size() + field.value().size() + 4;
        }
    }
    if (header_bytes_ + trailer_bytes > settings_->max_header_bytes) {
        send_headers_too_large("headers and trailers");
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
    const double ms = milliseconds_since(started_);
    log_event(log_level::warning, "request_note",
              method_ + " " + path_ + " - " + format_log_ms(ms) + " ms id=" + request_id_ + " " +
                  std::string(text),
              {{"client", client_},
               {"method", method_},
               {"path", path_},
               {"duration_ms", ms},
               {"request_id", request_id_},
               {"note", text}});
}

template <typename Protocol>
void http_session<Protocol>::send(response answer, bool close) {
    answered_ = true;
    response_ = std::move(answer);
    response_.version(version_);
    response_.set(http::field::server, settings_->server_header);
    response_.set("X-Request-Id", request_id_);
    handler_->decorate(origin_, response_);
    // While draining every answer ends its connection, so clients move to another instance.
    response_.keep_alive(keep_alive_ && !close && !handler_->draining());
    if (head_) {
        // The headers of the GET answer, Content-Length included, without its body.
        const auto length = response_.body().size();
        response_.body().clear();
        response_.content_length(length);
    }

    const double ms = milliseconds_since(started_);
    // One line per request. The body's bytes, 0 for HEAD (its Content-Length says what GET
    // would send).
    const auto status = response_.result_int();
    const auto cache = response_.find(cache_header);
    log_event(
        status >= 500 ? log_level::error : log_level::info, "request",
        method_ + " " + path_ + " " + std::to_string(status) + " " + format_log_ms(ms) +
            " ms id=" + request_id_,
        {{"client", client_},
         {"method", method_},
         {"path", path_},
         {"route", route_},
         {"status", std::int64_t{status}},
         {"bytes", static_cast<std::int64_t>(response_.body().size())},
         {"duration_ms", ms},
         cache == response_.end()
             ? log_field{"cache", nullptr}
             : log_field{"cache", std::string_view(cache->value().data(), cache->value().size())},
         {"request_id", request_id_}});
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
    // The request is over: its body goes now, and its bytes back to the budget.
    parser_.reset();
    body_bytes_.release();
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
    // A pipelining client may have filled the read buffer already: the wait then goes on
    // unwatched, bounded by the handler's deadline (as in on_watch).
    if (!watching_ && buffer_.size() < settings_->max_header_bytes) {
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
