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
// holds a shared_ptr, so the session lives exactly as long as a read, a write or a timer is
// pending, and no longer. A queued render job holds it only weakly: while the job waits, the
// deadline timer and a read that watches for the client going away hold the session, and once
// the client is gone nothing does, so a job that finishes late finds no session and is dropped.
//
// Threading: the socket was accepted onto its own strand (make_strand in the listener), so every
// handler of this session runs on that strand and the members need no lock. A render worker
// never touches the session: it posts the outcome onto the strand (on_render_done).
//
// One request at a time: the next request is parsed only once the answer to this one is
// written, so there is at most one response_. Bytes of a pipelined next request that arrive
// while a render waits are kept in buffer_ for the parser.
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
    // 405 for route_, with the methods it serves in Allow.
    void send_method_not_allowed(std::string_view allow);
    // What POST /v1/render and POST /v1/jobs both check before anything is queued: the media
    // types, the deadline header and the scene. On a fault it has answered and returns nullopt.
    struct render_request {
        protocol::scene scene;
        renderer::image_format format = renderer::image_format::png;
        std::string etag;
        std::chrono::milliseconds deadline{0};
    };
    std::optional<render_request>
    accept_render_request(const http::request<http::string_body>& request);
    void handle_render(const http::request<http::string_body>& request);
    // Renders render_scene_ for render_ticket_: follows an identical render in flight
    // (render_flights.hpp), or leads one and queues its job. False when the queue refused the
    // job; the caller answers 503 then.
    bool dispatch_render();
    void on_render_done(const std::shared_ptr<const job_outcome>& outcome,
                        const std::shared_ptr<job_ticket>& ticket);
    // A follower's landing: the leader's outcome, or null when it must render for itself.
    void on_flight_landed(const std::shared_ptr<const job_outcome>& outcome,
                          const std::shared_ptr<job_ticket>& ticket);
    // 200 with the image of `outcome`, or its problem document; `cache` is Halfway-Cache's
    // value and `timing` the Server-Timing header.
    response outcome_response(const job_outcome& outcome, std::string_view cache,
                              const std::string& timing) const;
    response queue_refused_response();
    void on_render_deadline(beast::error_code ec);
    // Answers the pending render (its outcome or a 504), once the watch read has stopped.
    void finish_render(response answer);
    // While a render waits: a read that learns of the client going away (end of stream, reset)
    // and keeps whatever a pipelining client sends for the parser.
    void do_watch();
    void on_watch(beast::error_code ec, std::size_t bytes);
    void handle_jobs_post(const http::request<http::string_body>& request);
    void handle_job(std::string_view id, bool image,
                    const http::request<http::string_body>& request);
    // 503 queue_full (with Retry-After) for a job the queue refused.
    void send_queue_refused();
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

    // The /v1/render job this session waits for; null when none. A follower's ticket is its
    // own (never queued): it decides only how this session's answer ends.
    std::shared_ptr<job_ticket> render_ticket_;
    bool following_ = false;
    // A follower's scene, kept in case the leader's job ends without an outcome to share.
    std::optional<protocol::scene> render_scene_;
    std::string render_etag_;
    renderer::image_format render_format_ = renderer::image_format::png;
    std::chrono::milliseconds render_deadline_{0};
    net::steady_timer deadline_timer_;
    bool watching_ = false;
    // An answer that waits for the watch read to return from its cancel before it is written.
    std::optional<response> parked_answer_;
    std::array<char, 4096> discard_{};
};

} // namespace halfway::server
