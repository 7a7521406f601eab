#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/prediction/render_cost.hpp>
#include <halfway/server/app/app_state.hpp>
#include <halfway/server/jobs/redis_job_service.hpp>
#include <halfway/server/ops/logger.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <exception>
#include <iostream>

namespace halfway::server {

namespace redis_jobs {

keys::keys(std::string prefix)
    : stream(prefix + ":jobs"), group("renderers"), stream_bytes(prefix + ":jobs:bytes"),
      results(prefix + ":results"), results_bytes(prefix + ":results:bytes"),
      charges(prefix + ":results:charges"), job_prefix(prefix + ":job:"),
      mesh_prefix(prefix + ":mesh:") {}

bool is_job_id(std::string_view id) {
    return id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
               return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
           });
}

std::string_view status_field(job_phase phase) {
    switch (phase) {
    case job_phase::queued:
        return "queued";
    case job_phase::running:
        return "running";
    case job_phase::done:
        return "done";
    case job_phase::failed:
        return "failed";
    case job_phase::cancelled:
        return "cancelled";
    case job_phase::deadline_exceeded:
        return "deadline_exceeded";
    }
    return "failed";
}

std::optional<job_phase> phase_from_status_field(std::string_view text) {
    for (const auto phase :
         {job_phase::queued, job_phase::running, job_phase::done, job_phase::failed,
          job_phase::cancelled, job_phase::deadline_exceeded}) {
        if (status_field(phase) == text) {
            return phase;
        }
    }
    return std::nullopt;
}

namespace {

std::string number_text(double value) {
    std::array<char, 64> text{};
    const auto result = std::to_chars(text.data(), text.data() + text.size(), value);
    return std::string(text.data(), result.ptr);
}

std::optional<double> number_field(const std::optional<std::string>& text, std::string_view name) {
    if (!text) {
        return std::nullopt;
    }
    double value = 0;
    const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
    if (error != std::errc{} || end != text->data() + text->size()) {
        throw redis_error("the job record's " + std::string(name) + " is not a number: '" +
                          text->substr(0, 40) + "'");
    }
    return value;
}

constexpr std::array<std::string_view, 11> record_view_fields{
    "status", "format", "etag",         "queue_ms",      "render_ms", "encode_ms",
    "error",  "detail", "tessellation", "shading_error", "image"};

} // namespace

std::vector<std::pair<std::string, std::string>> finished_fields(job_phase phase,
                                                                 const job_outcome& outcome) {
    std::vector<std::pair<std::string, std::string>> fields;
    fields.emplace_back("status", std::string(status_field(phase)));
    fields.emplace_back("queue_ms", number_text(outcome.queue_ms));
    if (phase == job_phase::done) {
        fields.emplace_back("render_ms", number_text(outcome.render_ms));
        fields.emplace_back("encode_ms", number_text(outcome.encode_ms));
        fields.emplace_back("image", std::string(outcome.bytes.begin(), outcome.bytes.end()));
    }
    if (outcome.error) {
        fields.emplace_back("error", std::string(protocol::describe(*outcome.error).name));
    }
    fields.emplace_back("detail", outcome.detail);
    if (!outcome.tessellation.empty()) {
        fields.emplace_back("tessellation", outcome.tessellation);
    }
    if (!outcome.shading_error.empty()) {
        fields.emplace_back("shading_error", outcome.shading_error);
    }
    return fields;
}

std::span<const std::string_view> view_fields(bool with_image) {
    return std::span(record_view_fields).first(record_view_fields.size() - (with_image ? 0 : 1));
}

