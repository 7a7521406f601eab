#include <halfway/server/app/app_state.hpp>
#include <halfway/server/daemon/server.hpp>
#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/http/listener.hpp>
#include <halfway/server/http/net.hpp>
#include <halfway/server/ops/logger.hpp>

#include <csignal>
#include <cstdlib>
#include <iostream>

namespace halfway::server {

namespace {

// Polls the drain on the I/O thread: stops the io_context once every render request has been
// answered, or when the drain timeout has passed.
class drain_watch : public std::enable_shared_from_this<drain_watch> {
public:
    drain_watch(net::io_context& context, std::shared_ptr<app_state> state, bool& timed_out)
        : context_(context), timer_(context), state_(std::move(state)),
          deadline_(std::chrono::steady_clock::now() + state_->config.drain_timeout),
          timed_out_(timed_out) {}

    void check() {
        if (state_->renders_in_flight.load() == 0) {
            context_.stop();
            return;
        }
        if (std::chrono::steady_clock::now() >= deadline_) {
            timed_out_ = true;
            context_.stop();
            return;
        }
        timer_.expires_after(std::chrono::milliseconds(20));
        timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
            if (!ec) {
                self->check();
            }
        });
    }

private:
    net::io_context& context_;
    net::steady_timer timer_;
    std::shared_ptr<app_state> state_;
    std::chrono::steady_clock::time_point deadline_;
    bool& timed_out_;
};

// Starts the render workers and the job service, logging what they run on; false when no
// worker got an OpenGL context (the workers are joined then).
bool start_workers(app_state& state) {
    const unsigned started = state.workers.start();
    for (const auto& error : state.workers.start_errors()) {
        log_event(log_level::error, "no_context", "halfwayd: no OpenGL context: " + error,
                  {{"error", error}});
    }
    if (started == 0) {
        state.queue.close();
        state.workers.join();
        return false;
    }
    const auto backend = state.workers.backend();
    log_event(log_level::info, "workers_started",
              "halfwayd: " + std::to_string(state.workers.size()) + " worker(s) on " +
                  backend.gl_renderer + " (" + backend.device + ")",
              {{"workers", static_cast<std::int64_t>(state.workers.size())},
               {"gl_renderer", backend.gl_renderer},
               {"device", backend.device}});
    const std::string store = state.jobs->describe().value("store", std::string("this process"));
    log_event(log_level::info, "instance",
              "halfwayd: instance " + state.instance + ", jobs in " + store,
              {{"instance", state.instance}, {"job_store", store}});
    state.jobs->start();
    return true;
}

// On the first SIGINT or SIGTERM, the drain's two phases: no new work, then the answers of
// queued and running jobs within the drain time (`timed_out` when it runs out). A second
// signal exits at once.
void drain_on_signal(net::io_context& context, net::signal_set& signals,
                     const std::shared_ptr<app_state>& state,
                     const std::shared_ptr<listener>& accepting, bool& timed_out) {
    // Everything by reference, as it was in run_server: each lives there until context.run()
    // has returned, and the handler holds nothing that would outlive the context.
    signals.async_wait([&context, &signals, &state, &accepting, &timed_out](beast::error_code ec,
                                                                            int signal_number) {
        if (ec) {
            return;
        }
        log_event(log_level::info, "draining",
                  "halfwayd: signal " + std::to_string(signal_number) + ": draining",
                  {{"signal", std::int64_t{signal_number}}});
        // Phase one: no new work. Readiness fails, the acceptor closes, the queue refuses.
        state->draining = true;
        accepting->stop();
        state->queue.close();
        // Queued /v1/jobs jobs have nobody waiting on the answer: cancelled, not rendered. A
        // /v1/render client still waits, and running jobs finish within the drain time.
        if (const auto cancelled = state->jobs->cancel_queued()) {
            log_event(log_level::info, "queued_jobs_cancelled",
                      "halfwayd: cancelled " + std::to_string(cancelled) + " queued job(s)",
                      {{"jobs", static_cast<std::int64_t>(cancelled)}});
        }
        // A second signal means now.
        signals.async_wait([](beast::error_code second_ec, int) {
            if (!second_ec) {
                log_event(log_level::warning, "second_signal",
                          "halfwayd: second signal: exiting now");
                std::_Exit(exit_drain_timeout);
            }
        });
        // Phase two: wait for the answers of queued and running jobs, bounded.
        std::make_shared<drain_watch>(context, state, timed_out)->check();
    });
}

// "listening on http://ADDR:PORT" on `announce`, flushed: what a parent waits for.
void announce_endpoint(const listener& accepting, std::ostream& announce) {
    const auto endpoint = accepting.local_endpoint();
    const std::string address = endpoint.address().is_v6()
                                    ? "[" + endpoint.address().to_string() + "]"
                                    : endpoint.address().to_string();
    announce << "listening on http://" << address << ":" << endpoint.port() << std::endl;
}

// After the I/O thread has returned: the pools and the workers end, in an order that leaves
// nothing posting to what is gone. The exit status.
int finish(app_state& state, bool timed_out) {
    // No more Redis round trips: the shared store's thread ends before the parsers do.
    state.jobs->stop();
    // A parse still running posts its outcome to the context, which must still exist then.
    state.parsers.stop();
    state.parsers.join();
    // An import still running ends within --import-timeout-ms: its process is killed then.
    state.importers.stop();
    state.importers.join();
    if (timed_out) {
        // A job is still running on a worker; joining it could wait forever.
        log_event(log_level::error, "drain_timeout",
                  "halfwayd: drain timeout: exiting with jobs unfinished");
        std::_Exit(exit_drain_timeout);
    }
    // The queue is closed and empty and nothing is running: the workers end now, destroying
    // their contexts on their own threads.
    state.workers.join();
    log_event(log_level::info, "drained", "halfwayd: drained, exiting");
    return exit_ok;
}

} // namespace

int run_server(const server_config& config, std::ostream& announce) {
    set_log_format(config.log_output_format);
    auto state = std::make_shared<app_state>(config);
    if (!start_workers(*state)) {
        return exit_no_context;
    }
    // One I/O thread: parsing and validation are cheap next to a render, and the rendering
    // itself runs on the worker threads. Sessions still use strands, so more I/O threads would
    // only need more threads calling run().
    net::io_context context{1};
    auto accepting = std::make_shared<listener>(
        context, tcp::endpoint{net::ip::make_address(config.bind), config.port},
        std::make_shared<const transport_settings>(state->config.transport),
        make_request_handler(state));
    accepting->run();
    bool timed_out = false;
    net::signal_set signals(context, SIGINT, SIGTERM);
    drain_on_signal(context, signals, state, accepting, timed_out);
    announce_endpoint(*accepting, announce);
    context.run();
    return finish(*state, timed_out);
}

} // namespace halfway::server
