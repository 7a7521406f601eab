#include "jobs/redis_scripts.hpp"

#include <halfway/server/http/pool_then_strand.hpp>
#include <halfway/server/jobs/redis_job_service.hpp>
#include <halfway/server/ops/logger.hpp>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace halfway::server {

namespace {

using clock = std::chrono::steady_clock;

} // namespace

std::string redis_job_service::script_source(script which) {
    std::string_view body;
    switch (which) {
    case script::add:
        body = redis_scripts::add_lua();
        break;
    case script::start:
        body = redis_scripts::start_lua();
        break;
    case script::finish:
        body = redis_scripts::finish_lua();
        break;
    case script::cancel:
        body = redis_scripts::cancel_lua();
        break;
    case script::view:
        body = redis_scripts::view_lua();
        break;
    case script::heartbeat:
        body = redis_scripts::heartbeat_lua();
        break;
    case script::count:
        break;
    }
    return std::string(redis_scripts::prelude_lua()) + std::string(body);
}

redis_job_service::redis_job_service(redis_job_dependencies uses)
    : uses_(std::move(uses)), endpoint_([this] {
          auto parsed = parse_redis_url(settings_.url);
          if (!parsed.endpoint) {
              throw std::invalid_argument("--job-store: " + parsed.error);
          }
          return *parsed.endpoint;
      }()),
      retention_ms_(std::to_string(
          std::chrono::duration_cast<std::chrono::milliseconds>(settings_.retention.retention)
              .count())),
      result_bytes_bound_(std::to_string(settings_.retention.bytes)),
      heartbeat_every_(std::clamp(settings_.claim_after / 4, std::chrono::milliseconds(10),
                                  std::chrono::milliseconds(100))),
      claim_every_(std::max(heartbeat_every_, settings_.claim_after / 4)) {
    down_reason_ = "not connected yet to " + endpoint_.display();
    down_since_ = clock::now();
}

redis_job_service::~redis_job_service() {
    stop();
}

void redis_job_service::start() {
    if (!consumer_.joinable()) {
        consumer_ = std::thread([this] { consume(); });
    }
}

void redis_job_service::stop() {
    stopping_ = true;
    wake_.notify_all();
    if (consumer_.joinable()) {
        consumer_.join();
    }
}

redis_connection::observer redis_job_service::observer() {
    return [metrics = &uses_.metrics](double ms, bool ok) {
        metrics->observe_job_store_round_trip(ms, ok);
    };
}

void redis_job_service::log(const std::string& text) {
    const std::lock_guard lock(log_mutex_);
    const auto now = clock::now();
    if (now - last_log_ < std::chrono::seconds(1)) {
        ++suppressed_logs_;
        return;
    }
    std::string line =
        "halfwayd: " + uses_.instance + ": job store " + endpoint_.display() + ": " + text;
    if (suppressed_logs_ != 0) {
        line += " (" + std::to_string(suppressed_logs_) + " more such lines in the last second)";
    }
    log_event(log_level::warning, "job_store", line,
              {{"instance", uses_.instance},
               {"job_store", endpoint_.display()},
               {"detail", text},
               {"suppressed", static_cast<std::int64_t>(suppressed_logs_)}});
    suppressed_logs_ = 0;
    last_log_ = now;
}

void redis_job_service::mark_down(const std::string& reason) {
    {
        const std::lock_guard lock(health_mutex_);
        if (!down_reason_) {
            down_since_ = clock::now();
        }
        down_reason_ = reason;
    }
    // Every pooled connection went through the same server: none is trusted any more.
    const std::lock_guard lock(pool_mutex_);
    idle_.clear();
}

void redis_job_service::mark_up() {
    bool was_down = false;
    {
        const std::lock_guard lock(health_mutex_);
        was_down = down_reason_.has_value();
        down_reason_.reset();
    }
    if (was_down) {
        log("reachable");
    }
}

std::optional<std::string> redis_job_service::unavailable_reason() const {
    const std::lock_guard lock(health_mutex_);
    if (!down_reason_) {
        return std::nullopt;
    }
    const auto seconds = std::chrono::duration<double>(clock::now() - down_since_).count();
    char since[32];
    std::snprintf(since, sizeof since, "%.1f", seconds);
    return "the job store " + endpoint_.display() + " cannot be reached (" + *down_reason_ +
           ", for " + since + " s)";
}

