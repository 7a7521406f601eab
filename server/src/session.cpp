#include "embedded.hpp"

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/server/http_negotiation.hpp>
#include <halfway/server/session.hpp>
#include <halfway/server/static_files.hpp>

#include <boost/beast/core/string.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>

namespace halfway::server {

namespace {

constexpr std::string_view render_path = "/v1/render";
constexpr std::array<std::string_view, 7> get_paths{
    "/healthz", "/readyz",         "/v1/info", "/v1/scene.schema.json", "/v1/default-scene.json",
    "/metrics", "/v1/openapi.json"};
// The /metrics route label of every file answer of --static: one label for the whole folder,
// so the label set stays bounded whatever paths clients ask for.
constexpr std::string_view static_route = "static";
// How long a closing connection keeps reading (and dropping) what the client still sends.
constexpr std::chrono::seconds close_drain_time{1};

// An X-Request-Id from the client is echoed when it is short visible ASCII; anything else is
// replaced by a fresh id, so logs and headers never carry control characters.
bool acceptable_request_id(std::string_view id) {
    return !id.empty() && id.size() <= 128 &&
           std::all_of(id.begin(), id.end(), [](char c) { return c > ' ' && c <= '~'; });
}

std::string format_ms(double ms) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", ms);
    return text;
}

response json_response(http::status status, const nlohmann::json& body, unsigned version,
                       std::string_view content_type = "application/json") {
    response answer{status, version};
    answer.set(http::field::content_type, content_type);
    answer.body() = body.dump();
    answer.prepare_payload();
    return answer;
}

nlohmann::json media_types_json() {
    nlohmann::json types = nlohmann::json::array();
    for (const auto format :
         {renderer::image_format::png, renderer::image_format::exr, renderer::image_format::tiff}) {
        types.push_back(renderer::media_type(format));
    }
    return types;
}

} // namespace

session::session(tcp::socket&& socket, std::shared_ptr<app_state> state)
    : stream_(std::move(socket)), state_(std::move(state)) {}

void session::run() {
    // The acceptor handed us the socket on its own thread; start on the session's strand so
    // that every handler from here on runs there.
    net::dispatch(stream_.get_executor(),
                  beast::bind_front_handler(&session::do_read_header, shared_from_this()));
}

void session::do_read_header() {
    parser_.emplace();
    parser_->body_limit(state_->config.limits.max_body_bytes);
    parser_->header_limit(state_->config.max_header_bytes);
    // One timer covers waiting for the request and receiving its headers: the header timeout
    // on a fresh connection, the keep-alive idle timeout between requests.
    stream_.expires_after(first_request_ ? state_->config.header_timeout
                                         : state_->config.idle_timeout);
    first_request_ = false;
    http::async_read_header(
        stream_, buffer_, *parser_,
        beast::bind_front_handler(&session::on_read_header, shared_from_this()));
}

void session::on_read_header(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == net::error::operation_aborted || ec == net::error::connection_reset) {
        // The client went away or idled past the timeout (the stream is closed by then).
        return;
    }
    started_ = std::chrono::steady_clock::now();
    request_id_ = state_->next_request_id();
    method_ = "-";
    path_ = "-";
    route_ = "other";
    version_ = 11;
    keep_alive_ = false;
    if (ec == http::error::header_limit) {
        send(problem_response(protocol::error_code::too_large,
                              "the request headers exceed the limit of " +
                                  std::to_string(state_->config.max_header_bytes) + " bytes",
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
    const auto& request = parser_->get();
    method_ = std::string(request.method_string());
    path_ = std::string(request.target().substr(0, request.target().find('?')));
    version_ = request.version();
    keep_alive_ = request.keep_alive();
    if (const auto id = request["X-Request-Id"]; acceptable_request_id(id)) {
        request_id_ = std::string(id);
    }
    if (ec == http::error::body_limit) {
        // Beast checks Content-Length against body_limit as soon as the headers are parsed:
        // answer before the body is read.
        send_body_too_large();
        return;
    }
    if (parser_->is_done()) {
        handle_request();
        return;
    }
    if (beast::iequals(request[http::field::expect], "100-continue")) {
        // Beast never answers Expect itself; curl waits a second for it on larger bodies.
        continue_ = http::response<http::empty_body>{http::status::continue_, version_};
        stream_.expires_after(state_->config.write_timeout);
        http::async_write(
            stream_, continue_,
            beast::bind_front_handler(&session::on_continue_written, shared_from_this()));
        return;
    }
    do_read_body();
}

void session::on_continue_written(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec) {
        return;
    }
    do_read_body();
}

void session::send_body_too_large() {
    send(problem_response(protocol::error_code::too_large,
                          "the request body exceeds max_body_bytes = " +
                              std::to_string(state_->config.limits.max_body_bytes),
                          version_),
         true);
}

void session::do_read_body() {
    stream_.expires_after(state_->config.body_timeout);
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&session::on_read_body, shared_from_this()));
}

void session::on_read_body(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec == http::error::body_limit) {
        send_body_too_large(); // a chunked body (no Content-Length) grew past the limit
        return;
    }
    if (ec) {
        return;
    }
    handle_request();
}

