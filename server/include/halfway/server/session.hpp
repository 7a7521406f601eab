#pragma once

#include <halfway/server/app_state.hpp>
#include <halfway/server/http_problem.hpp>
#include <halfway/server/net.hpp>

#include <array>
#include <chrono>
#include <memory>
#include <optional>
#include <string>

namespace halfway::server {

// One HTTP/1.1 connection, in the style of Beast's async server examples.
//
// Lifetime: the session owns itself through shared_from_this. Every pending operation's handler
// holds a shared_ptr, and so does a queued render job's completion callback, so the session
// lives exactly as long as a read, a write or one of its jobs is pending, and no longer.
//
// Threading: the socket was accepted onto its own strand (make_strand in the listener), so every
// handler of this session runs on that strand and the members need no lock. A render worker
// never touches the session: it posts the outcome onto the strand (on_render_done).
//
// One request at a time: the next request is read only once the answer to this one is
// written, so there is no pipelining and at most one response_ exists.
class session : public std::enable_shared_from_this<session> {
public:
    session(tcp::socket&& socket, std::shared_ptr<app_state> state);
    void run();

private:
    void do_read_header();
    void on_read_header(beast::error_code ec, std::size_t bytes);
    void on_continue_written(beast::error_code ec, std::size_t bytes);
    void do_read_body();
    void on_read_body(beast::error_code ec, std::size_t bytes);

    void handle_request();
    void handle_render(const http::request<http::string_body>& request);
    void on_render_done(job_outcome outcome, const std::string& etag,
                        renderer::image_format format);
    void answer_get(std::string_view path, const http::request<http::string_body>& request);
    // A file of --static, or 404.
    void answer_static(const http::request<http::string_body>& request);
    // send(), with the body dropped (Content-Length kept) when the request was HEAD.
    void send_get_answer(response answer, const http::request<http::string_body>& request);

    // Sends response_ after adding the headers every answer carries. `close`: the connection
    // ends after it (the body was not read, or the protocol state is unknown).
    void send(response answer, bool close = false);
    // 413 for a body past max_body_bytes, known from Content-Length or found while reading a
    // chunked body; the connection closes since the rest of the body stays unread.
    void send_body_too_large();
    void on_write(beast::error_code ec, std::size_t bytes);
    // Half-closes, then reads and drops what the client still sends for a short while, so that
    // unread request bytes do not make the kernel reset the connection before the client has
    // read our answer (a 413 sent before the body).
    void do_close();
    void on_drain(beast::error_code ec, std::size_t bytes);

    beast::tcp_stream stream_;
    beast::flat_buffer buffer_;
    std::shared_ptr<app_state> state_;
    // Rebuilt for every request: Beast parsers are single-use, and the body and header limits
    // are set per message.
    std::optional<http::request_parser<http::string_body>> parser_;
    http::response<http::empty_body> continue_;
    response response_;
    bool first_request_ = true;

    // The request being answered, for the answer's headers and the log line.
    std::string request_id_;
    std::string method_;
    std::string path_;
    // The /metrics route label: a route template, "static" or "other"; never the raw path.
    std::string route_ = "other";
    bool keep_alive_ = true;
    unsigned version_ = 11;
    std::chrono::steady_clock::time_point started_;
    std::optional<in_flight_token> in_flight_;
    std::array<char, 4096> discard_{};
};

} // namespace halfway::server
