#include "endpoints/endpoints.hpp"

#include <halfway/server/http/http_negotiation.hpp>
#include <halfway/server/http/responses.hpp>

namespace halfway::server::endpoints {

namespace {

std::string_view bytes_of(const std::vector<unsigned char>& bytes) {
    return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

// One POST /v1/render that waits for its image: it leads a render (queues the job) or follows
// an identical one in flight (render_flights.hpp), and ends exactly once, through its ticket:
// with the outcome, at its deadline (504), or when its client goes away (cancelled).
//
// Lifetime: while it waits, only its deadline timer's handler holds it; the job, the flight and
// the disconnect watch hold it weakly. So it ends when it has answered (the timer is cancelled)
// and a job that finishes later finds nothing to post to.
// Threading: every member function runs on the exchange's strand; the job and the flight post
// there from the threads that end them.
class render_call : public std::enable_shared_from_this<render_call> {
public:
    render_call(state_ptr state, exchange_ptr request, render_request accepted)
        : state_(std::move(state)), request_(std::move(request)), etag_(std::move(accepted.etag)),
          format_(accepted.format), deadline_(accepted.deadline), cost_ms_(accepted.cost_ms),
          bytes_(accepted.bytes), scene_(std::move(accepted.scene)),
          ticket_(std::make_shared<job_ticket>(std::chrono::steady_clock::now() + deadline_)),
          timer_(request_->executor()) {}

    void start() {
        // Counted before the push (a worker may finish the job before try_push returns) and
        // until the answer is written: the drain waits for it.
        request_->hold_until_written(std::make_shared<in_flight_token>(state_->renders_in_flight));
        if (!dispatch()) {
            ticket_.reset();
            request_->respond(queue_refused(), state_->draining.load());
            return;
        }
        timer_.expires_at(ticket_->deadline());
        timer_.async_wait(beast::bind_front_handler(&render_call::on_deadline, shared_from_this()));
        request_->watch_for_disconnect([weak = weak_from_this()] {
            if (const auto self = weak.lock()) {
                self->on_client_gone();
            }
        });
    }

private:
    // Follows an identical render in flight, or leads one and queues its job. False when the
    // queue refused the job.
    bool dispatch() {
        const auto executor = request_->executor();
        const auto ticket = ticket_;
        // Landings and completions run on a worker thread (or the thread of whoever lands) and
        // only post: the call is touched on its strand alone.
        auto lead = state_->flights.join(etag_, [weak = weak_from_this(), executor, ticket](
                                                    std::shared_ptr<const job_outcome> outcome) {
            net::post(executor, [weak, ticket, outcome = std::move(outcome)] {
                if (const auto self = weak.lock()) {
                    self->on_flight_landed(outcome, ticket);
                }
            });
        });
        following_ = !lead;
        state_->metrics.count_single_flight(following_);
        if (following_) {
            return true;
        }
        // The job owns the lead: however the job ends (rendered, skipped, refused, dropped at
        // shutdown) the flight lands. The call may land it sooner when it gives up.
        auto shared_lead = std::make_shared<flight_lead>(std::move(*lead));
        lead_ = shared_lead;
        render_job job;
        job.scene = std::move(*scene_);
        scene_.reset();
        job.format = format_;
        job.enqueued = std::chrono::steady_clock::now();
        job.cost_ms = cost_ms_;
        job.bytes = bytes_;
        job.ticket = ticket;
        job.complete = [weak = weak_from_this(), executor, ticket, etag = etag_,
                        lead = std::move(shared_lead),
                        results = &state_->results](job_outcome finished) {
            auto outcome = std::make_shared<const job_outcome>(std::move(finished));
            if (!outcome->error) {
                // Cached before the flight lands, so that an identical request from now on
                // finds the image in one place or the other.
                results->insert(etag,
                                {std::make_shared<const std::string>(bytes_of(outcome->bytes)),
                                 outcome->tessellation, outcome->shading_error});
            }
            // A deadline is the leader's own; the followers' may be later.
            lead->land(outcome->error == protocol::error_code::deadline_exceeded ? nullptr
                                                                                 : outcome);
            net::post(executor, [weak, ticket, outcome] {
                if (const auto self = weak.lock()) {
                    self->on_render_done(outcome, ticket);
                }
            });
        };
        return state_->queue.try_push(std::move(job)) == job_queue::push_result::queued;
    }

    // The job was ended by this call (deadline, disconnect): followers need not wait for it.
    void give_up_lead() {
        if (const auto lead = lead_.lock()) {
            lead->land(nullptr);
        }
    }

    void on_render_done(const std::shared_ptr<const job_outcome>& outcome,
                        const std::shared_ptr<job_ticket>& ticket) {
        if (ticket != ticket_) {
            return; // answered already (its deadline) or the client went away
        }
        finish(outcome_response(*outcome, "miss",
                                server_timing({{"queue", outcome->queue_ms},
                                               {"render", outcome->render_ms},
                                               {"encode", outcome->encode_ms}})));
    }

    // A follower's landing: the leader's outcome, or null when it must render for itself.
    void on_flight_landed(const std::shared_ptr<const job_outcome>& outcome,
                          const std::shared_ptr<job_ticket>& ticket) {
        if (ticket != ticket_) {
            return; // answered already (its deadline) or the client went away
        }
        if (!outcome) {
            // The leader's job ended without an outcome to share: render for ourselves, within
            // our own deadline, which keeps running.
            if (!dispatch() && ticket_->try_finish(job_phase::cancelled)) {
                finish(queue_refused());
            }
            return;
        }
        if (!ticket_->try_finish(outcome->error ? job_phase::failed : job_phase::done)) {
            return;
        }
        finish(outcome_response(*outcome, "joined",
                                server_timing({{"flight", request_->elapsed_ms()}})));
    }

    void on_deadline(beast::error_code ec) {
        if (ec || !ticket_) {
            return;
        }
        if (!ticket_->try_finish(job_phase::deadline_exceeded)) {
            // The worker ended the job a moment ago and its outcome is posted here. The timer's
            // handler is what holds this call: left to lapse, it would drop the call, the
            // outcome would find nobody and the client would wait for ever. So it waits on.
            if (!awaiting_outcome_) {
                awaiting_outcome_ = true;
                timer_.expires_after(outcome_grace);
                timer_.async_wait(
                    beast::bind_front_handler(&render_call::on_deadline, shared_from_this()));
                return;
            }
            // Not even then: its completion failed twice (worker_pool::deliver logs that).
            finish(problem_response(protocol::error_code::render_failed,
                                    "the render ended but its outcome was lost",
                                    request_->version()));
            return;
        }
        if (!following_) {
            state_->metrics.count_deadline_exceeded();
            give_up_lead();
        }
        finish(problem_response(protocol::error_code::deadline_exceeded,
                                "queue wait plus render did not end within the deadline of " +
                                    std::to_string(deadline_.count()) + " ms",
                                request_->version()));
    }

    // End of stream or a reset while waiting: the job is cancelled unless it already ended.
    // A follower's ticket was never a job: nothing to count, and its leader flies on.
    void on_client_gone() {
        const bool cancelled = ticket_ && ticket_->try_finish(job_phase::cancelled);
        if (cancelled && !following_) {
            state_->metrics.count_cancelled(metrics_registry::cancel_reason::disconnect);
            give_up_lead();
        }
        // The job may have ended a moment before: then it counts as done, and only the
        // answer is lost.
        request_->log(cancelled ? "client went away: job cancelled"
                                : "client went away: its answer is dropped");
        ticket_.reset();
        scene_.reset();
        timer_.cancel();
    }

    response outcome_response(const job_outcome& outcome, std::string_view cache,
                              std::string timing) const {
        if (outcome.error) {
            return problem_response(*outcome.error, outcome.detail, request_->version());
        }
        auto answer = image_response({.bytes = bytes_of(outcome.bytes),
                                      .format = format_,
                                      .etag = etag_,
                                      .timing = std::move(timing),
                                      .tessellation = outcome.tessellation,
                                      .shading_error = outcome.shading_error},
                                     request_->version());
        answer.set(cache_header, cache);
        return answer;
    }

    response queue_refused() const {
        state_->metrics.count_rejected();
        return queue_refused_response(state_->draining.load(), state_->queue.capacity(),
                                      request_->version());
    }

    void finish(response answer) {
        ticket_.reset();
        scene_.reset();
        timer_.cancel();
        request_->respond(std::move(answer));
    }

    state_ptr state_;
    exchange_ptr request_;
    std::string etag_;
    renderer::image_format format_;
    std::chrono::milliseconds deadline_;
    double cost_ms_;
    std::uint64_t bytes_;
    // The scene until it is queued; a follower keeps it in case the leader's job ends without
    // an outcome to share.
    std::optional<protocol::scene> scene_;
    // Null once the call has answered. A follower's ticket is its own (never queued): it
    // decides only how this call's answer ends.
    std::shared_ptr<job_ticket> ticket_;
    bool following_ = false;
    std::weak_ptr<flight_lead> lead_;
    net::steady_timer timer_;
    // The deadline came after the worker had decided the job's end: waiting for its outcome.
    bool awaiting_outcome_ = false;
    // How long an outcome decided before the deadline may take to arrive: a worker posts it
    // right after deciding, so this bounds only a completion that failed.
    static constexpr std::chrono::seconds outcome_grace{5};
};

} // namespace

void render(const state_ptr& state, const exchange_ptr& request) {
    accept_render_request(state, request, [state, request](render_request accepted) {
        const auto version = request->version();
        if (const auto tags = request->message()[http::field::if_none_match];
            !tags.empty() && if_none_match_matches(tags, accepted.etag)) {
            request->respond(not_modified_response(accepted.etag, version));
            return;
        }
        // The same ETag means the same bytes (docs/protocol.md section 8): answer from the
        // cache.
        if (const auto hit = state->results.find(accepted.etag)) {
            state->metrics.count_result_cache(true);
            auto answer =
                image_response({.bytes = *hit->image,
                                .format = accepted.format,
                                .etag = accepted.etag,
                                .timing = server_timing({{"cache", request->elapsed_ms()}}),
                                .tessellation = hit->tessellation,
                                .shading_error = hit->shading_error},
                               version);
            answer.set(cache_header, "hit");
            request->respond(std::move(answer));
            return;
        }
        state->metrics.count_result_cache(false);
        std::make_shared<render_call>(state, request, std::move(accepted))->start();
    });
}

} // namespace halfway::server::endpoints