job_store::job_view decode_view(std::string id,
                                std::span<const std::optional<std::string>> values) {
    if (values.size() < view_fields(false).size()) {
        throw redis_error("the job record came with " + std::to_string(values.size()) +
                          " fields, not " + std::to_string(view_fields(false).size()));
    }
    job_store::job_view view;
    view.id = std::move(id);
    const auto phase = values[0] ? phase_from_status_field(*values[0]) : std::nullopt;
    if (!phase) {
        throw redis_error("the job record's status is not one of this daemon's: '" +
                          values[0].value_or("(none)").substr(0, 40) + "'");
    }
    view.phase = *phase;
    const auto format = values[1] ? renderer::format_from_name(*values[1]) : std::nullopt;
    if (!format) {
        throw redis_error("the job record's format is not png, exr or tiff: '" +
                          values[1].value_or("(none)").substr(0, 40) + "'");
    }
    view.format = *format;
    view.etag = values[2].value_or("");
    view.queue_ms = number_field(values[3], "queue_ms");
    view.render_ms = number_field(values[4], "render_ms");
    view.encode_ms = number_field(values[5], "encode_ms");
    if (values[6]) {
        view.error = protocol::error_code_from_name(*values[6]);
        if (!view.error) {
            throw redis_error("the job record's error is no error code: '" +
                              values[6]->substr(0, 40) + "'");
        }
    }
    view.detail = values[7].value_or("");
    view.tessellation = values[8].value_or("");
    view.shading_error = values[9].value_or("");
    if (values.size() > 10 && values[10] && view.phase == job_phase::done) {
        view.image = std::make_shared<const std::string>(*values[10]);
    }
    if (view.phase == job_phase::done && values.size() > 10 && !view.image) {
        throw redis_error("the job record is done but holds no image");
    }
    return view;
}

} // namespace redis_jobs

namespace {

using clock = std::chrono::steady_clock;

// Every script gets the same KEYS (job record, stream, stream bytes, results, results bytes,
// charges) and starts its ARGV with (id, group, retention ms, result byte bound, job key
// prefix); its own arguments follow from ARGV[6]. TIME is Redis's clock, so replicas never
// compare their own clocks.
constexpr std::string_view script_prelude = R"lua(
local job, stream, stream_bytes = KEYS[1], KEYS[2], KEYS[3]
local results, results_bytes, charges = KEYS[4], KEYS[5], KEYS[6]
local id, group = ARGV[1], ARGV[2]
local retention, bound, job_prefix = tonumber(ARGV[3]), tonumber(ARGV[4]), ARGV[5]
local function now_ms()
  local t = redis.call('TIME')
  return tonumber(t[1]) * 1000 + math.floor(tonumber(t[2]) / 1000)
end
local function live(status) return status == 'queued' or status == 'running' end
-- The job's stream entry is acknowledged and deleted: it no longer counts against the bounds.
local function drop_entry(entry, scene_bytes)
  if not entry or entry == '' then return end
  redis.call('XACK', stream, group, entry)
  if redis.call('XDEL', stream, entry) == 1 then
    if redis.call('DECRBY', stream_bytes, tonumber(scene_bytes) or 0) < 0 then
      redis.call('SET', stream_bytes, 0)
    end
  end
end
local function forget_result(other)
  local charge = tonumber(redis.call('HGET', charges, other) or '0')
  redis.call('HDEL', charges, other)
  redis.call('ZREM', results, other)
  if charge > 0 then redis.call('DECRBY', results_bytes, charge) end
end
-- A live job ends: its fields, its retention from now, its charge against the byte bound; past
-- the bound the earliest ended results go (never this one).
local function end_job(now, fields)
  redis.call('HSET', job, unpack(fields))
  local charged = 512 + redis.call('HSTRLEN', job, 'image') + redis.call('HSTRLEN', job, 'detail')
  redis.call('HSET', job, 'charged', charged, 'ended_ms', now)
  redis.call('PEXPIRE', job, retention)
  for _, old in ipairs(redis.call('ZRANGEBYSCORE', results, '-inf', now - retention,
                                  'LIMIT', 0, 256)) do
    forget_result(old)
  end
  redis.call('ZADD', results, now, id)
  redis.call('HSET', charges, id, charged)
  local total = redis.call('INCRBY', results_bytes, charged)
  while total > bound do
    local oldest = redis.call('ZRANGE', results, 0, 0)[1]
    if not oldest or oldest == id then break end
    redis.call('DEL', job_prefix .. oldest)
    forget_result(oldest)
    total = tonumber(redis.call('GET', results_bytes) or '0')
  end
end
local deadline_fields = {'status', 'deadline_exceeded', 'error', 'deadline_exceeded',
                         'detail', 'the job did not finish within its deadline'}
)lua";

