#include <halfway/server/jobs/job_store.hpp>

#include <cstdio>

namespace halfway::server {

job_store::job_store(budget limits, metrics_registry& metrics)
    : limits_(limits), metrics_(metrics),
      ended_(limits.bytes, protocol::oversized_entry::keep_alone) {}

std::string random_job_id(std::random_device& entropy) {
    std::string id;
    for (int i = 0; i < 4; ++i) {
        char part[9];
        std::snprintf(part, sizeof part, "%08x", static_cast<unsigned>(entropy()));
        id += part;
    }
    return id;
}

std::string job_store::new_id() {
    return random_job_id(entropy_);
}

std::string job_store::add(std::shared_ptr<job_ticket> ticket, renderer::image_format format,
                           std::string etag, clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    std::string id = new_id();
    while (records_.count(id) != 0) {
        id = new_id();
    }
    record entry;
    entry.ticket = std::move(ticket);
    entry.format = format;
    entry.etag = std::move(etag);
    records_.emplace(id, std::move(entry));
    return id;
}

void job_store::forget(const std::string& id) {
    const std::lock_guard lock(mutex_);
    if (const auto entry = records_.find(id); entry != records_.end()) {
        erase(entry);
    }
}

void job_store::end(record_map::iterator entry, job_phase final_phase, clock::time_point now) {
    record& job = entry->second;
    job.phase = final_phase;
    job.ended = now;
    std::uint64_t charged = record_overhead_bytes + (job.outcome ? job.outcome->detail.size() : 0) +
                            (job.image ? job.image->size() : 0);
    if (charged > limits_.bytes && job.image) {
        // Kept, the image would evict every other result and then itself: say so instead of
        // answering 404 for a job that just succeeded.
        const auto image_bytes = job.image->size();
        job.image.reset();
        job.phase = job_phase::failed;
        job.outcome->error = protocol::error_code::too_large;
        job.outcome->detail =
            "the image (" + std::to_string(image_bytes) +
            " bytes) exceeds result_retention_bytes = " + std::to_string(limits_.bytes);
        charged = record_overhead_bytes + job.outcome->detail.size();
    }
    // Over the byte budget the least recently read ended jobs go, never the one just ended
    // (it alone fits, see above, or has no image to lose and stays alone).
    const auto by_end = by_end_.insert(by_end_.end(), entry->first);
    ended_.insert(entry->first, by_end, charged,
                  [this](const std::string& evicted_id, end_order::iterator evicted_end) {
                      by_end_.erase(evicted_end);
                      records_.erase(evicted_id);
                  });
}

void job_store::erase(record_map::iterator entry) {
    if (const auto by_end = ended_.erase(entry->first)) { // held there once it has ended
        by_end_.erase(*by_end);
    }
    records_.erase(entry);
}

void job_store::expire(clock::time_point now) {
    while (!by_end_.empty()) {
        const auto entry = records_.find(by_end_.front());
        if (now - entry->second.ended < limits_.retention) {
            break;
        }
        erase(entry);
    }
}

void job_store::finish(const std::string& id, job_outcome outcome, clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    const auto entry = records_.find(id);
    if (entry == records_.end() || is_final(entry->second.phase)) {
        return; // removed by a DELETE that lost the race to the worker
    }
    record& job = entry->second;
    job_phase final_phase = job_phase::done;
    if (outcome.error) {
        final_phase = *outcome.error == protocol::error_code::deadline_exceeded
                          ? job_phase::deadline_exceeded
                          : job_phase::failed;
    } else {
        job.image = std::make_shared<const std::string>(outcome.bytes.begin(), outcome.bytes.end());
    }
    outcome.bytes.clear();
    outcome.bytes.shrink_to_fit();
    job.outcome = std::move(outcome);
    job.timed = true;
    end(entry, final_phase, now);
}

std::size_t job_store::cancel_queued(clock::time_point now) {
    const std::lock_guard lock(mutex_);
    std::size_t cancelled = 0;
    for (auto entry = records_.begin(); entry != records_.end(); ++entry) {
        record& job = entry->second;
        // try_finish from queued only: a job a worker has started finishes within the drain.
        if (is_final(job.phase) || job.ticket->phase() != job_phase::queued ||
            !job.ticket->try_finish(job_phase::cancelled)) {
            continue;
        }
        metrics_.count_cancelled(metrics_registry::cancel_reason::shutdown);
        job.outcome = job_outcome{};
        job.outcome->detail = "cancelled: the daemon shut down before a worker took the job";
        end(entry, job_phase::cancelled, now);
        ++cancelled;
    }
    return cancelled;
}

std::optional<job_store::job_view> job_store::find(const std::string& id, clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    const auto entry = records_.find(id);
    if (entry == records_.end()) {
        return std::nullopt;
    }
    record& job = entry->second;
    if (!is_final(job.phase) && now >= job.ticket->deadline() &&
        job.ticket->try_finish(job_phase::deadline_exceeded)) {
        metrics_.count_deadline_exceeded();
        job.outcome = job_outcome{};
        job.outcome->error = protocol::error_code::deadline_exceeded;
        job.outcome->detail = "the job did not finish within its deadline";
        end(entry, job_phase::deadline_exceeded, now);
    }
    job_view view;
    view.id = id;
    view.format = job.format;
    view.etag = job.etag;
    if (is_final(job.phase)) {
        ended_.find(id); // reading an ended job is a use
        view.phase = job.phase;
    } else {
        // A ticket that has ended while the store has not heard yet: the worker's outcome is
        // on its way, so the job is still running as far as a client can tell.
        view.phase =
            job.ticket->phase() == job_phase::queued ? job_phase::queued : job_phase::running;
    }
    if (job.outcome) {
        if (job.timed) {
            view.queue_ms = job.outcome->queue_ms;
            if (view.phase == job_phase::done) {
                view.render_ms = job.outcome->render_ms;
                view.encode_ms = job.outcome->encode_ms;
            }
        }
        view.error = job.outcome->error;
        view.detail = job.outcome->detail;
        view.tessellation = job.outcome->tessellation;
        view.shading_error = job.outcome->shading_error;
    }
    view.image = job.image;
    return view;
}

job_store::delete_result job_store::remove(const std::string& id, clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    const auto entry = records_.find(id);
    if (entry == records_.end()) {
        return delete_result::not_found;
    }
    record& job = entry->second;
    if (!is_final(job.phase) && job.ticket->try_finish(job_phase::cancelled)) {
        metrics_.count_cancelled(metrics_registry::cancel_reason::deleted);
        end(entry, job_phase::cancelled, now);
        return delete_result::cancelled;
    }
    // Ended, or ending right now on a worker (its finish() then finds no record).
    erase(entry);
    return delete_result::removed;
}

std::uint64_t job_store::bytes(clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    return ended_.bytes();
}

std::size_t job_store::size(clock::time_point now) {
    const std::lock_guard lock(mutex_);
    expire(now);
    return records_.size();
}

} // namespace halfway::server
