#pragma once

#include <halfway/server/http/exchange.hpp>
#include <halfway/server/http/net.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace halfway::server {

// What the transport is configured with: the daemon's server_config holds one, its rows in the
// settings table (app/settings.hpp).
struct transport_settings {
    std::uint32_t max_header_bytes = 16 * 1024; // 431 past it, trailers of a chunked body included
    std::uint64_t max_body_bytes = 0;           // 413 past it
    // Connections served at once; one more is answered 503 and closed.
    std::size_t max_connections = 1024;
    // Request body bytes being received and held, over all connections: 503 past it.
    std::uint64_t max_inflight_body_bytes = 256ull << 20;
    // The chunk extensions (";name=value"...) of one chunk of a chunked body: 400 past it.
    std::size_t max_chunk_extension_bytes = 1024;
    std::chrono::milliseconds header_timeout{10'000};
    std::chrono::milliseconds idle_timeout{30'000};
    std::chrono::milliseconds body_timeout{30'000};
    std::chrono::milliseconds write_timeout{30'000};
    std::string server_header; // "halfwayd/0.1.0"
};

// What all the connections of a listener share: the count of connections being served and the
// request body bytes being received or held, each against its limit. Both are taken by RAII
// objects a session holds, so whatever way a connection or a request ends (answered, the
// client gone, a timeout, an error) gives them back. Thread-safe (atomics).
class transport_budget : public std::enable_shared_from_this<transport_budget> {
public:
    // `handler` hears of every admitted connection and of its end (the /metrics gauge).
    transport_budget(std::size_t max_connections, std::uint64_t max_inflight_body_bytes,
                     std::shared_ptr<const request_handler> handler);

    // One connection being served, for as long as it lives (moved, never copied).
    class connection_slot {
    public:
        explicit connection_slot(std::shared_ptr<transport_budget> budget)
            : budget_(std::move(budget)) {}
        connection_slot(connection_slot&&) noexcept = default;
        connection_slot& operator=(connection_slot&&) = delete;
        ~connection_slot();

    private:
        std::shared_ptr<transport_budget> budget_;
    };
    // A slot, or nullopt when max_connections are being served already.
    std::optional<connection_slot> try_admit_connection();
    std::size_t connections() const { return connections_.load(); }

    // The body bytes of one request, taken before they are read and given back on release()
    // or destruction. A request's reservation only grows (a chunked body, chunk by chunk).
    class body_reservation {
    public:
        explicit body_reservation(std::shared_ptr<transport_budget> budget)
            : budget_(std::move(budget)) {}
        body_reservation(const body_reservation&) = delete;
        body_reservation& operator=(const body_reservation&) = delete;
        ~body_reservation() { release(); }
        // Takes `bytes` more; false (and nothing taken) when that would pass the budget.
        bool grow(std::uint64_t bytes);
        void release();
        std::uint64_t bytes() const { return bytes_; }

    private:
        std::shared_ptr<transport_budget> budget_;
        std::uint64_t bytes_ = 0;
    };
    std::uint64_t inflight_body_bytes() const { return body_bytes_.load(); }
    std::uint64_t max_inflight_body_bytes() const { return max_body_bytes_; }

private:
    const std::size_t max_connections_;
    const std::uint64_t max_body_bytes_;
    std::shared_ptr<const request_handler> handler_;
    std::atomic<std::size_t> connections_{0};
    std::atomic<std::uint64_t> body_bytes_{0};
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

    // `slot`: the connection's place among those served; without one (max_connections are
    // served already) the session answers 503 at once and closes.
    http_session(socket_type&& socket, std::shared_ptr<const transport_settings> settings,
                 std::shared_ptr<const request_handler> handler,
                 std::shared_ptr<transport_budget> budget,
                 std::optional<transport_budget::connection_slot> slot);
    void run();

    net::any_io_executor executor() override { return stream_.get_executor(); }
    void label(std::uint64_t serial, std::string_view route) override;
    void respond(std::uint64_t serial, response answer, bool close) override;
    void watch_for_disconnect(std::uint64_t serial, std::function<void()> on_gone) override;
    void hold_until_written(std::uint64_t serial, std::shared_ptr<void> held) override;
    void log(std::uint64_t serial, std::string_view text) override;

private:
    // Why a body read was stopped by this side (the chunk header callback), not by the client.
    enum class body_refusal { none, budget, chunk_extension };

    // Answers a connection past max_connections: 503 without reading the request, then close.
    void refuse_connection();
    void do_read_header();
    // Reads until the end of the headers (an empty line) is in buffer_, then parses them in one
    // go: the raw bytes are seen whole before Beast folds them (obsolete line folding).
    void read_header_bytes();
    void on_header_bytes(beast::error_code ec, std::size_t bytes);
    // Resets what the answer's headers and the log line need, for a new request.
    void begin_request();
    void on_read_header(std::size_t header_end);
    void on_chunk_header(std::uint64_t size, std::string_view extensions, beast::error_code& ec);
    void on_continue_written(beast::error_code ec, std::size_t bytes);
    void do_read_body();
    void on_read_body(beast::error_code ec, std::size_t bytes);
    void dispatch();
    // 400 (invalid_value) for a malformed request; the connection closes.
    void send_malformed(std::string detail);
    // 413 for a body past max_body_bytes, known from Content-Length or found while reading a
    // chunked body; the connection closes since the rest of the body stays unread.
    void send_body_too_large();
    // 431 for headers (or headers and trailers, `what`) past max_header_bytes; the connection
    // closes.
    void send_headers_too_large(std::string_view what);
    // 503 (queue_full, Retry-After) for a body that would take the bytes being received past
    // max_inflight_body_bytes: `asked` more were wanted. The connection closes.
    void send_over_budget(std::uint64_t asked);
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
    // Bounded (max_header_bytes + 64 KiB): Beast keeps a chunk header line, and a chunked
    // body's trailer section, whole in the buffer until it ends, and sets no limit of its own.
    beast::flat_buffer buffer_;
    std::shared_ptr<const transport_settings> settings_;
    std::shared_ptr<const request_handler> handler_;
    std::shared_ptr<transport_budget> budget_;
    std::optional<transport_budget::connection_slot> slot_;
    // Rebuilt for every request: Beast parsers are single-use, and the body and header limits
    // are set per message.
    std::optional<http::request_parser<http::string_body>> parser_;
    // The current request's body bytes (its Content-Length, or its chunks so far): given back
    // when its parser, which holds the body, is dropped.
    transport_budget::body_reservation body_bytes_;
    // The parser keeps a reference to it (Beast's on_chunk_header takes the callback by ref).
    std::function<void(std::uint64_t, beast::string_view, beast::error_code&)> chunk_header_;
    body_refusal body_refusal_ = body_refusal::none;
    std::uint64_t refused_chunk_bytes_ = 0; // the chunk the budget had no room for
    // How far buffer_ has been searched for the end of the headers.
    std::size_t header_searched_ = 0;
    // The raw bytes of the request line and headers, and their fields: trailers are counted
    // against max_header_bytes with them.
    std::size_t header_bytes_ = 0;
    std::size_t header_fields_ = 0;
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
    std::string client_; // the peer's address and port, for the log
    std::string origin_; // the request's Origin header, empty when it had none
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