job_refusal redis_job_service::unavailable(const std::string& why) const {
    return {.why = job_refusal::kind::unavailable,
            .detail = why + "; /v1/render still works, retry /v1/jobs later"};
}

nlohmann::json redis_job_service::describe() const {
    const auto down = unavailable_reason();
    nlohmann::json description{{"kind", "redis"},
                               {"store", endpoint_.display()},
                               {"stream", keys_.stream},
                               {"group", keys_.group},
                               {"up", !down.has_value()},
                               {"stream_length", stream_length_.load()},
                               {"claim_after_ms", settings_.claim_after.count()},
                               {"max_deliveries", settings_.max_deliveries},
                               {"stream_max_length", settings_.stream_max_length},
                               {"stream_max_bytes", settings_.stream_max_bytes}};
    if (down) {
        description["reason"] = *down;
    }
    return description;
}

redis_connection redis_job_service::borrow(bool& reused) {
    if (const auto down = unavailable_reason()) {
        throw redis_error(*down);
    }
    {
        const std::lock_guard lock(pool_mutex_);
        if (!idle_.empty()) {
            auto connection = std::move(idle_.back());
            idle_.pop_back();
            reused = true;
            return connection;
        }
    }
    reused = false;
    try {
        return redis_connection::open(endpoint_, settings_.timeout, observer());
    } catch (const redis_error& error) {
        mark_down(error.what());
        log(error.what());
        throw;
    }
}

void redis_job_service::give_back(redis_connection connection) {
    if (!connection) {
        return;
    }
    const std::lock_guard lock(pool_mutex_);
    // More than the threads that use the pool would ever hold at once is never kept.
    if (idle_.size() < std::max<std::size_t>(4, settings_.parse_threads + 2)) {
        idle_.push_back(std::move(connection));
    }
}

template <typename Work>
auto redis_job_service::with_connection(Work&& work)
    -> decltype(work(std::declval<redis_connection&>())) {
    for (int attempt = 0;; ++attempt) {
        bool reused = false;
        redis_connection connection = borrow(reused);
        try {
            auto result = work(connection);
            give_back(std::move(connection));
            return result;
        } catch (const redis_error& error) {
            if (connection) {
                give_back(std::move(connection)); // an error reply: the connection is fine
                throw;
            }
            if (reused && attempt == 0) {
                continue; // a pooled connection from before a restart: once more, fresh
            }
            mark_down(error.what());
            log(error.what());
            throw;
        }
    }
}

std::vector<std::string_view> redis_job_service::job_keys(const std::string& job_key) const {
    return {job_key,       keys_.stream,        keys_.stream_bytes,
            keys_.results, keys_.results_bytes, keys_.charges};
}

std::vector<std::string_view> redis_job_service::common_arguments(const std::string& id) const {
    return {id, keys_.group, retention_ms_, result_bytes_bound_, keys_.job_prefix};
}

redis_reply redis_job_service::run(redis_connection& connection, script which,
                                   const std::vector<std::string_view>& keys,
                                   const std::vector<std::string_view>& arguments) {
    const auto index = static_cast<std::size_t>(which);
    std::string sha;
    {
        const std::lock_guard lock(scripts_mutex_);
        sha = shas_[index];
    }
    const std::string key_count = std::to_string(keys.size());
    std::vector<std::string_view> command;
    command.reserve(3 + keys.size() + arguments.size());
    command.push_back("EVALSHA");
    command.push_back(sha);
    command.push_back(key_count);
    command.insert(command.end(), keys.begin(), keys.end());
    command.insert(command.end(), arguments.begin(), arguments.end());
    if (!sha.empty()) {
        auto reply = connection.command(command);
        if (!reply.value().is_error() || reply.value().text().substr(0, 8) != "NOSCRIPT") {
            return std::move(reply).expect_ok("a job store script");
        }
    }
    // Redis restarted (its script cache is empty) or the script was never loaded: EVAL sends
    // the source once and caches it again.
    const std::string source = script_source(which);
    command[0] = "EVAL";
    command[1] = source;
    auto reply = connection.command(command);
    reply.expect_ok("a job store script");
    return reply;
}

std::string redis_job_service::new_id() {
    const std::lock_guard lock(id_mutex_);
    return random_job_id(entropy_);
}

