// The consumer thread of redis_job_service: what this replica takes from the shared stream,
// renders and keeps its claim on (redis_job_service.hpp).

#include <halfway/server/jobs/in_flight_token.hpp>
#include <halfway/server/jobs/redis_job_service.hpp>

#include <algorithm>

namespace halfway::server {

namespace {

using clock = std::chrono::steady_clock;

// The stream entry's fields as {name: value}; nullopt for an entry whose data is gone.
struct stream_entry {
    std::string entry;
    std::string id;
    std::string scene;
};
std::optional<stream_entry> read_entry(redis_value raw) {
    if (!raw.is_array() || raw.size() < 2 || !raw[1].is_array()) {
        return std::nullopt;
    }
    stream_entry parsed;
    parsed.entry = std::string(raw[0].text());
    const auto fields = raw[1];
    for (std::size_t i = 0; i + 1 < fields.size(); i += 2) {
        if (fields[i].text() == "id") {
            parsed.id = std::string(fields[i + 1].text());
        } else if (fields[i].text() == "scene") {
            parsed.scene = std::string(fields[i + 1].text());
        }
    }
    return parsed;
}

} // namespace

void redis_job_service::connect_consumer(redis_connection& connection) {
    connection = redis_connection::open(endpoint_, settings_.timeout, observer());
    // The group from the stream's first entry on, so that jobs posted before any replica ever
    // ran are delivered too; a group that exists already is kept as it is.
    auto created =
        connection.command({"XGROUP", "CREATE", keys_.stream, keys_.group, "0", "MKSTREAM"});
    if (created.value().is_error() && created.value().text().find("BUSYGROUP") != 0) {
        created.expect_ok("creating the consumer group");
    }
    std::vector<std::string> sources;
    std::vector<std::vector<std::string_view>> loads;
    for (std::size_t i = 0; i < shas_.size(); ++i) {
        sources.push_back(script_source(static_cast<script>(i)));
    }
    for (const auto& source : sources) {
        loads.push_back({"SCRIPT", "LOAD", source});
    }
    const auto replies = connection.pipeline(loads);
    const std::lock_guard lock(scripts_mutex_);
    for (std::size_t i = 0; i < replies.size(); ++i) {
        replies[i].expect_ok("loading the job store's scripts");
        shas_[i] = std::string(replies[i].value().text());
    }
}

std::size_t redis_job_service::free_slots() {
    const std::size_t workers = uses_.workers.size();
    std::size_t held = 0;
    {
        const std::lock_guard lock(held_mutex_);
        held = held_.size();
    }
    const std::size_t local = uses_.workers.busy_count() + uses_.queue.depth();
    const std::size_t by_held = workers > held ? workers - held : 0;
    const std::size_t by_local = workers > local ? workers - local : 0;
    return std::min(by_held, by_local);
}

void redis_job_service::take(redis_connection& connection, redis_value entries, bool claimed) {
    const std::string instance = uses_.instance;
    const std::string max_deliveries = std::to_string(settings_.max_deliveries);
    for (std::size_t i = 0; i < entries.size(); ++i) {
        auto entry = read_entry(entries[i]);
        if (!entry || !redis_jobs::is_job_id(entry->id)) {
            if (entry) {
                // Not an entry this code wrote: acknowledged and dropped, never looped on.
                connection.command({"XACK", keys_.stream, keys_.group, entry->entry});
                connection.command({"XDEL", keys_.stream, entry->entry});
            }
            continue;
        }
        {
            const std::lock_guard lock(held_mutex_);
            if (held_.count(entry->id) != 0) {
                continue; // ours already: our own claim came back to us
            }
        }
        const std::string key = keys_.job(entry->id);
        const std::string scene_bytes = std::to_string(entry->scene.size());
        auto arguments = common_arguments(entry->id);
        arguments.insert(arguments.end(), {entry->entry, instance, max_deliveries, scene_bytes});
        const auto reply = run(connection, script::start, job_keys(key), arguments);
        const auto verdict = reply.value()[0].text();
        if (verdict == "exhausted") {
            uses_.metrics.count_deliveries_exhausted();
            log("job " + entry->id + " failed: handed to renderers " +
                std::to_string(reply.value()[1].integer()) + " times (--max-deliveries)");
            continue;
        }
        if (verdict != "render") {
            continue; // ended meanwhile (cancelled, expired, past its deadline)
        }
        if (claimed) {
            uses_.metrics.count_job_claimed();
            log("claimed job " + entry->id + " from " + std::string(reply.value()[6].text()) +
                " (its claim was older than --claim-after-ms)");
        }
        const auto now_ms = reply.value()[2].integer();
        const auto posted_ms = reply.value()[3].integer();
        const auto deadline_ms = reply.value()[4].integer();
        const auto format = renderer::format_from_name(reply.value()[5].text());
        {
            const std::lock_guard lock(held_mutex_);
            held_[entry->id] = {
                .entry = entry->entry, .scene_bytes = entry->scene.size(), .ticket = nullptr};
        }
        net::post(uses_.parsers, [this, id = entry->id, scene = std::move(entry->scene), now_ms,
                                  posted_ms, deadline_ms,
                                  format = format.value_or(renderer::image_format::png)]() mutable {
            queue_taken(std::move(id), std::move(scene), now_ms, posted_ms, deadline_ms, format);
        });
    }
}

void redis_job_service::queue_taken(std::string id, std::string scene_text, std::int64_t now_ms,
                                    std::int64_t posted_ms, std::int64_t deadline_ms,
                                    renderer::image_format format) {
    const auto now = clock::now();
    auto token = std::make_shared<in_flight_token>(uses_.in_flight);
    auto [parsed, cost_ms] = parse_and_price(scene_text, format, uses_.scenes);
    if (!parsed.value) {
        // Another replica accepted it under other limits, or a mesh it names by reference is
        // gone (evicted or deleted since): this one cannot render it. The latter keeps its
        // code, which tells the client to upload the mesh again.
        job_outcome outcome;
        const bool mesh_gone = !parsed.faults.empty() &&
                               parsed.faults.front().code == protocol::error_code::unknown_mesh;
        outcome.error =
            mesh_gone ? protocol::error_code::unknown_mesh : protocol::error_code::render_failed;
        outcome.detail =
            (mesh_gone ? "on replica " + uses_.instance + ": "
                       : "the scene is refused by the limits of replica " + uses_.instance + ": ") +
            (parsed.faults.empty() ? "" : parsed.faults.front().detail);
        store_outcome(id, std::move(outcome));
        return;
    }
    render_job job;
    job.format = format;
    // Queue wait and deadline count from the POST, on Redis's clock.
    job.enqueued = now - std::chrono::milliseconds(std::max<std::int64_t>(0, now_ms - posted_ms));
    job.cost_ms = cost_ms;
    job.bytes = scene_text.size();
    job.scene = std::move(*parsed.value);
    job.ticket =
        std::make_shared<job_ticket>(now + std::chrono::milliseconds(deadline_ms - now_ms));
    {
        const std::lock_guard lock(held_mutex_);
        const auto held = held_.find(id);
        if (held == held_.end()) {
            return; // cancelled while its scene was parsed
        }
        held->second.ticket = job.ticket;
    }
    // On the worker thread: the outcome goes to the parse pool, which writes it to Redis.
    job.complete = [this, id, token](job_outcome outcome) {
        net::post(uses_.parsers, [this, id, token, outcome = std::move(outcome)]() mutable {
            store_outcome(id, std::move(outcome));
        });
    };
    if (uses_.queue.try_push(std::move(job)) != job_queue::push_result::queued) {
        // Full with /v1/render work, or shutting down: the entry stays pending, unrenewed, and
        // another replica (or this one) claims it after --claim-after-ms.
        release(id);
    }
}

void redis_job_service::release(const std::string& id) {
    {
        const std::lock_guard lock(held_mutex_);
        held_.erase(id);
        ++releases_;
    }
    wake_.notify_all();
}

void redis_job_service::heartbeat(redis_connection& connection) {
    std::vector<std::pair<std::string, std::string>> held;
    {
        const std::lock_guard lock(held_mutex_);
        for (const auto& [id, job] : held_) {
            held.emplace_back(id, job.entry);
        }
    }
    if (held.empty()) {
        return;
    }
    auto arguments = common_arguments("");
    arguments.push_back(uses_.instance);
    for (const auto& [id, entry] : held) {
        arguments.push_back(id);
        arguments.push_back(entry);
    }
    const std::string no_job = keys_.job("");
    const auto reply = run(connection, script::heartbeat, job_keys(no_job), arguments);
    for (std::size_t i = 0; i < held.size() && i < reply.value().size(); ++i) {
        const auto status = reply.value()[i].text();
        if (status == "queued" || status == "running") {
            continue;
        }
        // Cancelled, ended by another replica, past its deadline, or gone: stop rendering it
        // (the worker stops at its next draw batch, or skips it if it has not started).
        std::shared_ptr<job_ticket> ticket;
        {
            const std::lock_guard lock(held_mutex_);
            if (const auto found = held_.find(held[i].first); found != held_.end()) {
                ticket = found->second.ticket;
            }
        }
        if (ticket && ticket->try_finish(job_phase::cancelled)) {
            release(held[i].first);
        }
    }
}

void redis_job_service::housekeeping(redis_connection& connection) {
    const auto replies = connection.pipeline(
        {{"XLEN", keys_.stream}, {"GET", keys_.results_bytes}, {"ZCARD", keys_.results}});
    stream_length_ = static_cast<std::uint64_t>(replies[0].value().integer());
    stored_bytes_ = replies[1].value().is_nil()
                        ? 0
                        : static_cast<std::uint64_t>(std::max(0LL, replies[1].value().integer()));
    stored_jobs_ = static_cast<std::size_t>(replies[2].value().integer()) +
                   static_cast<std::size_t>(stream_length_.load());
}

void redis_job_service::pause(std::chrono::milliseconds how_long) {
    std::unique_lock lock(held_mutex_);
    const auto seen = releases_;
    wake_.wait_for(lock, how_long, [&] { return stopping_.load() || releases_ != seen; });
}

void redis_job_service::consume() {
    redis_connection connection;
    auto backoff = std::chrono::milliseconds(100);
    const auto now = clock::now();
    consumer_schedule schedule{.next_heartbeat = now, .next_claim = now, .next_housekeeping = now};
    while (!stopping_.load()) {
        if (!connection && !reconnect(connection, backoff)) {
            continue;
        }
        try {
            consume_round(connection, schedule);
        } catch (const redis_error& error) {
            connection = redis_connection();
            mark_down(error.what());
            log(std::string(error.what()) + "; reconnecting");
        }
    }
}

bool redis_job_service::reconnect(redis_connection& connection,
                                  std::chrono::milliseconds& backoff) {
    constexpr auto max_backoff = std::chrono::milliseconds(2000);
    try {
        connect_consumer(connection);
        connection.set_timeout(settings_.timeout + heartbeat_every_);
        backoff = std::chrono::milliseconds(100);
        mark_up();
        return true;
    } catch (const redis_error& error) {
        connection = redis_connection();
        mark_down(error.what());
        log(std::string(error.what()) + "; retrying in " + std::to_string(backoff.count()) + " ms");
        pause(backoff);
        backoff = std::min(backoff * 2, max_backoff);
        return false;
    }
}

void redis_job_service::consume_round(redis_connection& connection, consumer_schedule& schedule) {
    const auto now = clock::now();
    if (now >= schedule.next_heartbeat) {
        heartbeat(connection);
        schedule.next_heartbeat = now + heartbeat_every_;
    }
    if (now >= schedule.next_housekeeping) {
        housekeeping(connection);
        schedule.next_housekeeping = now + std::chrono::seconds(1);
    }
    // A round trip worked: requests may use the store again (a request's failure marked it
    // down while this connection still worked).
    mark_up();
    std::size_t free = uses_.draining.load() ? 0 : free_slots();
    if (free > 0 && now >= schedule.next_claim) {
        claim_stale(connection, free, schedule, now);
        free = free_slots();
    }
    if (free > 0) {
        read_new(connection, free);
    } else {
        pause(heartbeat_every_);
    }
}

void redis_job_service::claim_stale(redis_connection& connection, std::size_t count,
                                    consumer_schedule& schedule, clock::time_point now) {
    const std::string claim_after_ms = std::to_string(settings_.claim_after.count());
    const auto reply =
        connection
            .command({"XAUTOCLAIM", keys_.stream, keys_.group, uses_.instance, claim_after_ms,
                      schedule.claim_cursor, "COUNT", std::to_string(count)})
            .expect_ok("XAUTOCLAIM");
    schedule.claim_cursor = std::string(reply.value()[0].text());
    take(connection, reply.value()[1], true);
    if (schedule.claim_cursor == "0-0") {
        schedule.next_claim = now + claim_every_;
    }
}

void redis_job_service::read_new(redis_connection& connection, std::size_t count) {
    // Blocks for at most a heartbeat, so that the holder's claims are renewed in time.
    const std::string block_ms = std::to_string(heartbeat_every_.count());
    const auto reply =
        connection
            .command({"XREADGROUP", "GROUP", keys_.group, uses_.instance, "COUNT",
                      std::to_string(count), "BLOCK", block_ms, "STREAMS", keys_.stream, ">"})
            .expect_ok("XREADGROUP");
    if (reply.value().is_array() && reply.value().size() > 0) {
        take(connection, reply.value()[0][1], false);
    }
}

} // namespace halfway::server