void session::handle_request() {
    const auto& request = parser_->get();
    const auto method = request.method();
    if (path_ == render_path) {
        route_ = path_;
        if (method != http::verb::post) {
            auto answer = problem_response(protocol::error_code::method_not_allowed,
                                           method_ + " is not allowed on " + path_, version_);
            answer.set(http::field::allow, "POST");
            send(std::move(answer));
            return;
        }
        handle_render(request);
        return;
    }
    if (std::find(get_paths.begin(), get_paths.end(), path_) != get_paths.end()) {
        route_ = path_;
        if (method != http::verb::get && method != http::verb::head) {
            auto answer = problem_response(protocol::error_code::method_not_allowed,
                                           method_ + " is not allowed on " + path_, version_);
            answer.set(http::field::allow, "GET, HEAD");
            send(std::move(answer));
            return;
        }
        answer_get(path_, request);
        return;
    }
    if (!state_->config.static_dir.empty() &&
        (method == http::verb::get || method == http::verb::head)) {
        answer_static(request);
        return;
    }
    send(problem_response(protocol::error_code::not_found, "no resource at " + path_, version_));
}

void session::handle_render(const http::request<http::string_body>& request) {
    if (!is_json_media_type(request[http::field::content_type])) {
        send(problem_response(protocol::error_code::unsupported_media_type,
                              "a scene is sent as Content-Type: application/json", version_));
        return;
    }
    const auto format = negotiate_format(request[http::field::accept]);
    if (!format) {
        send(problem_response(protocol::error_code::not_acceptable,
                              "supported media types: image/png, image/x-exr, image/tiff",
                              version_));
        return;
    }
    // Validation on the I/O thread, before anything is queued: a worker only sees good scenes.
    auto parsed = protocol::parse_scene(request.body(), state_->config.limits);
    if (!parsed.value) {
        send(problem_response(parsed.faults, version_));
        return;
    }
    std::string etag =
        make_etag(protocol::content_hash(*parsed.value), *format, app_state::renderer_version());
    if (const auto tags = request[http::field::if_none_match];
        !tags.empty() && if_none_match_matches(tags, etag)) {
        response answer{http::status::not_modified, version_};
        answer.set(http::field::etag, etag);
        send(std::move(answer));
        return;
    }

    render_job job;
    job.scene = std::move(*parsed.value);
    job.format = *format;
    job.enqueued = std::chrono::steady_clock::now();
    // The callback runs on the worker thread. It holds the session strongly, so the answer can
    // still be written when the job ends (a weak hold plus cancel-on-disconnect is not done
    // yet, docs/daemon.md), and it only posts: the session is touched on its strand alone.
    job.complete = [self = shared_from_this(), executor = stream_.get_executor(), etag,
                    format = *format](job_outcome outcome) {
        net::post(executor, [self, etag, format, outcome = std::move(outcome)]() mutable {
            self->on_render_done(std::move(outcome), etag, format);
        });
    };
    // Counted before the push: a worker may finish the job before try_push even returns.
    in_flight_.emplace(state_->renders_in_flight);
    switch (state_->queue.try_push(std::move(job))) {
    case job_queue::push_result::queued:
        return;
    case job_queue::push_result::full:
    case job_queue::push_result::closed: {
        in_flight_.reset();
        state_->metrics.count_rejected();
        const bool closed = state_->draining.load();
        auto answer = problem_response(protocol::error_code::queue_full,
                                       closed ? std::string("the daemon is shutting down")
                                              : "the render queue is full (" +
                                                    std::to_string(state_->queue.capacity()) +
                                                    " jobs waiting)",
                                       version_);
        answer.set(http::field::retry_after, "1");
        send(std::move(answer), closed);
        return;
    }
    }
}

void session::on_render_done(job_outcome outcome, const std::string& etag,
                             renderer::image_format format) {
    state_->metrics.count_finished(outcome);
    if (outcome.error) {
        send(problem_response(*outcome.error, outcome.detail, version_));
        return;
    }
    response answer{http::status::ok, version_};
    answer.set(http::field::content_type, renderer::media_type(format));
    answer.set(http::field::etag, etag);
    answer.set("Server-Timing", "queue;dur=" + format_ms(outcome.queue_ms) +
                                    ", render;dur=" + format_ms(outcome.render_ms) +
                                    ", encode;dur=" + format_ms(outcome.encode_ms));
    answer.body().assign(outcome.bytes.begin(), outcome.bytes.end());
    answer.prepare_payload();
    send(std::move(answer));
}