void redis_job_service::submit(job_submission job, net::any_io_executor executor,
                               std::function<void(submit_answer)> done) {
    if (uses_.draining.load()) {
        uses_.metrics.count_rejected();
        done({.id = std::nullopt,
              .refusal = {.why = job_refusal::kind::draining,
                          .detail = "the daemon is shutting down"}});
        return;
    }
    if (const auto down = unavailable_reason()) {
        done({.id = std::nullopt, .refusal = unavailable(*down)});
        return;
    }
    on_pool_then_strand(
        uses_.parsers, executor,
        [this, job = std::move(job)]() mutable {
            submit_answer answer{.id = std::nullopt, .refusal = {}};
            try {
                const std::string deadline_ms = std::to_string(job.deadline.count());
                const std::string max_length = std::to_string(settings_.stream_max_length);
                const std::string max_bytes = std::to_string(settings_.stream_max_bytes);
                const std::string format(renderer::format_name(job.format));
                // 128 random bits collide never in practice; the script still refuses a taken id.
                for (int attempt = 0; attempt < 3 && !answer.id; ++attempt) {
                    const std::string id = new_id();
                    const std::string key = keys_.job(id);
                    auto arguments = common_arguments(id);
                    arguments.insert(arguments.end(),
                                     {format, job.etag, deadline_ms, uses_.instance, job.scene_text,
                                      max_length, max_bytes});
                    const auto reply = with_connection([&](redis_connection& connection) {
                        return run(connection, script::add, job_keys(key), arguments);
                    });
                    const auto verdict = reply.value()[0].text();
                    if (verdict == "queued") {
                        answer.id = id;
                    } else if (verdict == "full") {
                        uses_.metrics.count_rejected();
                        answer.refusal = {
                            .why = job_refusal::kind::queue_full,
                            .detail = "the shared job stream is full: " +
                                      std::to_string(reply.value()[1].integer()) + " jobs (" +
                                      "--job-stream-max-length=" + max_length + "), " +
                                      std::to_string(reply.value()[2].integer()) +
                                      " bytes of scenes (--job-stream-max-bytes=" + max_bytes +
                                      ")"};
                        break;
                    }
                }
                if (!answer.id && answer.refusal.detail.empty()) {
                    answer.refusal = unavailable("no free job id after 3 tries");
                }
            } catch (const redis_error& error) {
                answer.refusal = unavailable(unavailable_reason().value_or(error.what()));
            }
            return answer;
        },
        std::move(done));
}

void redis_job_service::find(std::string id, bool with_image, net::any_io_executor executor,
                             std::function<void(find_answer)> done) {
    if (!redis_jobs::is_job_id(id)) {
        done({.job = std::nullopt, .refusal = std::nullopt});
        return;
    }
    if (const auto down = unavailable_reason()) {
        done({.job = std::nullopt, .refusal = unavailable(*down)});
        return;
    }
    on_pool_then_strand(
        uses_.parsers, executor,
        [this, id = std::move(id), with_image] {
            find_answer answer;
            try {
                const std::string key = keys_.job(id);
                auto arguments = common_arguments(id);
                const auto fields = redis_jobs::view_fields(with_image);
                arguments.insert(arguments.end(), fields.begin(), fields.end());
                const auto reply = with_connection([&](redis_connection& connection) {
                    return run(connection, script::view, job_keys(key), arguments);
                });
                if (!reply.value().is_nil()) {
                    if (reply.value()[0].integer() == 1) {
                        uses_.metrics.count_deadline_exceeded();
                    }
                    const auto values_reply = reply.value()[1];
                    std::vector<std::optional<std::string>> values;
                    values.reserve(values_reply.size());
                    for (std::size_t i = 0; i < values_reply.size(); ++i) {
                        values.push_back(values_reply[i].optional_text());
                    }
                    answer.job = redis_jobs::decode_view(id, values);
                }
            } catch (const redis_error& error) {
                answer.refusal = unavailable(unavailable_reason().value_or(error.what()));
            }
            return answer;
        },
        std::move(done));
}

