#pragma once

#include <halfway/server/http/http_problem.hpp>
#include <halfway/server/http/net.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace halfway::server {

using http_request = http::request<http::string_body>;

// What the transport (http_session) offers the request being answered on one connection. The
// route handlers see only this, never a socket, so they work over any stream the transport is
// instantiated for (TCP in the daemon, a socket pair in the HTTP fuzzer).
//
// Every call names the request by its serial number on the connection: a call for a request
// that has been answered already (a late timer, a job that finished after its client went
// away) finds another serial and is ignored. All calls are made on executor().
class connection {
public:
    virtual ~connection() = default;
    // The connection's strand: handlers post back onto it from other threads.
    virtual net::any_io_executor executor() = 0;
    // The /metrics and access-log label of the request: a route pattern, "static" or "other".
    virtual void label(std::uint64_t serial, std::string_view route) = 0;
    // Writes the answer. `close`: the connection ends after it.
    virtual void respond(std::uint64_t serial, response answer, bool close) = 0;
    // Until the answer is written: `on_gone` runs (once, on the strand) if the client closes or
    // resets the connection first; the connection is closed right after it.
    virtual void watch_for_disconnect(std::uint64_t serial, std::function<void()> on_gone) = 0;
    // `held` lives until the answer has been written (or the connection is gone).
    virtual void hold_until_written(std::uint64_t serial, std::shared_ptr<void> held) = 0;
    // A line in the access log about this request, apart from its answer's line.
    virtual void log(std::uint64_t serial, std::string_view text) = 0;
};

// One request and the means to answer it: what a route handler is given. It may answer at
// once or keep the exchange (it holds the connection) and answer later, on executor().
class exchange {
public:
    using clock = std::chrono::steady_clock;

    exchange(std::shared_ptr<connection> on, std::uint64_t serial, const http_request& message,
             std::string request_id, clock::time_point started)
        : connection_(std::move(on)), serial_(serial), request_(&message),
          path_(message.target().substr(0, message.target().find('?'))),
          request_id_(std::move(request_id)), started_(started) {}

    // Valid until the answer is given: the transport reuses it for the next request after.
    const http_request& message() const { return *request_; }
    // The target without its query.
    std::string_view path() const { return path_; }
    http::verb method() const { return request_->method(); }
    unsigned version() const { return request_->version(); }
    std::string_view request_id() const { return request_id_; }
    clock::time_point started() const { return started_; }
    // Milliseconds since the request's headers were read.
    double elapsed_ms() const;
    net::any_io_executor executor() const { return connection_->executor(); }

    void label(std::string_view route) const { connection_->label(serial_, route); }
    void respond(response answer, bool close = false) const {
        connection_->respond(serial_, std::move(answer), close);
    }
    void watch_for_disconnect(std::function<void()> on_gone) const {
        connection_->watch_for_disconnect(serial_, std::move(on_gone));
    }
    void hold_until_written(std::shared_ptr<void> held) const {
        connection_->hold_until_written(serial_, std::move(held));
    }
    void log(std::string_view text) const { connection_->log(serial_, text); }

private:
    std::shared_ptr<connection> connection_;
    std::uint64_t serial_;
    const http_request* request_;
    std::string_view path_;
    std::string request_id_;
    clock::time_point started_;
};

using exchange_ptr = std::shared_ptr<const exchange>;

// What the transport hands requests to, and tells about answers: halfway's routes
// (route_table.hpp) in the daemon. The transport knows no route.
class request_handler {
public:
    virtual ~request_handler() = default;
    // A fresh X-Request-Id for a request that brought no usable one.
    virtual std::string next_request_id() const = 0;
    // Whether the daemon is shutting down: every answer then ends its connection.
    virtual bool draining() const = 0;
    // What screen() answers for a request whose headers it refuses: the answer, and the
    // /metrics label it is counted under (a route pattern or "other").
    struct refusal {
        response answer;
        std::string_view route;
    };
    // The headers of a request that has a body are in, the body is not: nullopt when the
    // method and path name a route that takes this body, else the answer to give at once. The
    // transport then answers without reading the body (and without 100 Continue) and closes.
    virtual std::optional<refusal> screen(const http_request& headers) const = 0;
    // The request's headers and body are in: answer it, now or later, through `request`.
    virtual void handle(exchange_ptr request) const = 0;
    // An answer is about to be written: `route` is the label the handler gave (or "other").
    virtual void answered(std::string_view route, unsigned status, double ms) const = 0;
    // Every answer, whatever wrote it (a route, screen(), the transport's own refusals), just
    // before it is written: headers that depend on the request's Origin (empty when it had
    // none, or its headers could not be read), such as CORS's.
    virtual void decorate(std::string_view origin, response& answer) const {
        (void)origin;
        (void)answer;
    }
    // The connections being served went up (+1, one admitted) or down (-1, one ended): the
    // halfway_connections gauge. A connection refused past max_connections is never counted.
    virtual void connections_changed(int change) const = 0;
};

} // namespace halfway::server