void session::answer_get(std::string_view path, const http::request<http::string_body>& request) {
    response answer;
    if (path == "/healthz") {
        answer = json_response(http::status::ok, {{"status", "ok"}}, version_);
    } else if (path == "/readyz") {
        const nlohmann::json report{{"workers", state_->workers.size()},
                                    {"ready_workers", state_->workers.ready_count()},
                                    {"busy_workers", state_->workers.busy_count()},
                                    {"queue_depth", state_->queue.depth()},
                                    {"queue_capacity", state_->queue.capacity()},
                                    {"draining", state_->draining.load()}};
        if (state_->ready()) {
            answer = json_response(http::status::ok, {{"status", "ready"}, {"report", report}},
                                   version_);
        } else {
            answer =
                problem_response(protocol::error_code::not_ready, "not ready: " + report.dump(),
                                 version_, http::status::service_unavailable);
        }
    } else if (path == "/v1/info") {
        const auto backend = state_->workers.backend();
        answer = json_response(http::status::ok,
                               {{"version", app_state::version()},
                                {"renderer_version", app_state::renderer_version()},
                                {"gl_vendor", backend.gl_vendor},
                                {"gl_renderer", backend.gl_renderer},
                                {"gl_version", backend.gl_version},
                                {"egl_platform", backend.platform},
                                {"device", backend.device},
                                {"workers", state_->workers.size()},
                                {"queue_capacity", state_->queue.capacity()},
                                {"limits", protocol::to_json(state_->config.limits)},
                                {"media_types", media_types_json()}},
                               version_);
    } else if (path == "/metrics") {
        answer = response{http::status::ok, version_};
        answer.set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
        answer.body() = state_->metrics.exposition({.queue_depth = state_->queue.depth(),
                                                    .busy_workers = state_->workers.busy_count(),
                                                    .result_store_bytes = 0});
        answer.prepare_payload();
    } else if (path == "/v1/openapi.json") {
        answer = response{http::status::ok, version_};
        answer.set(http::field::content_type, "application/json");
        answer.body() = std::string(openapi_json());
        answer.prepare_payload();
    } else if (path == "/v1/default-scene.json") {
        answer = response{http::status::ok, version_};
        answer.set(http::field::content_type, "application/json");
        answer.body() = std::string(protocol::default_scene_json());
        answer.prepare_payload();
    } else {
        answer = response{http::status::ok, version_};
        answer.set(http::field::content_type, "application/schema+json");
        answer.body() = std::string(protocol::scene_schema_json());
        answer.prepare_payload();
    }
    send_get_answer(std::move(answer), request);
}

void session::answer_static(const http::request<http::string_body>& request) {
    auto file = load_static_file(state_->config.static_dir, path_);
    if (!file) {
        // Also for a refused path (traversal, a symlink out of the folder): 404 says nothing
        // about what exists outside.
        send(
            problem_response(protocol::error_code::not_found, "no resource at " + path_, version_));
        return;
    }
    route_ = static_route;
    response answer{http::status::ok, version_};
    answer.set(http::field::content_type, file->content_type);
    answer.set("X-Content-Type-Options", "nosniff");
    answer.set(http::field::cache_control, "no-cache");
    answer.body() = std::move(file->body);
    answer.prepare_payload();
    send_get_answer(std::move(answer), request);
}

void session::send_get_answer(response answer, const http::request<http::string_body>& request) {
    if (request.method() == http::verb::head) {
        // The headers of the GET answer, Content-Length included, without its body.
        const auto length = answer.body().size();
        answer.body().clear();
        answer.content_length(length);
    }
    send(std::move(answer));
}

void session::send(response answer, bool close) {
    response_ = std::move(answer);
    response_.version(version_);
    response_.set(http::field::server, "halfwayd/" + std::string(app_state::version()));
    response_.set("X-Request-Id", request_id_);
    // While draining every answer ends its connection, so clients move to another instance.
    response_.keep_alive(keep_alive_ && !close && !state_->draining.load());

    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    // One line per request, written with one call so that lines never interleave.
    const std::string line = method_ + " " + path_ + " " + std::to_string(response_.result_int()) +
                             " " + format_ms(ms) + " ms id=" + request_id_ + "\n";
    std::cerr << line << std::flush;
    // Counted here, once per answer, before it is written: a client that has read an answer
    // finds it in the next scrape. Every 404 is "other", whatever the path.
    state_->metrics.count_request(response_.result() == http::status::not_found
                                      ? std::string_view("other")
                                      : std::string_view(route_),
                                  response_.result_int(), ms);

    stream_.expires_after(state_->config.write_timeout);
    http::async_write(stream_, response_,
                      beast::bind_front_handler(&session::on_write, shared_from_this()));
}

void session::on_write(beast::error_code ec, std::size_t /*bytes*/) {
    in_flight_.reset();
    if (ec) {
        return;
    }
    if (response_.need_eof()) {
        do_close();
        return;
    }
    do_read_header();
}

void session::do_close() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.expires_after(close_drain_time);
    stream_.async_read_some(net::buffer(discard_),
                            beast::bind_front_handler(&session::on_drain, shared_from_this()));
}

void session::on_drain(beast::error_code ec, std::size_t /*bytes*/) {
    if (ec) {
        // End of stream, the drain timeout or a reset: the session ends and closes the socket.
        return;
    }
    stream_.async_read_some(net::buffer(discard_),
                            beast::bind_front_handler(&session::on_drain, shared_from_this()));
}

} // namespace halfway::server
