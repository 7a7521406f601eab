#include "endpoints/endpoints.hpp"

#include <halfway/server/http/http_negotiation.hpp>
#include <halfway/server/http/responses.hpp>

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

// 503 with Retry-After: the queue (or the shared stream) is full, the daemon is shutting down,
// or the shared job store cannot be reached.
response refusal_response(const job_refusal& refusal, unsigned version) {
    auto answer = problem_response(refusal.why == job_refusal::kind::unavailable
                                       ? protocol::error_code::job_store_unavailable
                                       : protocol::error_code::queue_full,
                                   refusal.detail, version);
    answer.set(http::field::retry_after, "1");
    return answer;
}

void answer_status(const exchange& request, const std::string& key, const find_answer& answer) {
    const auto version = request.version();
    if (answer.refusal) {
        request.respond(refusal_response(*answer.refusal, version));
        return;
    }
    if (!answer.job) {
        request.respond(no_such_job(key, version));
        return;
    }
    request.respond(
        json_response(http::status::ok, job_status_document(key, *answer.job), version));
}

void answer_image(const exchange& request, const std::string& key, const find_answer& answer) {
    const auto version = request.version();
    if (answer.refusal) {
        request.respond(refusal_response(*answer.refusal, version));
        return;
    }
    if (!answer.job) {
        request.respond(no_such_job(key, version));
        return;
    }
    const auto& found = answer.job;
    switch (found->phase) {
    case job_phase::queued:
    case job_phase::running: {
        auto not_ready =
            problem_response(protocol::error_code::not_ready,
                             "job " + key + " is " + std::string(status_name(found->phase)) +
                                 "; poll " + location_of(key),
                             version);
        not_ready.set(http::field::retry_after, "1");
        request.respond(std::move(not_ready));
        return;
    }
    case job_phase::cancelled:
        request.respond(problem_response(protocol::error_code::not_found,
                                         "job " + key + " was cancelled and has no image",
                                         version));
        return;
    case job_phase::failed:
    case job_phase::deadline_exceeded:
        request.respond(problem_response(found->error.value_or(protocol::error_code::render_failed),
                                         "job " + key + " failed: " + found->detail, version));
        return;
    case job_phase::done:
        break;
    }
    const auto& message = request.message();
    if (!accepts(message[http::field::accept], found->format)) {
        request.respond(problem_response(protocol::error_code::not_acceptable,
                                         "job " + key + " was rendered as " +
                                             std::string(renderer::media_type(found->format)) +
                                             ", which the Accept header refuses",
                                         version));
        return;
    }
    if (const auto tags = message[http::field::if_none_match];
        !tags.empty() && if_none_match_matches(tags, found->etag)) {
        request.respond(not_modified_response(found->etag, version));
        return;
    }
    request.respond(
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

} // namespace

nlohmann::json job_status_document(std::string_view id, const job_store::job_view& job) {
    const std::string location = location_of(id);
    nlohmann::json status{{"id", std::string(id)},
                          {"status", status_name(job.phase)},
                          {"media_type", renderer::media_type(job.format)},
                          {"href", location}};
    if (job.queue_ms) {
        status["queue_ms"] = *job.queue_ms;
    }
    if (job.render_ms) {
        status["render_ms"] = *job.render_ms;
    }
    if (job.encode_ms) {
        status["encode_ms"] = *job.encode_ms;
    }
    if (job.phase == job_phase::done) {
        status["image"] = location + std::string(image_suffix);
    }
    if (!job.tessellation.empty()) {
        status["tessellation"] = job.tessellation;
    }
    if (job.error) {
        const protocol::fault fault{*job.error, std::nullopt, job.detail};
        status["error"] = protocol::problem_document(std::span(&fault, 1));
    }
    return status;
}

void post_job(const state_ptr& state, const exchange_ptr& request) {
    accept_render_request(state, request, [state, request](render_request accepted) {
        job_submission submission{.scene = std::move(accepted.scene),
                                  .scene_text = request->message().body(),
                                  .format = accepted.format,
                                  .etag = std::move(accepted.etag),
                                  .deadline = accepted.deadline,
                                  .cost_ms = accepted.cost_ms,
                                  .bytes = accepted.bytes};
        // `request` lives in the callback, and with it the body that scene_text points into.
        state->jobs->submit(
            std::move(submission), request->executor(), [request](submit_answer answer) {
                const auto version = request->version();
                if (!answer.id) {
                    request->respond(refusal_response(answer.refusal, version),
                                     answer.refusal.why == job_refusal::kind::draining);
                    return;
                }
                const std::string location = location_of(*answer.id);
                auto queued = json_response(http::status::accepted,
                                            {{"id", *answer.id},
                                             {"status", "queued"},
                                             {"href", location},
                                             {"image", location + std::string(image_suffix)}},
                                            version);
                queued.set(http::field::location, location);
                request->respond(std::move(queued));
            });
    });
}

void job(const state_ptr& state, const exchange_ptr& request, std::string_view id) {
    std::string key(id);
    if (request->method() == http::verb::delete_) {
        state->jobs->remove(key, request->executor(), [request, key](remove_answer answer) {
            const auto version = request->version();
            if (answer.refusal) {
                request->respond(refusal_response(*answer.refusal, version));
            } else if (answer.result == job_store::delete_result::not_found) {
                request->respond(no_such_job(key, version));
            } else {
                request->respond(response{http::status::no_content, version});
            }
        });
        return;
    }
    state->jobs->find(key, false, request->executor(),
                      [request, key](find_answer answer) { answer_status(*request, key, answer); });
}

void job_image(const state_ptr& state, const exchange_ptr& request, std::string_view id) {
    std::string key(id);
    state->jobs->find(key, true, request->executor(),
                      [request, key](find_answer answer) { answer_image(*request, key, answer); });
}

} // namespace halfway::server::endpoints