// ARGV[6..]: format, etag, deadline ms, poster, scene, max length, max bytes.
constexpr std::string_view add_script = R"lua(
if redis.call('EXISTS', job) == 1 then return {'taken'} end
local scene = ARGV[10]
local length = redis.call('XLEN', stream)
local bytes = tonumber(redis.call('GET', stream_bytes) or '0')
if length >= tonumber(ARGV[11]) or (length > 0 and bytes + #scene > tonumber(ARGV[12])) then
  return {'full', length, bytes}
end
local now = now_ms()
local deadline = now + tonumber(ARGV[8])
local entry = redis.call('XADD', stream, '*', 'id', id, 'scene', scene)
redis.call('HSET', job, 'status', 'queued', 'format', ARGV[6], 'etag', ARGV[7],
           'posted_ms', now, 'deadline_ms', deadline, 'poster', ARGV[9], 'entry', entry,
           'scene_bytes', #scene, 'deliveries', 0)
redis.call('PEXPIRE', job, deadline - now + retention)
redis.call('INCRBY', stream_bytes, #scene)
return {'queued', entry}
)lua";

// ARGV[6..]: entry, instance, max deliveries, scene bytes.
constexpr std::string_view start_script = R"lua(
local entry = ARGV[6]
local record = redis.call('HMGET', job, 'status', 'deadline_ms', 'posted_ms', 'format', 'holder')
if not record[1] then drop_entry(entry, ARGV[9]); return {'gone'} end
if not live(record[1]) then drop_entry(entry, ARGV[9]); return {'ended'} end
local now = now_ms()
if now >= tonumber(record[2]) then
  end_job(now, deadline_fields)
  drop_entry(entry, ARGV[9])
  return {'ended'}
end
local deliveries = redis.call('HINCRBY', job, 'deliveries', 1)
if deliveries > tonumber(ARGV[8]) then
  end_job(now, {'status', 'failed', 'error', 'render_failed', 'detail',
    'the job was handed to a renderer ' .. (deliveries - 1) ..
    ' times (--max-deliveries) and none finished it: each replica stopped (died or stalled) ' ..
    'while it held the job, the last one ' .. (record[5] or '(none)')})
  drop_entry(entry, ARGV[9])
  return {'exhausted', deliveries - 1}
end
redis.call('HSET', job, 'status', 'running', 'holder', ARGV[7])
return {'render', deliveries, now, record[3], record[2], record[4], record[5] or ''}
)lua";

// ARGV[6..]: entry, scene bytes, then field, value pairs.
constexpr std::string_view finish_script = R"lua(
drop_entry(ARGV[6], ARGV[7])
local status = redis.call('HGET', job, 'status')
if not status then return 'gone' end
if not live(status) then return 'lost' end
local fields = {}
for i = 8, #ARGV do fields[#fields + 1] = ARGV[i] end
end_job(now_ms(), fields)
return 'stored'
)lua";

constexpr std::string_view cancel_script = R"lua(
local record = redis.call('HMGET', job, 'status', 'entry', 'scene_bytes')
if not record[1] then return 0 end
if live(record[1]) then
  end_job(now_ms(), {'status', 'cancelled'})
  drop_entry(record[2], record[3])
  return 1
end
redis.call('DEL', job)
forget_result(id)
return 2
)lua";

// ARGV[6..]: the fields to read. Returns {1 if this read decided the deadline, fields}.
constexpr std::string_view view_script = R"lua(
local record = redis.call('HMGET', job, 'status', 'deadline_ms', 'entry', 'scene_bytes')
if not record[1] then return false end
local decided = 0
if live(record[1]) then
  local now = now_ms()
  if now >= tonumber(record[2]) then
    end_job(now, deadline_fields)
    drop_entry(record[3], record[4])
    decided = 1
  end
end
return {decided, redis.call('HMGET', job, unpack(ARGV, 6))}
)lua";

