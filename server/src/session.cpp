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
constexpr std::string_view jobs_path = "/v1/jobs";
constexpr std::string_view jobs_prefix = "/v1/jobs/";
constexpr std::string_view image_suffix = "/image";
// The per-request deadline, in whole milliseconds from 1 to limits.deadline_ms (the default).
constexpr std::string_view deadline_header = "Halfway-Deadline-Ms";
// What "auto" slices and stacks became: "objects/0=146x73;predicted=0.81;max_error=1".
constexpr std::string_view tessellation_header = "Halfway-Tessellation";
// "hit" when a /v1/render was answered from the result cache, "miss" when it was rendered.
constexpr std::string_view cache_header = "Halfway-Cache";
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
    : stream_(std::move(socket)), state_(std::move(state)),
      deadline_timer_(stream_.get_executor()) {}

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

void session::send_method_not_allowed(std::string_view allow) {
    auto answer = problem_response(protocol::error_code::method_not_allowed,
                                   method_ + " is not allowed on " + route_, version_);
    answer.set(http::field::allow, allow);
    send(std::move(answer));
}

void session::handle_request() {
    const auto& request = parser_->get();
    const auto method = request.method();
    if (path_ == render_path) {
        route_ = path_;
        if (method != http::verb::post) {
            send_method_not_allowed("POST");
            return;
        }
        handle_render(request);
        return;
    }
    if (path_ == jobs_path) {
        route_ = path_;
        if (method != http::verb::post) {
            send_method_not_allowed("POST");
            return;
        }
        handle_jobs_post(request);
        return;
    }
    if (path_.rfind(jobs_prefix, 0) == 0) {
        std::string_view id = std::string_view(path_).substr(jobs_prefix.size());
        const bool image = id.size() > image_suffix.size() &&
                           id.substr(id.size() - image_suffix.size()) == image_suffix;
        if (image) {
            id.remove_suffix(image_suffix.size());
        }
        // Anything else under /v1/jobs/ (a deeper path, an empty id) is no resource: 404 with
        // route "other" like every unknown path.
        if (!id.empty() && id.find('/') == std::string_view::npos) {
            route_ = image ? "/v1/jobs/{id}/image" : "/v1/jobs/{id}";
            const bool allowed = method == http::verb::get || method == http::verb::head ||
                                 (!image && method == http::verb::delete_);
            if (!allowed) {
                send_method_not_allowed(image ? "GET, HEAD" : "GET, HEAD, DELETE");
                return;
            }
            handle_job(id, image, request);
            return;
        }
    }
    if (std::find(get_paths.begin(), get_paths.end(), path_) != get_paths.end()) {
        route_ = path_;
        if (method != http::verb::get && method != http::verb::head) {
            send_method_not_allowed("GET, HEAD");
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

std::optional<session::render_request>
session::accept_render_request(const http::request<http::string_body>& request) {
    if (!is_json_media_type(request[http::field::content_type])) {
        send(problem_response(protocol::error_code::unsupported_media_type,
                              "a scene is sent as Content-Type: application/json", version_));
        return std::nullopt;
    }
    const auto format = negotiate_format(request[http::field::accept]);
    if (!format) {
        send(problem_response(protocol::error_code::not_acceptable,
                              "supported media types: image/png, image/x-exr, image/tiff",
                              version_));
        return std::nullopt;
    }
    const std::uint32_t deadline_limit = state_->config.limits.deadline_ms;
    std::uint32_t deadline_ms = deadline_limit;
    if (const auto text = request[deadline_header]; !text.empty()) {
        const auto asked = parse_deadline_ms(text, deadline_limit);
        if (!asked) {
            send(problem_response(protocol::error_code::invalid_value,
                                  std::string(deadline_header) +
                                      " must be a whole number of milliseconds from 1 to " +
                                      std::to_string(deadline_limit) + " (deadline_ms), got '" +
                                      std::string(text.substr(0, 64)) + "'",
                                  version_));
            return std::nullopt;
        }
        deadline_ms = *asked;
    }
    // Validation on the I/O thread, before anything is queued: a worker only sees good scenes.
    auto parsed = protocol::parse_scene(request.body(), state_->config.limits, &state_->meshes);
    if (!parsed.value) {
        send(problem_response(parsed.faults, version_));
        return std::nullopt;
    }
    render_request accepted;
    accepted.etag =
        make_etag(protocol::content_hash(*parsed.value), *format, app_state::renderer_version());
    accepted.scene = std::move(*parsed.value);
    accepted.format = *format;
    accepted.deadline = std::chrono::milliseconds(deadline_ms);
    return accepted;
}

response session::queue_refused_response() {
    state_->metrics.count_rejected();
    auto answer = problem_response(
        protocol::error_code::queue_full,
        state_->draining.load() ? std::string("the daemon is shutting down")
                                : "the render queue is full (" +
                                      std::to_string(state_->queue.capacity()) + " jobs waiting)",
        version_);
    answer.set(http::field::retry_after, "1");
    return answer;
}

void session::send_queue_refused() {
    send(queue_refused_response(), state_->draining.load());
}

void session::handle_render(const http::request<http::string_body>& request) {
    auto accepted = accept_render_request(request);
    if (!accepted) {
        return;
    }
    if (const auto tags = request[http::field::if_none_match];
        !tags.empty() && if_none_match_matches(tags, accepted->etag)) {
        response answer{http::status::not_modified, version_};
        answer.set(http::field::etag, accepted->etag);
        send(std::move(answer));
        return;
    }

    // The same ETag means the same bytes (protocol.md section 8): answer from the cache.
    if (const auto hit = state_->results.find(accepted->etag)) {
        state_->metrics.count_result_cache(true);
        response answer{http::status::ok, version_};
        answer.set(http::field::content_type, renderer::media_type(accepted->format));
        answer.set(http::field::etag, accepted->etag);
        answer.set("Server-Timing",
                   "cache;dur=" + format_ms(std::chrono::duration<double, std::milli>(
                                                std::chrono::steady_clock::now() - started_)
                                                .count()));
        answer.set(cache_header, "hit");
        if (!hit->tessellation.empty()) {
            answer.set(tessellation_header, hit->tessellation);
        }
        answer.body() = *hit->image;
        answer.prepare_payload();
        send(std::move(answer));
        return;
    }
    state_->metrics.count_result_cache(false);

    render_ticket_ =
        std::make_shared<job_ticket>(std::chrono::steady_clock::now() + accepted->deadline);
    render_etag_ = std::move(accepted->etag);
    render_format_ = accepted->format;
    render_deadline_ = accepted->deadline;
    render_scene_ = std::move(accepted->scene);
    // Counted before the push: a worker may finish the job before try_push even returns.
    in_flight_.emplace(state_->renders_in_flight);
    if (!dispatch_render()) {
        render_ticket_.reset();
        in_flight_.reset();
        send_queue_refused();
        return;
    }
    deadline_timer_.expires_at(render_ticket_->deadline());
    deadline_timer_.async_wait(
        beast::bind_front_handler(&session::on_render_deadline, shared_from_this()));
    do_watch();
}

bool session::dispatch_render() {
    const auto executor = stream_.get_executor();
    const auto ticket = render_ticket_;
    // Landings and completions run on a worker thread (or the thread of whoever lands) and
    // only post: the session is touched on its strand alone. Weak holds: a session whose
    // client went away is kept alive by neither.
    following_ =
        state_->flights.join(render_etag_, [weak = weak_from_this(), executor,
                                            ticket](std::shared_ptr<const job_outcome> outcome) {
            net::post(executor, [weak, ticket, outcome = std::move(outcome)] {
                if (const auto self = weak.lock()) {
                    self->on_flight_landed(outcome, ticket);
                }
            });
        });
    state_->metrics.count_single_flight(following_);
    if (following_) {
        return true;
    }
    render_job job;
    job.scene = std::move(*render_scene_);
    render_scene_.reset();
    job.format = render_format_;
    job.enqueued = std::chrono::steady_clock::now();
    job.ticket = ticket;
    job.complete = [weak = weak_from_this(), executor, ticket, etag = render_etag_,
                    flights = &state_->flights, results = &state_->results](job_outcome finished) {
        auto outcome = std::make_shared<const job_outcome>(std::move(finished));
        if (!outcome->error) {
            // Cached before the flight lands, so that an identical request from now on finds
            // the image in one place or the other.
            results->insert(etag, {std::make_shared<const std::string>(outcome->bytes.begin(),
                                                                       outcome->bytes.end()),
                                   outcome->tessellation});
        }
        // A deadline is the leader's own; the followers' may be later.
        flights->land(etag, outcome->error == protocol::error_code::deadline_exceeded ? nullptr
                                                                                      : outcome);
        net::post(executor, [weak, ticket, outcome] {
            if (const auto self = weak.lock()) {
                self->on_render_done(outcome, ticket);
            }
        });
    };
    if (state_->queue.try_push(std::move(job)) != job_queue::push_result::queued) {
        state_->flights.land(render_etag_, nullptr);
        return false;
    }
    return true;
}

void session::on_flight_landed(const std::shared_ptr<const job_outcome>& outcome,
                               const std::shared_ptr<job_ticket>& ticket) {
    if (ticket != render_ticket_) {
        return; // answered already (its deadline) or the client went away
    }
    if (!outcome) {
        // The leader's job ended without an outcome to share: render for ourselves, within
        // our own deadline, which keeps running.
        if (!dispatch_render() && render_ticket_->try_finish(job_phase::cancelled)) {
            finish_render(queue_refused_response());
        }
        return;
    }
    if (!render_ticket_->try_finish(outcome->error ? job_phase::failed : job_phase::done)) {
        return;
    }
    const double waited =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    finish_render(outcome_response(*outcome, "joined", "flight;dur=" + format_ms(waited)));
}

void session::do_watch() {
    watching_ = true;
    // No stream timeout while watching: the deadline timer bounds the wait.
    stream_.expires_never();
    stream_.async_read_some(buffer_.prepare(1024),
                            beast::bind_front_handler(&session::on_watch, shared_from_this()));
}

void session::on_watch(beast::error_code ec, std::size_t bytes) {
    watching_ = false;
    if (!ec) {
        buffer_.commit(bytes);
    }
    if (parked_answer_) {
        auto answer = std::move(*parked_answer_);
        parked_answer_.reset();
        send(std::move(answer));
        return;
    }
    if (!render_ticket_) {
        return;
    }
    if (!ec) {
        // A pipelining client: its next request waits in buffer_. Keep watching while that
        // stays small; past it the wait goes on unwatched, bounded by the deadline.
        if (buffer_.size() < state_->config.max_header_bytes) {
            do_watch();
        }
        return;
    }
    // End of stream or a reset: the client has gone. Its job is cancelled unless it already
    // ended, and the connection closes now.
    // A follower's ticket was never a job: nothing to count, and its leader flies on.
    if (render_ticket_->try_finish(job_phase::cancelled) && !following_) {
        state_->metrics.count_cancelled(metrics_registry::cancel_reason::disconnect);
        state_->flights.land(render_etag_, nullptr);
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_)
            .count();
    std::cerr << (method_ + " " + path_ + " - " + format_ms(ms) + " ms id=" + request_id_ +
                  " client went away: job cancelled\n")
              << std::flush;
    render_ticket_.reset();
    render_scene_.reset();
    deadline_timer_.cancel();
    in_flight_.reset();
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.close();
}

void session::on_render_deadline(beast::error_code ec) {
    if (ec || !render_ticket_) {
        return;
    }
    // The worker may have ended the job a moment ago: then its outcome is on the way.
    if (!render_ticket_->try_finish(job_phase::deadline_exceeded)) {
        return;
    }
    if (!following_) {
        state_->metrics.count_deadline_exceeded();
        state_->flights.land(render_etag_, nullptr);
    }
    finish_render(problem_response(protocol::error_code::deadline_exceeded,
                                   "queue wait plus render did not end within the deadline of " +
                                       std::to_string(render_deadline_.count()) + " ms",
                                   version_));
}

void session::on_render_done(const std::shared_ptr<const job_outcome>& outcome,
                             const std::shared_ptr<job_ticket>& ticket) {
    if (ticket != render_ticket_) {
        return; // answered already (its deadline) or the client went away
    }
    finish_render(outcome_response(*outcome, "miss",
                                   "queue;dur=" + format_ms(outcome->queue_ms) +
                                       ", render;dur=" + format_ms(outcome->render_ms) +
                                       ", encode;dur=" + format_ms(outcome->encode_ms)));
}

response session::outcome_response(const job_outcome& outcome, std::string_view cache,
                                   const std::string& timing) const {
    if (outcome.error) {
        return problem_response(*outcome.error, outcome.detail, version_);
    }
    response answer{http::status::ok, version_};
    answer.set(http::field::content_type, renderer::media_type(render_format_));
    answer.set(http::field::etag, render_etag_);
    answer.set("Server-Timing", timing);
    if (!outcome.tessellation.empty()) {
        answer.set(tessellation_header, outcome.tessellation);
    }
    answer.set(cache_header, cache);
    answer.body().assign(outcome.bytes.begin(), outcome.bytes.end());
    answer.prepare_payload();
    return answer;
}

void session::finish_render(response answer) {
    render_ticket_.reset();
    render_scene_.reset();
    deadline_timer_.cancel();
    if (watching_) {
        // A read is pending on the socket and the parser needs it back: cancel it and answer
        // from its handler (on_watch).
        parked_answer_ = std::move(answer);
        stream_.socket().cancel();
        return;
    }
    send(std::move(answer));
}

void session::handle_jobs_post(const http::request<http::string_body>& request) {
    auto accepted = accept_render_request(request);
    if (!accepted) {
        return;
    }
    const auto now = std::chrono::steady_clock::now();
    auto ticket = std::make_shared<job_ticket>(now + accepted->deadline);
    const std::string id =
        state_->jobs.add(ticket, accepted->format, std::move(accepted->etag), now);
    render_job job;
    job.scene = std::move(accepted->scene);
    job.format = accepted->format;
    job.enqueued = now;
    job.ticket = std::move(ticket);
    // On the worker thread, straight into the (thread-safe) store. The token keeps the drain
    // waiting for the job for as long as the job exists, queued or running.
    job.complete = [jobs = &state_->jobs, id,
                    token = std::make_shared<in_flight_token>(state_->renders_in_flight)](
                       job_outcome outcome) {
        jobs->finish(id, std::move(outcome), std::chrono::steady_clock::now());
    };
    if (state_->queue.try_push(std::move(job)) != job_queue::push_result::queued) {
        state_->jobs.forget(id);
        send_queue_refused();
        return;
    }
    const std::string location = std::string(jobs_prefix) + id;
    auto answer = json_response(http::status::accepted,
                                {{"id", id},
                                 {"status", "queued"},
                                 {"href", location},
                                 {"image", location + std::string(image_suffix)}},
                                version_);
    answer.set(http::field::location, location);
    send(std::move(answer));
}

void session::handle_job(std::string_view id, bool image,
                         const http::request<http::string_body>& request) {
    const auto now = std::chrono::steady_clock::now();
    const std::string key(id);
    if (request.method() == http::verb::delete_) {
        if (state_->jobs.remove(key, now) == job_store::delete_result::not_found) {
            send(problem_response(protocol::error_code::not_found,
                                  "no job " + key + " (unknown, or its result expired)", version_));
            return;
        }
        send(response{http::status::no_content, version_});
        return;
    }
    const auto job = state_->jobs.find(key, now);
    if (!job) {
        send(problem_response(protocol::error_code::not_found,
                              "no job " + key + " (unknown, or its result expired)", version_));
        return;
    }
    const std::string location = std::string(jobs_prefix) + key;
    if (!image) {
        nlohmann::json status{{"id", key},
                              {"status", status_name(job->phase)},
                              {"media_type", renderer::media_type(job->format)},
                              {"href", location}};
        if (job->queue_ms) {
            status["queue_ms"] = *job->queue_ms;
        }
        if (job->render_ms) {
            status["render_ms"] = *job->render_ms;
        }
        if (job->encode_ms) {
            status["encode_ms"] = *job->encode_ms;
        }
        if (job->phase == job_phase::done) {
            status["image"] = location + std::string(image_suffix);
        }
        if (!job->tessellation.empty()) {
            status["tessellation"] = job->tessellation;
        }
        if (job->error) {
            const protocol::fault fault{*job->error, std::nullopt, job->detail};
            status["error"] = protocol::problem_document(std::span(&fault, 1));
        }
        send_get_answer(json_response(http::status::ok, status, version_), request);
        return;
    }
    switch (job->phase) {
    case job_phase::queued:
    case job_phase::running: {
        auto answer = problem_response(
            protocol::error_code::not_ready,
            "job " + key + " is " + std::string(status_name(job->phase)) + "; poll " + location,
            version_);
        answer.set(http::field::retry_after, "1");
        send(std::move(answer));
        return;
    }
    case job_phase::cancelled:
        send(problem_response(protocol::error_code::not_found,
                              "job " + key + " was cancelled and has no image", version_));
        return;
    case job_phase::failed:
    case job_phase::deadline_exceeded:
        send(problem_response(job->error.value_or(protocol::error_code::render_failed),
                              "job " + key + " failed: " + job->detail, version_));
        return;
    case job_phase::done:
        break;
    }
    if (!accepts(request[http::field::accept], job->format)) {
        send(problem_response(protocol::error_code::not_acceptable,
                              "job " + key + " was rendered as " +
                                  std::string(renderer::media_type(job->format)) +
                                  ", which the Accept header refuses",
                              version_));
        return;
    }
    if (const auto tags = request[http::field::if_none_match];
        !tags.empty() && if_none_match_matches(tags, job->etag)) {
        response answer{http::status::not_modified, version_};
        answer.set(http::field::etag, job->etag);
        send(std::move(answer));
        return;
    }
    response answer{http::status::ok, version_};
    answer.set(http::field::content_type, renderer::media_type(job->format));
    answer.set(http::field::etag, job->etag);
    answer.set("Server-Timing", "queue;dur=" + format_ms(job->queue_ms.value_or(0)) +
                                    ", render;dur=" + format_ms(job->render_ms.value_or(0)) +
                                    ", encode;dur=" + format_ms(job->encode_ms.value_or(0)));
    if (!job->tessellation.empty()) {
        answer.set(tessellation_header, job->tessellation);
    }
    answer.body() = *job->image;
    answer.prepare_payload();
    send_get_answer(std::move(answer), request);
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
                                {"media_types", media_types_json()},
                                {"deadline_header", deadline_header}},
                               version_);
    } else if (path == "/metrics") {
        answer = response{http::status::ok, version_};
        answer.set(http::field::content_type, "text/plain; version=0.0.4; charset=utf-8");
        const auto now = std::chrono::steady_clock::now();
        answer.body() = state_->metrics.exposition(
            {.queue_depth = state_->queue.depth(),
             .busy_workers = state_->workers.busy_count(),
             .ready_workers = state_->workers.ready_count(),
             .result_store_bytes = state_->jobs.bytes(now),
             .stored_jobs = state_->jobs.size(now),
             .result_cache_bytes = state_->results.bytes(),
             .mesh_cache_bytes = state_->meshes.bytes(),
             .mesh_cache_hits = state_->meshes.hits(),
             .mesh_cache_misses = state_->meshes.misses(),
             .geometry_cache_bytes = state_->workers.geometry_cache_bytes()});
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
