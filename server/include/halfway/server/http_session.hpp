#pragma once

#include <halfway/server/exchange.hpp>
#include <halfway/server/net.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace halfway::server {

// What the transport is configured with (from server_config, transport_settings_of).
struct transport_settings {
    std::uint32_t max_header_bytes = 16 * 1024; // 431 past it
    std::uint64_t max_body_bytes = 0;           // 413 past it
    std::chrono::milliseconds header_timeout{10'000};
    std::chrono::milliseconds idle_timeout{30'000};
    std::chrono::milliseconds body_timeout{30'000};
    std::chrono::milliseconds write_timeout{30'000};
    std::string server_header; // "halfwayd/0.1.0"
};

// The transport of one HTTP/1.1 connection, in the style of Beast's async server examples:
// read the headers, send 100 Continue, read the body, hand the request to the handler, watch
// the connection while the answer is pending, write, then read the next request or drain and
// close. It writes the access log line of every answer. It knows nothing about halfway's routes:
// the request_handler does.
//
// Lifetime: the session owns itself through shared_from_this. Every pending operation's handler
// holds a shared_ptr, and so does an exchange a route handler keeps; a queued render job holds
// its route's state only weakly, so once the client is gone nothing keeps the session.
//
// Threading: the socket was accepted onto its own strand (make_strand in the listener), so every
// handler of this session runs on that strand and the members need no lock. Route handlers
// answer on the strand too (the exchange's executor), posting from other threads.
//
// One request at a time: the next request is parsed only once the answer to this one is
// written, so there is at most one response_. Bytes of a pipelined next request that arrive
// while an answer is pending are kept in buffer_ for the parser.
//
// `Protocol` is the stream's: TCP in the daemon, a local socket pair in the HTTP fuzzer.
template <typename Protocol>
class http_session : public connection,
                     public std::enable_shared_from_this<http_session<Protocol>> {
public:
    using socket_type = typename Protocol::socket;
    using stream_type = beast::basic_stream<Protocol>;

    http_session(socket_type&& socket, std::shared_ptr<const transport_settings> settings,
                 std::shared_ptr<const request_handler> handler);
    void run();

    net::any_io_executor executor() override { return stream_.get_executor(); }
    void label(std::uint64_t serial, std::string_view route) override;
    void respond(std::uint64_t serial, response answer, bool close) override;
    void watch_for_disconnect(std::uint64_t serial, std::function<void()> on_gone) override;
    void hold_until_written(std::uint64_t serial, std::shared_ptr<void> held) override;
    void log(std::uint64_t serial, std::string_view text) override;

private:
    void do_read_header();
    void on_read_header(beast::error_code ec, std::size_t bytes);
    void on_continue_written(beast::error_code ec, std::size_t bytes);
    void do_read_body();
    void on_read_body(beast::error_code ec, std::size_t bytes);
    void dispatch();
    // 413 for a body past max_body_bytes, known from Content-Length or found while reading a
    // chunked body; the connection closes since the rest of the body stays unread.
    void send_body_too_large();
    // Answers the current request: adds the headers every answer carries, logs and counts it.
    void send(response answer, bool close);
    void on_write(beast::error_code ec, std::size_t bytes);
    void do_watch();
    void on_watch(beast::error_code ec, std::size_t bytes);
    // Half-closes, then reads and drops what the client still sends for a short while, so that
    // unread request bytes do not make the kernel reset the connection before the client has
    // read our answer (a 413 sent before the body).
    void do_close();
    void on_drain(beast::error_code ec, std::size_t bytes);
    bool current(std::uint64_t serial) const { return serial == serial_ && !answered_; }

    stream_type stream_;
    beast::flat_buffer buffer_;
    std::shared_ptr<const transport_settings> settings_;
    std::shared_ptr<const request_handler> handler_;
    // Rebuilt for every request: Beast parsers are single-use, and the body and header limits
    // are set per message.
    std::optional<http::request_parser<http::string_body>> parser_;
    http::response<http::empty_body> continue_;
    response response_;
    bool first_request_ = true;

    // The request being answered: its serial on this connection, and what the answer's headers
    // and the log line need.
    std::uint64_t serial_ = 0;
    bool answered_ = false;
    std::string request_id_;
    std::string method_;
    std::string path_;
    std::string route_ = "other";
    bool keep_alive_ = true;
    bool head_ = false;
    unsigned version_ = 11;
    std::chrono::steady_clock::time_point started_;
    // Released once the answer is written.
    std::shared_ptr<void> held_;

    // The disconnect watch of a pending answer.
    std::function<void()> on_gone_;
    bool watching_ = false;
    // An answer that waits for the watch read to return from its cancel before it is written.
    std::optional<std::pair<response, bool>> parked_answer_;
    std::array<char, 4096> discard_{};
};

} // namespace halfway::server
