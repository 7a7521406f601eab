#include <halfway/protocol/limits.hpp>
#include <halfway/server/app/settings.hpp>
#include <halfway/server/http/cors.hpp>
#include <halfway/server/jobs/redis_client.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <optional>
#include <system_error>
#include <type_traits>
#include <unistd.h>
#include <utility>

namespace halfway::server {

namespace {

namespace kind = setting_kind;

// The member that `members` lead to from `config`: ((config.*first).*second)...
// The return type is spelled out rather than deduced, so that the address of an instance can
// be taken where its type is not yet known to the compiler (clang needs it so).
template <typename Config, auto... members>
auto member_path(Config& config) -> decltype((config.*....*members)) {
    return (config.*....*members);
}

// The place of a member of server_config, or of a member of one of its members:
// at<&server_config::transport, &transport_settings::idle_timeout>().
template <auto... members>
constexpr auto at() {
    using value = std::remove_cvref_t<decltype(member_path<server_config, members...>(
        std::declval<server_config&>()))>;
    return setting_place<value>{&member_path<server_config, members...>,
                                &member_path<const server_config, members...>};
}

// The whole text as one number of type Number, or nullopt.
template <typename Number>
std::optional<Number> parse_exact(std::string_view text) {
    Number value{};
    const char* end = text.data() + text.size();
    const auto [stop, error] = std::from_chars(text.data(), end, value);
    if (error != std::errc{} || stop != end) {
        return std::nullopt;
    }
    return value;
}

std::string quoted(std::string_view text) {
    return "'" + std::string(text) + "'";
}

std::string not_a_number(std::string_view text, const std::string& min) {
    return quoted(text) + " is not a number >= " + min;
}

// The rows' own checks.

std::string port_in_range(std::string_view text) {
    const auto port = parse_exact<unsigned>(text);
    return port && *port > 65535 ? "port must be at most 65535" : "";
}

std::string nice_in_range(std::string_view text) {
    const auto nice = parse_exact<unsigned>(text);
    return nice && *nice > 19 ? quoted(text) + " is past 19, the lowest priority" : "";
}

std::string redis_url_or_empty(std::string_view text) {
    if (text.empty()) {
        return {};
    }
    auto parsed = parse_redis_url(text);
    return parsed.endpoint ? std::string() : std::move(parsed.error);
}

std::string executable_file(std::string_view text) {
    return ::access(std::string(text).c_str(), X_OK) == 0
               ? ""
               : quoted(text) + " is not an executable file";
}

// A std::size_t member (--max-connections) takes whole_number's std::uint64_t place.
static_assert(std::is_same_v<std::size_t, std::uint64_t>);

// Every setting of the daemon's own, in the order of --help.
constexpr std::array own_rows{
    setting{.flag = "port",
            .help = "TCP port; 0 picks an ephemeral one",
            .value = kind::whole_number{.place = at<&server_config::port>(), .min = 0},
            .check = port_in_range},
    setting{.flag = "bind",
            .help = "address to listen on",
            .value = kind::text{at<&server_config::bind>()}},
    setting{.flag = "workers",
            .help = "render threads, each with its own GL context",
            .value = kind::whole_number{.place = at<&server_config::workers>(), .min = 1},
            .shown_default = "1 per 2 cores, at least 2, at most 8"},
    setting{.flag = "egl-device",
            .help = "auto, surfaceless, an EGL device index or a DRM node such as "
                    "/dev/dri/renderD128",
            .value = kind::text{at<&server_config::worker, &worker_options::context,
                                   &renderer::context_options::device>()}},
    setting{.flag = "static",
            .help = "a folder whose files are served for GET / (index.html) and /PATH",
            .value = kind::folder{at<&server_config::static_dir>()},
            .shown_default = "none"},
    setting{.flag = "cors-origin",
            .help = "an origin (scheme://host[:port]) whose pages may call the API, or * for "
                    "any; repeatable (docs/daemon.md)",
            .value = kind::repeated_text{at<&server_config::cors_origins>()},
            .shown_default = "none",
            .check = check_cors_origin},
    setting{.flag = "max-header-bytes",
            .help = "request header bytes (431 past it)",
            .value =
                kind::whole_number{
                    .place = at<&server_config::transport, &transport_settings::max_header_bytes>(),
                    .min = 1}},
    setting{.flag = "max-connections",
            .help = "connections served at once; one more is answered 503 and closed",
            .value =
                kind::whole_number{
                    .place = at<&server_config::transport, &transport_settings::max_connections>(),
                    .min = 1}},
    setting{.flag = "max-inflight-body-bytes",
            .help = "request body bytes being received or held by requests not yet answered, "
                    "over all connections (503 past it; keep it >= --max-body-bytes)",
            .value = kind::whole_number{.place = at<&server_config::transport,
                                                    &transport_settings::max_inflight_body_bytes>(),
                                        .min = 1}},
    setting{.flag = "header-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value =
                kind::milliseconds{
                    at<&server_config::transport, &transport_settings::header_timeout>()}},
    setting{
        .flag = "idle-timeout-ms",
        .help = "milliseconds (docs/daemon.md)",
        .value =
            kind::milliseconds{at<&server_config::transport, &transport_settings::idle_timeout>()}},
    setting{
        .flag = "body-timeout-ms",
        .help = "milliseconds (docs/daemon.md)",
        .value =
            kind::milliseconds{at<&server_config::transport, &transport_settings::body_timeout>()}},
    setting{.flag = "write-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value =
                kind::milliseconds{
                    at<&server_config::transport, &transport_settings::write_timeout>()}},
    setting{.flag = "drain-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value = kind::milliseconds{at<&server_config::drain_timeout>()}},
    setting{.flag = "canary-interval-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value =
                kind::milliseconds{at<&server_config::worker, &worker_options::canary_interval>()}},
    setting{.flag = "render-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value =
                kind::milliseconds{at<&server_config::worker, &worker_options::render_timeout>()}},
    setting{.flag = "job-store-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value = kind::milliseconds{at<&server_config::job_store_timeout>()}},
    setting{.flag = "claim-after-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value = kind::milliseconds{at<&server_config::claim_after>()}},
    setting{.flag = "shared-mesh-ttl-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value = kind::milliseconds{at<&server_config::shared_mesh_ttl>()}},
    setting{.flag = "import-timeout-ms",
            .help = "milliseconds (docs/daemon.md)",
            .value = kind::milliseconds{at<&server_config::import_timeout>()}},
    setting{.flag = "abort-on-hang",
            .help = "a render past --render-timeout-ms ends the process with exit status 4 "
                    "instead of replacing its worker (true or false)",
            .value = kind::boolean{at<&server_config::worker, &worker_options::abort_on_hang>()}},
    setting{.flag = "worker-nice",
            .help = "how much lower the render workers' scheduling priority is than the "
                    "daemon's, as a nice increment 0..19 (0: the same; docs/daemon.md)",
            .value =
                kind::whole_number{
                    .place = at<&server_config::worker, &worker_options::nice_increment>(),
                    .min = 0},
            .check = nice_in_range},
    setting{.flag = "draw-batch-triangles",
            .help = "objects of more triangles are drawn in batches of this many, so that a "
                    "render whose job ended stops within about two batches (0: no batches)",
            .value =
                kind::whole_number{
                    .place = at<&server_config::worker, &worker_options::draw_batch_triangles>(),
                    .min = 0}},
    setting{.flag = "result-cache-bytes",
            .help = "bytes of finished /v1/render images kept by ETag, answered without "
                    "rendering (0: no cache)",
            .value =
                kind::whole_number{.place = at<&server_config::result_cache_bytes>(), .min = 0}},
    setting{.flag = "mesh-cache-bytes",
            .help = "bytes of parsed explicit meshes kept by their exact JSON text, so that a "
                    "scene that changes only its lights is not parsed again (0: no cache)",
            .value = kind::whole_number{.place = at<&server_config::mesh_cache_bytes>(), .min = 0}},
    setting{.flag = "geometry-cache-bytes",
            .help = "bytes of uploaded geometry each worker keeps by mesh, drawn again without "
                    "building or uploading it (0: no cache)",
            .value =
                kind::whole_number{
                    .place = at<&server_config::worker, &worker_options::geometry_cache_bytes>(),
                    .min = 0}},
    setting{.flag = "mesh-store-bytes",
            .help = "bytes of meshes uploaded by POST /v1/meshes, which scenes name by "
                    "reference; the least recently used go first (0: uploads are refused, 413)",
            .value = kind::whole_number{.place = at<&server_config::mesh_store_bytes>(), .min = 0}},
    setting{.flag = "max-queued-bytes",
            .help = "request bytes of the scenes waiting in the render queue (503 queue_full "
                    "past it)",
            .value = kind::whole_number{.place = at<&server_config::max_queued_bytes>(), .min = 0},
            .in_info = true},
    setting{.flag = "max-render-cost-ms",
            .help = "a scene predicted to cost more milliseconds of one worker is refused (422 "
                    "too_costly)",
            .value = kind::cost_ms{at<&server_config::max_render_cost_ms>()},
            .in_info = true},
    setting{.flag = "max-queued-cost-ms",
            .help = "predicted milliseconds of work waiting in the render queue (503 queue_full "
                    "past it)",
            .value = kind::cost_ms{at<&server_config::max_queued_cost_ms>()},
            .in_info = true},
    setting{.flag = "parse-threads",
            .help = "threads that parse, validate and hash scenes off the I/O thread",
            .value = kind::whole_number{.place = at<&server_config::parse_threads>(), .min = 1}},
    setting{.flag = "importer",
            .help = "the program that reads model bodies of POST /v1/meshes, one process each "
                    "(docs/import.md)",
            .value = kind::text{at<&server_config::importer>()},
            .shown_default = "halfway-import-worker next to halfwayd, else ../tools/ from it",
            .check = executable_file},
    setting{.flag = "import-concurrency",
            .help = "model bodies imported at once (each a process)",
            .value =
                kind::whole_number{.place = at<&server_config::import_concurrency>(), .min = 1}},
    setting{.flag = "import-memory-mib",
            .help = "address space of each importer process, in MiB (0: no bound)",
            .value =
                kind::whole_number{.place = at<&server_config::import_memory_mib>(), .min = 0}},
    setting{.flag = "import-max-output-bytes",
            .help = "bytes of mesh JSON an importer process may write (422 bad_model past it)",
            .value = kind::whole_number{.place = at<&server_config::import_max_output_bytes>(),
                                        .min = 1}},
    setting{.flag = "job-store",
            .help = "redis://[[USER]:PASSWORD@]HOST[:PORT][/DB]: /v1/jobs shared by every "
                    "replica through Redis (docs/scaling.md); empty: in this process",
            .value = kind::text{at<&server_config::job_store>()},
            .shown_default = "empty",
            .check = redis_url_or_empty},
    setting{.flag = "instance",
            .help = "this replica's name in logs, metrics and job records",
            .value = kind::text{at<&server_config::instance>()},
            .shown_default = "HOST-PID"},
    setting{.flag = "log-format",
            .help = "text (a timestamp and the message) or json (one object per line: time, "
                    "level, event, and a request's fields)",
            .value = kind::log_format_name{at<&server_config::log_output_format>()}},
    setting{.flag = "max-deliveries",
            .help = "with --job-store: a job handed to renderers this many times without being "
                    "finished fails (render_failed) instead of being claimed again",
            .value = kind::whole_number{.place = at<&server_config::max_deliveries>(), .min = 1}},
    setting{.flag = "job-stream-max-length",
            .help = "with --job-store: jobs queued or running over all replicas (503 queue_full "
                    "past it)",
            .value =
                kind::whole_number{.place = at<&server_config::job_stream_max_length>(), .min = 1}},
    setting{.flag = "job-stream-max-bytes",
            .help = "with --job-store: scene bytes of the jobs queued or running over all "
                    "replicas (503 queue_full past it)",
            .value =
                kind::whole_number{.place = at<&server_config::job_stream_max_bytes>(), .min = 1}},
    setting{.flag = "inject-context-loss-every",
            .help = "testing aid: after every Nth job a worker's context counts as lost (0: "
                    "never)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::context_loss_every>(),
                                        .min = 0}},
    setting{.flag = "inject-canary-failures",
            .help = "testing aid: the first N canaries after start-up fail (0: none)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::canary_failures>(),
                                        .min = 0}},
    setting{.flag = "inject-hang-every",
            .help = "testing aid: every Nth job of a worker hangs for ever, deaf to "
                    "cancellation (0: never)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::hang_every>(),
                                        .min = 0}},
    setting{.flag = "inject-alloc-fault-every",
            .help = "testing aid: every Nth job of a worker throws std::bad_alloc from its "
                    "render (0: never)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::alloc_fault_every>(),
                                        .min = 0}},
    setting{.flag = "inject-encode-fault-every",
            .help = "testing aid: every Nth job of a worker throws from its encoder (0: never)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::encode_fault_every>(),
                                        .min = 0}},
    setting{.flag = "inject-complete-fault-every",
            .help = "testing aid: every Nth job of a worker throws from its completion (0: "
                    "never)",
            .value = kind::whole_number{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::complete_fault_every>(),
                                        .min = 0}},
    setting{.flag = "inject-complete-delay-ms",
            .help = "testing aid: a worker waits N ms between deciding a job's end and "
                    "delivering it (0: no wait)",
            .value = kind::milliseconds{.place = at<&server_config::worker, &worker_options::faults,
                                                    &fault_plan::complete_delay>(),
                                        .min = 0,
                                        .max = std::numeric_limits<std::uint32_t>::max()}},
};

// The own rows, then one row per limit, its flag the limit's name with '-' for '_'.
std::vector<setting> all_rows() {
    static const std::vector<std::string> limit_flags = [] {
        std::vector<std::string> flags;
        for (const auto& field : protocol::limit_fields()) {
            std::string flag(field.name);
            std::replace(flag.begin(), flag.end(), '_', '-');
            flags.push_back(std::move(flag));
        }
        return flags;
    }();
    std::vector<setting> rows(own_rows.begin(), own_rows.end());
    const auto fields = protocol::limit_fields();
    for (std::size_t i = 0; i < fields.size(); ++i) {
        rows.push_back({.flag = limit_flags[i],
                        .help = fields[i].description,
                        .value = kind::limit{fields[i].name}});
    }
    return rows;
}

// Parsing a text into its place: an error sentence, or "" once it is set.

std::string set_value(const kind::whole_number& row, std::string_view text, server_config& target) {
    return std::visit(
        [&](auto place) {
            using number = std::remove_cvref_t<decltype(place.to(target))>;
            const auto value = parse_exact<std::uint64_t>(text);
            if (!value || *value < row.min ||
                *value > static_cast<std::uint64_t>(std::numeric_limits<number>::max())) {
                return not_a_number(text, std::to_string(row.min));
            }
            place.to(target) = static_cast<number>(*value);
            return std::string();
        },
        row.place);
}

std::string set_value(const kind::milliseconds& row, std::string_view text, server_config& target) {
    const auto value = parse_exact<std::uint64_t>(text);
    if (!value || *value < row.min || *value > row.max) {
        return not_a_number(text, std::to_string(row.min));
    }
    row.place.to(target) = std::chrono::milliseconds(*value);
    return {};
}

std::string set_value(const kind::cost_ms& row, std::string_view text, server_config& target) {
    const auto value = parse_exact<double>(text);
    if (!value || *value < row.min) {
        return not_a_number(text, std::to_string(row.min));
    }
    row.place.to(target) = *value;
    return {};
}

std::string set_value(const kind::text& row, std::string_view text, server_config& target) {
    row.place.to(target) = std::string(text);
    return {};
}

std::string set_value(const kind::folder& row, std::string_view text, server_config& target) {
    std::error_code error;
    auto folder = std::filesystem::canonical(std::filesystem::path(text), error);
    if (error || !std::filesystem::is_directory(folder, error)) {
        return quoted(text) + " is not a folder";
    }
    row.place.to(target) = folder.string();
    return {};
}

std::string set_value(const kind::boolean& row, std::string_view text, server_config& target) {
    if (text != "true" && text != "false" && text != "1" && text != "0") {
        return quoted(text) + " is not true, false, 1 or 0";
    }
    row.place.to(target) = text == "true" || text == "1";
    return {};
}

std::string set_value(const kind::log_format_name& row, std::string_view text,
                      server_config& target) {
    const auto format = parse_log_format(text);
    if (!format) {
        return "must be text or json";
    }
    row.place.to(target) = *format;
    return {};
}

std::string set_value(const kind::repeated_text& row, std::string_view text,
                      server_config& target) {
    row.place.to(target).emplace_back(text);
    return {};
}

std::string set_value(const kind::limit& row, std::string_view text, server_config& target) {
    return protocol::set_limit(target.limits, row.name, text);
}

// A value as --help shows it, and as /v1/info reports it.

std::string shown(const kind::whole_number& row, const server_config& values) {
    return std::visit([&](auto place) { return std::to_string(place.from(values)); }, row.place);
}

std::string shown(const kind::milliseconds& row, const server_config& values) {
    return std::to_string(row.place.from(values).count());
}

std::string shown(const kind::cost_ms& row, const server_config& values) {
    return std::to_string(std::lround(row.place.from(values)));
}

std::string shown(const kind::text& row, const server_config& values) {
    return row.place.from(values);
}

std::string shown(const kind::folder& row, const server_config& values) {
    return row.place.from(values);
}

std::string shown(const kind::boolean& row, const server_config& values) {
    return row.place.from(values) ? "true" : "false";
}

std::string shown(const kind::log_format_name& row, const server_config& values) {
    return std::string(to_string(row.place.from(values)));
}

std::string shown(const kind::repeated_text& row, const server_config& values) {
    std::string joined;
    for (const auto& value : row.place.from(values)) {
        joined += (joined.empty() ? "" : ", ") + value;
    }
    return joined.empty() ? "none" : joined;
}

std::string shown(const kind::limit& row, const server_config& values) {
    return protocol::to_json(values.limits).at(std::string(row.name)).dump();
}

nlohmann::json reported(const kind::whole_number& row, const server_config& values) {
    return std::visit([&](auto place) { return nlohmann::json(place.from(values)); }, row.place);
}

nlohmann::json reported(const kind::milliseconds& row, const server_config& values) {
    return row.place.from(values).count();
}

nlohmann::json reported(const kind::limit& row, const server_config& values) {
    return protocol::to_json(values.limits).at(std::string(row.name));
}

nlohmann::json reported(const kind::log_format_name& row, const server_config& values) {
    return to_string(row.place.from(values));
}

template <typename Kind>
nlohmann::json reported(const Kind& row, const server_config& values) {
    return row.place.from(values);
}

} // namespace