// ARGV[6..]: instance, then (id, entry) pairs. Renews this replica's claim on the entries
// (XCLAIM with idle 0 resets their idle time) and returns each job's status ('gone': expired
// or removed).
constexpr std::string_view heartbeat_script = R"lua(
local claim = {'XCLAIM', stream, group, ARGV[6], 0}
for i = 7, #ARGV, 2 do claim[#claim + 1] = ARGV[i + 1] end
claim[#claim + 1] = 'JUSTID'
redis.call(unpack(claim))
local statuses = {}
for i = 7, #ARGV, 2 do
  statuses[#statuses + 1] = redis.call('HGET', job_prefix .. ARGV[i], 'status') or 'gone'
end
return statuses
)lua";

std::string script_source(redis_job_service::script which) {
    using script = redis_job_service::script;
    std::string_view body;
    switch (which) {
    case script::add:
        body = add_script;
        break;
    case script::start:
        body = start_script;
        break;
    case script::finish:
        body = finish_script;
        break;
    case script::cancel:
        body = cancel_script;
        break;
    case script::view:
        body = view_script;
        break;
    case script::heartbeat:
        body = heartbeat_script;
        break;
    case script::count:
        break;
    }
    return std::string(script_prelude) + std::string(body);
}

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

redis_job_service::redis_job_service(app_state& state, job_store::budget retention)
    : state_(state), retention_(retention), endpoint_([&] {
          auto parsed = parse_redis_url(state.config.job_store);
          if (!parsed.endpoint) {
              throw std::invalid_argument("--job-store: " + parsed.error);
          }
          return *parsed.endpoint;
      }()),
      retention_ms_(std::to_string(
          std::chrono::duration_cast<std::chrono::milliseconds>(retention.retention).count())),
      result_bytes_bound_(std::to_string(retention.bytes)),
      heartbeat_every_(std::clamp(state.config.claim_after / 4, std::chrono::milliseconds(10),
                                  std::chrono::milliseconds(100))) {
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
    return [metrics = &state_.metrics](double ms, bool ok) {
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
        "halfwayd: " + state_.instance + ": job store " + endpoint_.display() + ": " + text;
    if (suppressed_logs_ != 0) {
        line += " (" + std::to_string(suppressed_logs_) + " more such lines in the last second)";
    }
    log_event(log_level::warning, "job_store", line,
              {{"instance", state_.instance},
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
                               {"claim_after_ms", state_.config.claim_after.count()},
                               {"max_deliveries", state_.config.max_deliveries},
                               {"stream_max_length", state_.config.job_stream_max_length},
                               {"stream_max_bytes", state_.config.job_stream_max_bytes}};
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
        return redis_connection::open(endpoint_, state_.config.job_store_timeout, observer());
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
    if (idle_.size() < std::max<std::size_t>(4, state_.config.parse_threads + 2)) {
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
    std::string id;
    for (int i = 0; i < 4; ++i) {
        char part[9];
        std::snprintf(part, sizeof part, "%08x", static_cast<unsigned>(entropy_()));
        id += part;
    }
    return id;
}

void redis_job_service::submit(job_submission job, net::any_io_executor executor,
                               std::function<void(submit_answer)> done) {
    if (state_.draining.load()) {
        state_.metrics.count_rejected();
        done({.id = std::nullopt,
              .refusal = {.why = job_refusal::kind::draining,
                          .detail = "the daemon is shutting down"}});
        return;
    }
    if (const auto down = unavailable_reason()) {
        done({.id = std::nullopt, .refusal = unavailable(*down)});
        return;
    }
    net::post(state_.parsers, [this, job = std::move(job), executor,
                               done = std::move(done)]() mutable {
        submit_answer answer{.id = std::nullopt, .refusal = {}};
        try {
            const std::string deadline_ms = std::to_string(job.deadline.count());
            const std::string max_length = std::to_string(state_.config.job_stream_max_length);
            const std::string max_bytes = std::to_string(state_.config.job_stream_max_bytes);
            const std::string format(renderer::format_name(job.format));
            // 128 random bits collide never in practice; the script still refuses a taken id.
            for (int attempt = 0; attempt < 3 && !answer.id; ++attempt) {
                const std::string id = new_id();
                const std::string key = keys_.job(id);
                auto arguments = common_arguments(id);
                arguments.insert(arguments.end(), {format, job.etag, deadline_ms, state_.instance,
                                                   job.scene_text, max_length, max_bytes});
                const auto reply = with_connection([&](redis_connection& connection) {
                    return run(connection, script::add, job_keys(key), arguments);
                });
                const auto verdict = reply.value()[0].text();
                if (verdict == "queued") {
                    answer.id = id;
                } else if (verdict == "full") {
                    state_.metrics.count_rejected();
                    answer.refusal = {
                        .why = job_refusal::kind::queue_full,
                        .detail = "the shared job stream is full: " +
                                  std::to_string(reply.value()[1].integer()) + " jobs (" +
                                  "--job-stream-max-length=" + max_length + "), " +
                                  std::to_string(reply.value()[2].integer()) +
                                  " bytes of scenes (--job-stream-max-bytes=" + max_bytes + ")"};
                    break;
                }
            }
            if (!answer.id && answer.refusal.detail.empty()) {
                answer.refusal = unavailable("no free job id after 3 tries");
            }
        } catch (const redis_error& error) {
            answer.refusal = unavailable(unavailable_reason().value_or(error.what()));
        }
        net::post(executor, [done = std::move(done), answer = std::move(answer)]() mutable {
            done(std::move(answer));
        });
    });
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
    net::post(state_.parsers, [this, id = std::move(id), with_image, executor,
                               done = std::move(done)]() mutable {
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
                    state_.metrics.count_deadline_exceeded();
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
        net::post(executor, [done = std::move(done), answer = std::move(answer)]() mutable {
            done(std::move(answer));
        });
    });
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
    net::post(
        state_.parsers, [this, id = std::move(id), executor, done = std::move(done)]() mutable {
            remove_answer answer;
            try {
                const std::string key = keys_.job(id);
                const auto reply = with_connection([&](redis_connection& connection) {
                    return run(connection, script::cancel, job_keys(key), common_arguments(id));
                });
                switch (reply.value().integer()) {
                case 1:
                    // The holder, wherever it is, stops the render at its next heartbeat.
                    state_.metrics.count_cancelled(metrics_registry::cancel_reason::deleted);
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
            net::post(executor, [done = std::move(done), answer = std::move(answer)]() mutable {
                done(std::move(answer));
            });
        });
}

// ---- the consumer thread -------------------------------------------------------------------

void redis_job_service::connect_consumer(redis_connection& connection) {
    connection = redis_connection::open(endpoint_, state_.config.job_store_timeout, observer());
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
    const std::size_t workers = state_.workers.size();
    std::size_t held = 0;
    {
        const std::lock_guard lock(held_mutex_);
        held = held_.size();
    }
    const std::size_t local = state_.workers.busy_count() + state_.queue.depth();
    const std::size_t by_held = workers > held ? workers - held : 0;
    const std::size_t by_local = workers > local ? workers - local : 0;
    return std::min(by_held, by_local);
}

void redis_job_service::take(redis_connection& connection, redis_value entries, bool claimed) {
    const std::string instance = state_.instance;
    const std::string max_deliveries = std::to_string(state_.config.max_deliveries);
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
            state_.metrics.count_deliveries_exhausted();
            log("job " + entry->id + " failed: handed to renderers " +
                std::to_string(reply.value()[1].integer()) + " times (--max-deliveries)");
            continue;
        }
        if (verdict != "render") {
            continue; // ended meanwhile (cancelled, expired, past its deadline)
        }
        if (claimed) {
            state_.metrics.count_job_claimed();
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
        net::post(state_.parsers,
                  [this, id = entry->id, scene = std::move(entry->scene), now_ms, posted_ms,
                   deadline_ms, format = format.value_or(renderer::image_format::png)]() mutable {
                      queue_taken(std::move(id), std::move(scene), now_ms, posted_ms, deadline_ms,
                                  format);
                  });
    }
}

void redis_job_service::queue_taken(std::string id, std::string scene_text, std::int64_t now_ms,
                                    std::int64_t posted_ms, std::int64_t deadline_ms,
                                    renderer::image_format format) {
    const auto now = clock::now();
    auto token = std::make_shared<in_flight_token>(state_.renders_in_flight);
    auto parsed = protocol::parse_scene(scene_text, state_.config.limits, &state_.meshes,
                                        &state_.uploaded_meshes);
    if (!parsed.value) {
        // Another replica accepted it under other limits, or a mesh it names by reference is
        // gone (evicted or deleted since): this one cannot render it. The latter keeps its
        // code, which tells the client to upload the mesh again.
        job_outcome outcome;
        const bool mesh_gone = !parsed.faults.empty() &&
                               parsed.faults.front().code == protocol::error_code::unknown_mesh;
        outcome.error =
            mesh_gone ? protocol::error_code::unknown_mesh : protocol::error_code::render_failed;
        outcome.detail = (mesh_gone ? "on replica " + state_.instance + ": "
                                    : "the scene is refused by the limits of replica " +
                                          state_.instance + ": ") +
                         (parsed.faults.empty() ? "" : parsed.faults.front().detail);
        store_outcome(id, std::move(outcome));
        return;
    }
    render_job job;
    job.format = format;
    // Queue wait and deadline count from the POST, on Redis's clock.
    job.enqueued = now - std::chrono::milliseconds(std::max<std::int64_t>(0, now_ms - posted_ms));
    job.cost_ms = renderer::estimate_render_ms(*parsed.value, format, state_.cost_model);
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
        net::post(state_.parsers, [this, id, token, outcome = std::move(outcome)]() mutable {
            store_outcome(id, std::move(outcome));
        });
    };
    if (state_.queue.try_push(std::move(job)) != job_queue::push_result::queued) {
        // Full with /v1/render work, or shutting down: the entry stays pending, unrenewed, and
        // another replica (or this one) claims it after --claim-after-ms.
        release(id);
    }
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
    if (phase == job_phase::done && charge > retention_.bytes) {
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
    const std::string ttl = std::to_string(state_.config.shared_mesh_ttl.count());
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
    const std::string ttl = std::to_string(state_.config.shared_mesh_ttl.count());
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
    arguments.push_back(state_.instance);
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

void redis_job_service::consume() {
    redis_connection connection;
    auto backoff = std::chrono::milliseconds(100);
    constexpr auto max_backoff = std::chrono::milliseconds(2000);
    auto next_heartbeat = clock::now();
    auto next_claim = clock::now();
    auto next_housekeeping = clock::now();
    const auto claim_every = std::max(heartbeat_every_, state_.config.claim_after / 4);
    std::string claim_cursor = "0-0";
    const std::string block_ms = std::to_string(heartbeat_every_.count());
    const std::string claim_after_ms = std::to_string(state_.config.claim_after.count());

    // Until `how_long` has passed, a held job ended (a worker is free) or stop().
    const auto pause = [&](std::chrono::milliseconds how_long) {
        std::unique_lock lock(held_mutex_);
        const auto seen = releases_;
        wake_.wait_for(lock, how_long, [&] { return stopping_.load() || releases_ != seen; });
    };

    while (!stopping_.load()) {
        if (!connection) {
            try {
                connect_consumer(connection);
                connection.set_timeout(state_.config.job_store_timeout + heartbeat_every_);
                backoff = std::chrono::milliseconds(100);
                mark_up();
            } catch (const redis_error& error) {
                connection = redis_connection();
                mark_down(error.what());
                log(std::string(error.what()) + "; retrying in " + std::to_string(backoff.count()) +
                    " ms");
                pause(backoff);
                backoff = std::min(backoff * 2, max_backoff);
                continue;
            }
        }
        try {
            const auto now = clock::now();
            if (now >= next_heartbeat) {
                heartbeat(connection);
                next_heartbeat = now + heartbeat_every_;
            }
            if (now >= next_housekeeping) {
                housekeeping(connection);
                next_housekeeping = now + std::chrono::seconds(1);
            }
            // A round trip worked: requests may use the store again (a request's failure
            // marked it down while this connection still worked).
            mark_up();
            std::size_t free = state_.draining.load() ? 0 : free_slots();
            if (free > 0 && now >= next_claim) {
                const std::string count = std::to_string(free);
                const auto reply =
                    connection
                        .command({"XAUTOCLAIM", keys_.stream, keys_.group, state_.instance,
                                  claim_after_ms, claim_cursor, "COUNT", count})
                        .expect_ok("XAUTOCLAIM");
                claim_cursor = std::string(reply.value()[0].text());
                take(connection, reply.value()[1], true);
                if (claim_cursor == "0-0") {
                    next_claim = now + claim_every;
                }
                free = free_slots();
            }
            if (free > 0) {
                const std::string count = std::to_string(free);
                const auto reply =
                    connection
                        .command({"XREADGROUP", "GROUP", keys_.group, state_.instance, "COUNT",
                                  count, "BLOCK", block_ms, "STREAMS", keys_.stream, ">"})
                        .expect_ok("XREADGROUP");
                if (reply.value().is_array() && reply.value().size() > 0) {
                    take(connection, reply.value()[0][1], false);
                }
            } else {
                pause(heartbeat_every_);
            }
        } catch (const redis_error& error) {
            connection = redis_connection();
            mark_down(error.what());
            log(std::string(error.what()) + "; reconnecting");
        }
    }
}

} // namespace halfway::server
