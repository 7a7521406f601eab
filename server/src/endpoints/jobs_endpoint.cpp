#include "endpoints.hpp"

#include <halfway/server/http_negotiation.hpp>
#include <halfway/server/responses.hpp>

namespace halfway::server::endpoints {

namespace {

constexpr std::string_view jobs_prefix = "/v1/jobs/";
constexpr std::string_view image_suffix = "/image";

std::string location_of(std::string_view id) {
    return std::string(jobs_prefix) + std::string(id);
}

response no_such_job(std::string_view id, unsigned version) {
    return problem_response(protocol::error_code::not_found,
                            "no job " + std::string(id) + " (unknown, or its result expired)",
                            version);
}

} // namespace

void post_job(const state_ptr& state, const exchange_ptr& request) {
    accept_render_request(state, request, [state, request](render_request accepted) {
        const auto now = std::chrono::steady_clock::now();
        auto ticket = std::make_shared<job_ticket>(now + accepted.deadline);
        const std::string id =
            state->jobs.add(ticket, accepted.format, std::move(accepted.etag), now);
        render_job job;
        job.scene = std::move(accepted.scene);
        job.format = accepted.format;
        job.enqueued = now;
        job.cost_ms = accepted.cost_ms;
        job.bytes = accepted.bytes;
        job.ticket = std::move(ticket);
        // On the worker thread, straight into the (thread-safe) store. The token keeps the drain
        // waiting for the job for as long as the job exists, queued or running.
        job.complete = [jobs = &state->jobs, id,
                        token = std::make_shared<in_flight_token>(state->renders_in_flight)](
                           job_outcome outcome) {
            jobs->finish(id, std::move(outcome), std::chrono::steady_clock::now());
        };
        if (state->queue.try_push(std::move(job)) != job_queue::push_result::queued) {
            state->jobs.forget(id);
            state->metrics.count_rejected();
            request->respond(queue_refused_response(state->draining.load(), state->queue.capacity(),
                                                    request->version()),
                             state->draining.load());
            return;
        }
        const std::string location = location_of(id);
        auto answer = json_response(http::status::accepted,
                                    {{"id", id},
                                     {"status", "queued"},
                                     {"href", location},
                                     {"image", location + std::string(image_suffix)}},
                                    request->version());
        answer.set(http::field::location, location);
        request->respond(std::move(answer));
    });
}

void job(const state_ptr& state, const exchange_ptr& request, std::string_view id) {
    const auto now = std::chrono::steady_clock::now();
    const auto version = request->version();
    const std::string key(id);
    if (request->method() == http::verb::delete_) {
        if (state->jobs.remove(key, now) == job_store::delete_result::not_found) {
            request->respond(no_such_job(key, version));
            return;
        }
        request->respond(response{http::status::no_content, version});
        return;
    }
    const auto found = state->jobs.find(key, now);
    if (!found) {
        request->respond(no_such_job(key, version));
        return;
    }
    const std::string location = location_of(key);
    nlohmann::json status{{"id", key},
                          {"status", status_name(found->phase)},
                          {"media_type", renderer::media_type(found->format)},
                          {"href", location}};
    if (found->queue_ms) {
        status["queue_ms"] = *found->queue_ms;
    }
    if (found->render_ms) {
        status["render_ms"] = *found->render_ms;
    }
    if (found->encode_ms) {
        status["encode_ms"] = *found->encode_ms;
    }
    if (found->phase == job_phase::done) {
        status["image"] = location + std::string(image_suffix);
    }
    if (!found->tessellation.empty()) {
        status["tessellation"] = found->tessellation;
    }
    if (found->error) {
        const protocol::fault fault{*found->error, std::nullopt, found->detail};
        status["error"] = protocol::problem_document(std::span(&fault, 1));
    }
    request->respond(json_response(http::status::ok, status, version));
}

void job_image(const state_ptr& state, const exchange_ptr& request, std::string_view id) {
    const auto version = request->version();
    const std::string key(id);
    const auto found = state->jobs.find(key, std::chrono::steady_clock::now());
    if (!found) {
        request->respond(no_such_job(key, version));
        return;
    }
    switch (found->phase) {
    case job_phase::queued:
    case job_phase::running: {
        auto answer =
            problem_response(protocol::error_code::not_ready,
                             "job " + key + " is " + std::string(status_name(found->phase)) +
                                 "; poll " + location_of(key),
                             version);
        answer.set(http::field::retry_after, "1");
        request->respond(std::move(answer));
        return;
    }
    case job_phase::cancelled:
        request->respond(problem_response(protocol::error_code::not_found,
                                          "job " + key + " was cancelled and has no image",
                                          version));
        return;
    case job_phase::failed:
    case job_phase::deadline_exceeded:
        request->respond(
            problem_response(found->error.value_or(protocol::error_code::render_failed),
                             "job " + key + " failed: " + found->detail, version));
        return;
    case job_phase::done:
        break;
    }
    const auto& message = request->message();
    if (!accepts(message[http::field::accept], found->format)) {
        request->respond(problem_response(protocol::error_code::not_acceptable,
                                          "job " + key + " was rendered as " +
                                              std::string(renderer::media_type(found->format)) +
                                              ", which the Accept header refuses",
                                          version));
        return;
    }
    if (const auto tags = message[http::field::if_none_match];
        !tags.empty() && if_none_match_matches(tags, found->etag)) {
        request->respond(not_modified_response(found->etag, version));
        return;
    }
    request->respond(
        image_response({.bytes = *found->image,
                        .format = found->format,
                        .etag = found->etag,
                        .timing = server_timing({{"queue", found->queue_ms.value_or(0)},
                                                 {"render", found->render_ms.value_or(0)},
                                                 {"encode", found->encode_ms.value_or(0)}}),
                        .tessellation = found->tessellation,
                        .shading_error = found->shading_error},
                       version));
}

} // namespace halfway::server::endpoints