std::span<const setting> daemon_settings() {
    static const std::vector<setting> rows = all_rows();
    return rows;
}

const setting* find_setting(std::string_view flag) {
    for (const auto& row : daemon_settings()) {
        if (row.flag == flag) {
            return &row;
        }
    }
    return nullptr;
}

std::string environment_variable(const setting& row) {
    std::string name = "HALFWAY_";
    for (const char c : row.flag) {
        name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    return name;
}

std::string default_text(const setting& row) {
    if (!row.shown_default.empty()) {
        return std::string(row.shown_default);
    }
    static const server_config defaults;
    return std::visit([](const auto& value) { return shown(value, defaults); }, row.value);
}

bool is_switch(const setting& row) {
    return std::holds_alternative<kind::boolean>(row.value);
}

std::string apply_setting(const setting& row, std::string_view text, server_config& config) {
    if (row.check != nullptr) {
        if (auto error = row.check(text); !error.empty()) {
            return error;
        }
    }
    return std::visit([&](const auto& value) { return set_value(value, text, config); }, row.value);
}

std::string apply_environment(server_config& config) {
    for (const auto& row : daemon_settings()) {
        const std::string name = environment_variable(row);
        const char* text = std::getenv(name.c_str());
        if (text == nullptr || *text == '\0') {
            continue;
        }
        if (const auto error = apply_setting(row, text, config); !error.empty()) {
            return name + ": " + error;
        }
    }
    return {};
}

void print_settings(std::ostream& out) {
    for (const auto& row : daemon_settings()) {
        out << "  --" << row.flag << "=VALUE  " << row.help << " (" << default_text(row) << ")\n";
    }
}

nlohmann::json info_settings(const server_config& config) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& row : daemon_settings()) {
        if (!row.in_info) {
            continue;
        }
        std::string key(row.flag);
        std::replace(key.begin(), key.end(), '-', '_');
        out[key] =
            std::visit([&](const auto& value) { return reported(value, config); }, row.value);
    }
    return out;
}

} // namespace halfway::server