void redis_job_service::remove(std::string id, net::any_io_executor executor,
                               std::function<void(remove_answer)> done) {
    if (!redis_jobs::is_job_id(id)) {
        done({.result = job_store::delete_result::not_found, .refusal = std::nullopt});
        return;
    }
    if (const auto down = unavailable_reason()) {
        done({.result = job_store::delete_result::not_found, .refusal = unavailable(*down)});
        return;
    }
    on_pool_then_strand(
        uses_.parsers, executor,
        [this, id = std::move(id)] {
            remove_answer answer;
            try {
                const std::string key = keys_.job(id);
                const auto reply = with_connection([&](redis_connection& connection) {
                    return run(connection, script::cancel, job_keys(key), common_arguments(id));
                });
                switch (reply.value().integer()) {
                case 1:
                    // The holder, wherever it is, stops the render at its next heartbeat.
                    uses_.metrics.count_cancelled(metrics_registry::cancel_reason::deleted);
                    answer.result = job_store::delete_result::cancelled;
                    break;
                case 2:
                    answer.result = job_store::delete_result::removed;
                    break;
                default:
                    answer.result = job_store::delete_result::not_found;
                    break;
                }
            } catch (const redis_error& error) {
                answer.refusal = unavailable(unavailable_reason().value_or(error.what()));
            }
            return answer;
        },
        std::move(done));
}

void redis_job_service::store_outcome(const std::string& id, job_outcome outcome) {
    held_job held;
    {
        const std::lock_guard lock(held_mutex_);
        const auto found = held_.find(id);
        if (found == held_.end()) {
            return;
        }
        held = found->second;
    }
    job_phase phase = job_phase::done;
    if (outcome.error) {
        phase = *outcome.error == protocol::error_code::deadline_exceeded
                    ? job_phase::deadline_exceeded
                    : job_phase::failed;
    }
    const std::uint64_t charge =
        job_store::record_overhead_bytes + outcome.bytes.size() + outcome.detail.size();
    if (phase == job_phase::done && charge > settings_.retention.bytes) {
        // Kept, it would evict every other result and then itself (as job_store does).
        const auto image_bytes = outcome.bytes.size();
        outcome.bytes.clear();
        outcome.error = protocol::error_code::too_large;
        outcome.detail = "the image (" + std::to_string(image_bytes) +
                         " bytes) exceeds result_retention_bytes = " + result_bytes_bound_;
        phase = job_phase::failed;
    }
    try {
        const std::string key = keys_.job(id);
        const auto fields = redis_jobs::finished_fields(phase, outcome);
        const std::string scene_bytes = std::to_string(held.scene_bytes);
        auto arguments = common_arguments(id);
        arguments.insert(arguments.end(), {held.entry, scene_bytes});
        for (const auto& [name, value] : fields) {
            arguments.push_back(name);
            arguments.push_back(value);
        }
        with_connection([&](redis_connection& connection) {
            return run(connection, script::finish, job_keys(key), arguments);
        });
    } catch (const redis_error& error) {
        // Not acknowledged: the entry stays pending and is claimed and rendered again once
        // the store is back (at least once).
        log("the outcome of job " + id + " could not be stored (" + error.what() +
            "); it will be rendered again");
    }
    release(id);
}

void redis_job_service::share_mesh(std::string_view id, std::string_view mesh_json) {
    const std::string key = keys_.mesh(id);
    const std::string ttl = std::to_string(settings_.shared_mesh_ttl.count());
    try {
        with_connection([&](redis_connection& connection) {
            return connection.command({"SET", key, mesh_json, "PX", ttl}).expect_ok("SET mesh");
        });
    } catch (const redis_error& error) {
        log("mesh " + std::string(id) + " kept on this replica only: " + error.what());
    }
}

std::optional<std::string> redis_job_service::shared_mesh(std::string_view id) {
    const std::string key = keys_.mesh(id);
    const std::string ttl = std::to_string(settings_.shared_mesh_ttl.count());
    try {
        // GET and the renewal of its time to live in one round trip: a mesh in use stays.
        auto replies = with_connection([&](redis_connection& connection) {
            return connection.pipeline({{"GET", key}, {"PEXPIRE", key, ttl}});
        });
        if (replies.empty() || replies[0].value().is_error()) {
            return std::nullopt;
        }
        return replies[0].value().optional_text();
    } catch (const redis_error& error) {
        log("mesh " + std::string(id) + " not read from the shared store: " + error.what());
        return std::nullopt;
    }
}

bool redis_job_service::unshare_mesh(std::string_view id) {
    const std::string key = keys_.mesh(id);
    try {
        const auto reply = with_connection([&](redis_connection& connection) {
            return connection.command({"DEL", key}).expect_ok("DEL mesh");
        });
        return reply.value().integer() > 0;
    } catch (const redis_error& error) {
        log("mesh " + std::string(id) + " not deleted from the shared store: " + error.what());
        return false;
    }
}

} // namespace halfway::server
