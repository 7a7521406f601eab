// halfwayd: the render daemon. Flags and environment variables are described by --help and in
// docs/daemon.md.

#include <halfway/protocol/limits.hpp>
#include <halfway/server/app/app_state.hpp>
#include <halfway/server/daemon/probe.hpp>
#include <halfway/server/daemon/server.hpp>
#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/http/cors.hpp>
#include <halfway/server/jobs/redis_client.hpp>
#include <halfway/server/meshes/model_import_process.hpp>
#include <halfway/server/ops/build_info.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>
#include <system_error>
#include <thread>
#include <tuple>
#include <unistd.h>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace server = halfway::server;

// One setting that a flag (--name=VALUE or --name VALUE) and an environment variable
// (HALFWAY_NAME) can both set. `apply` returns an error sentence, or "" on success.
struct option {
    std::string name; // "max-width"
    std::string description;
    std::string default_text;
    std::function<std::string(server::server_config&, std::string_view)> apply;
    // A switch: --name alone means --name=true (it takes no following argument).
    bool is_switch = false;
};

template <typename Number>
std::string parse_number(std::string_view text, Number& out, Number min_value) {
    Number value{};
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (error != std::errc{} || end != text.data() + text.size() || value < min_value) {
        return "'" + std::string(text) + "' is not a number >= " + std::to_string(min_value);
    }
    out = value;
    return {};
}

std::string env_name(std::string_view flag) {
    std::string name = "HALFWAY_";
    for (const char c : flag) {
        name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    return name;
}

std::vector<option> make_options() {
    const server::server_config defaults;
    std::vector<option> options;
    options.push_back({"port", "TCP port; 0 picks an ephemeral one", std::to_string(defaults.port),
                       [](server::server_config& c, std::string_view v) {
                           unsigned port = 0;
                           if (auto e = parse_number(v, port, 0u); !e.empty()) {
                               return e;
                           }
                           if (port > 65535) {
                               return std::string("port must be at most 65535");
                           }
                           c.port = static_cast<std::uint16_t>(port);
                           return std::string();
                       }});
    options.push_back({"bind", "address to listen on", defaults.bind,
                       [](server::server_config& c, std::string_view v) {
                           c.bind = std::string(v);
                           return std::string();
                       }});
    options.push_back({"workers", "render threads, each with its own GL context",
                       "1 per 2 cores, at least 2, at most 8",
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.workers, 1u);
                       }});
    options.push_back({"egl-device",
                       "auto, surfaceless, an EGL device index or a DRM node such as "
                       "/dev/dri/renderD128",
                       defaults.egl_device, [](server::server_config& c, std::string_view v) {
                           c.egl_device = std::string(v);
                           return std::string();
                       }});
    options.push_back({"static", "a folder whose files are served for GET / (index.html) and /PATH",
                       "none", [](server::server_config& c, std::string_view v) {
                           // Canonical once, here: every request's resolved path is compared with
                           // it.
                           std::error_code ec;
                           auto folder = std::filesystem::canonical(std::filesystem::path(v), ec);
                           if (ec || !std::filesystem::is_directory(folder, ec)) {
                               return "'" + std::string(v) + "' is not a folder";
                           }
                           c.static_dir = folder.string();
                           return std::string();
                       }});
    options.push_back({"cors-origin",
                       "an origin (scheme://host[:port]) whose pages may call the API, or * for "
                       "any; repeatable (docs/daemon.md)",
                       "none", [](server::server_config& c, std::string_view v) {
                           if (auto e = server::check_cors_origin(v); !e.empty()) {
                               return e;
                           }
                           c.cors_origins.emplace_back(v);
                           return std::string();
                       }});
    options.push_back({"max-header-bytes", "request header bytes (431 past it)",
                       std::to_string(defaults.max_header_bytes),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.max_header_bytes, 1u);
                       }});
    options.push_back({"max-connections",
                       "connections served at once; one more is answered 503 and closed",
                       std::to_string(defaults.max_connections),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.max_connections, std::size_t{1});
                       }});
    options.push_back({"max-inflight-body-bytes",
                       "request body bytes being received or held by requests not yet answered, "
                       "over all connections (503 past it; keep it >= --max-body-bytes)",
                       std::to_string(defaults.max_inflight_body_bytes),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.max_inflight_body_bytes, std::uint64_t{1});
                       }});
    using member = std::chrono::milliseconds server::server_config::*;
    const std::pair<const char*, member> timeouts[] = {
        {"header-timeout-ms", &server::server_config::header_timeout},
        {"idle-timeout-ms", &server::server_config::idle_timeout},
        {"body-timeout-ms", &server::server_config::body_timeout},
        {"write-timeout-ms", &server::server_config::write_timeout},
        {"drain-timeout-ms", &server::server_config::drain_timeout},
        {"canary-interval-ms", &server::server_config::canary_interval},
        {"render-timeout-ms", &server::server_config::render_timeout},
        {"job-store-timeout-ms", &server::server_config::job_store_timeout},
        {"claim-after-ms", &server::server_config::claim_after},
        {"shared-mesh-ttl-ms", &server::server_config::shared_mesh_ttl},
        {"import-timeout-ms", &server::server_config::import_timeout},
    };
    for (const auto& [name, field] : timeouts) {
        options.push_back({name, "milliseconds (docs/daemon.md)",
                           std::to_string((defaults.*field).count()),
                           [field = field](server::server_config& c, std::string_view v) {
                               std::uint64_t ms = 0;
                               if (auto e = parse_number(v, ms, std::uint64_t{1}); !e.empty()) {
                                   return e;
                               }
                               c.*field = std::chrono::milliseconds(ms);
                               return std::string();
                           }});
    }
    options.push_back({"abort-on-hang",
                       "a render past --render-timeout-ms ends the process with exit status 4 "
                       "instead of replacing its worker (true or false)",
                       "false",
                       [](server::server_config& c, std::string_view v) {
                           if (v != "true" && v != "false" && v != "1" && v != "0") {
                               return "'" + std::string(v) + "' is not true, false, 1 or 0";
                           }
                           c.abort_on_hang = v == "true" || v == "1";
                           return std::string();
                       },
                       true});
    options.push_back({"worker-nice",
                       "how much lower the render workers' scheduling priority is than the "
                       "daemon's, as a nice increment 0..19 (0: the same; docs/daemon.md)",
                       std::to_string(defaults.worker_nice),
                       [](server::server_config& c, std::string_view v) {
                           unsigned nice = 0;
                           if (auto e = parse_number(v, nice, 0u); !e.empty()) {
                               return e;
                           }
                           if (nice > 19) {
                               return "'" + std::string(v) + "' is past 19, the lowest priority";
                           }
                           c.worker_nice = nice;
                           return std::string();
                       }});
    options.push_back({"draw-batch-triangles",
                       "objects of more triangles are drawn in batches of this many, so that a "
                       "render whose job ended stops within about two batches (0: no batches)",
                       std::to_string(defaults.draw_batch_triangles),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.draw_batch_triangles, std::uint32_t{0});
                       }});
    using budget = std::uint64_t server::server_config::*;
    const std::tuple<const char*, const char*, budget> budgets[] = {
        {"result-cache-bytes",
         "bytes of finished /v1/render images kept by ETag, answered without rendering (0: no "
         "cache)",
         &server::server_config::result_cache_bytes},
        {"mesh-cache-bytes",
         "bytes of parsed explicit meshes kept by their exact JSON text, so that a scene that "
         "changes only its lights is not parsed again (0: no cache)",
         &server::server_config::mesh_cache_bytes},
        {"geometry-cache-bytes",
         "bytes of uploaded geometry each worker keeps by mesh, drawn again without building or "
         "uploading it (0: no cache)",
         &server::server_config::geometry_cache_bytes},
        {"mesh-store-bytes",
         "bytes of meshes uploaded by POST /v1/meshes, which scenes name by reference; the "
         "least recently used go first (0: uploads are refused, 413)",
         &server::server_config::mesh_store_bytes},
        {"max-queued-bytes",
         "request bytes of the scenes waiting in the render queue (503 queue_full past it)",
         &server::server_config::max_queued_bytes},
    };
    for (const auto& [name, description, field] : budgets) {
        options.push_back({name, description, std::to_string(defaults.*field),
                           [field = field](server::server_config& c, std::string_view v) {
                               return parse_number(v, c.*field, std::uint64_t{0});
                           }});
    }
    using cost = double server::server_config::*;
    const std::tuple<const char*, const char*, cost> costs[] = {
        {"max-render-cost-ms",
         "a scene predicted to cost more milliseconds of one worker is refused (422 too_costly)",
         &server::server_config::max_render_cost_ms},
        {"max-queued-cost-ms",
         "predicted milliseconds of work waiting in the render queue (503 queue_full past it)",
         &server::server_config::max_queued_cost_ms},
    };
    for (const auto& [name, description, field] : costs) {
        options.push_back({name, description, std::to_string(std::lround(defaults.*field)),
                           [field = field](server::server_config& c, std::string_view v) {
                               return parse_number(v, c.*field, 1.0);
                           }});
    }
    options.push_back(
        {"parse-threads", "threads that parse, validate and hash scenes off the I/O thread",
         std::to_string(defaults.parse_threads), [](server::server_config& c, std::string_view v) {
             return parse_number(v, c.parse_threads, 1u);
         }});
    options.push_back({"importer",
                       "the program that reads model bodies of POST /v1/meshes, one process each "
                       "(docs/import.md)",
                       "halfway-import-worker next to halfwayd, else ../tools/ from it",
                       [](server::server_config& c, std::string_view v) {
                           if (::access(std::string(v).c_str(), X_OK) != 0) {
                               return "'" + std::string(v) + "' is not an executable file";
                           }
                           c.importer = std::string(v);
                           return std::string();
                       }});
    options.push_back({"import-concurrency", "model bodies imported at once (each a process)",
                       std::to_string(defaults.import_concurrency),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.import_concurrency, 1u);
                       }});
    options.push_back({"import-memory-mib",
                       "address space of each importer process, in MiB (0: no bound)",
                       std::to_string(defaults.import_memory_mib),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.import_memory_mib, std::uint64_t{0});
                       }});
    options.push_back({"import-max-output-bytes",
                       "bytes of mesh JSON an importer process may write (422 bad_model past it)",
                       std::to_string(defaults.import_max_output_bytes),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.import_max_output_bytes, std::uint64_t{1});
                       }});
    options.push_back({"job-store",
                       "redis://[[USER]:PASSWORD@]HOST[:PORT][/DB]: /v1/jobs shared by every "
                       "replica through Redis (docs/scaling.md); empty: in this process",
                       "empty", [](server::server_config& c, std::string_view v) {
                           if (!v.empty()) {
                               if (auto parsed = server::parse_redis_url(v); !parsed.endpoint) {
                                   return parsed.error;
                               }
                           }
                           c.job_store = std::string(v);
                           return std::string();
                       }});
    options.push_back({"instance", "this replica's name in logs, metrics and job records",
                       "HOST-PID", [](server::server_config& c, std::string_view v) {
                           c.instance = std::string(v);
                           return std::string();
                       }});
    options.push_back({"log-format",
                       "text (a timestamp and the message) or json (one object per line: "
                       "time, level, event, and a request's fields)",
                       "text", [](server::server_config& c, std::string_view v) {
                           const auto format = server::parse_log_format(v);
                           if (!format) {
                               return std::string("must be text or json");
                           }
                           c.log_output_format = *format;
                           return std::string();
                       }});
    options.push_back({"max-deliveries",
                       "with --job-store: a job handed to renderers this many times without "
                       "being finished fails (render_failed) instead of being claimed again",
                       std::to_string(defaults.max_deliveries),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.max_deliveries, std::uint32_t{1});
                       }});
    options.push_back({"job-stream-max-length",
                       "with --job-store: jobs queued or running over all replicas (503 "
                       "queue_full past it)",
                       std::to_string(defaults.job_stream_max_length),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.job_stream_max_length, std::uint64_t{1});
                       }});
    options.push_back({"job-stream-max-bytes",
                       "with --job-store: scene bytes of the jobs queued or running over all "
                       "replicas (503 queue_full past it)",
                       std::to_string(defaults.job_stream_max_bytes),
                       [](server::server_config& c, std::string_view v) {
                           return parse_number(v, c.job_stream_max_bytes, std::uint64_t{1});
                       }});
    using counter = std::uint32_t server::server_config::*;
    const std::tuple<const char*, const char*, counter> faults[] = {
        {"inject-context-loss-every",
         "testing aid: after every Nth job a worker's context counts as lost (0: never)",
         &server::server_config::inject_context_loss_every},
        {"inject-canary-failures",
         "testing aid: the first N canaries after start-up fail (0: none)",
         &server::server_config::inject_canary_failures},
        {"inject-hang-every",
         "testing aid: every Nth job of a worker hangs for ever, deaf to cancellation (0: never)",
         &server::server_config::inject_hang_every},
        {"inject-alloc-fault-every",
         "testing aid: every Nth job of a worker throws std::bad_alloc from its render (0: never)",
         &server::server_config::inject_alloc_fault_every},
        {"inject-encode-fault-every",
         "testing aid: every Nth job of a worker throws from its encoder (0: never)",
         &server::server_config::inject_encode_fault_every},
        {"inject-complete-fault-every",
         "testing aid: every Nth job of a worker throws from its completion (0: never)",
         &server::server_config::inject_complete_fault_every},
        {"inject-complete-delay-ms",
         "testing aid: a worker waits N ms between deciding a job's end and delivering it (0: "
         "no wait)",
         &server::server_config::inject_complete_delay_ms},
    };
    for (const auto& [name, description, field] : faults) {
        options.push_back(
            {name, description, "0", [field = field](server::server_config& c, std::string_view v) {
                 return parse_number(v, c.*field, std::uint32_t{0});
             }});
    }
    const auto limit_defaults = protocol::to_json(defaults.limits);
    for (const auto& field : protocol::limit_fields()) {
        std::string flag(field.name);
        std::replace(flag.begin(), flag.end(), '_', '-');
        options.push_back(
            {flag, std::string(field.description),
             limit_defaults.at(std::string(field.name)).dump(),
             [name = std::string(field.name)](server::server_config& c, std::string_view v) {
                 return protocol::set_limit(c.limits, name, v);
             }});
    }
    return options;
}

void print_usage(std::ostream& out, const std::vector<option>& options) {
    out << "usage: halfwayd [--port N] [--bind ADDR] [--workers N] [--static DIR] [--LIMIT=N]...\n"
           "       halfwayd --routes    print the route table as JSON and exit\n"
           "       halfwayd --version   print the version (as GET /v1/info reports it) and exit\n"
           "       halfwayd --probe URL [--probe-timeout-ms N]\n"
           "                            GET URL: exit 0 on a 2xx answer, 1 otherwise (a\n"
           "                            container HEALTHCHECK without curl; docs/scaling.md)\n"
           "\n"
           "Serves the halfway render API over HTTP/1.1 (docs/daemon.md). Prints\n"
           "'listening on http://ADDR:PORT' as the first line on stdout once accepting.\n"
           "SIGTERM or SIGINT drains the queue and exits 0; a second signal exits at once.\n"
           "\n"
           "Every option is also read from the environment as HALFWAY_NAME (for example\n"
           "HALFWAY_MAX_WIDTH=1024); a flag wins over the environment.\n"
           "LP_NUM_THREADS (Mesa llvmpipe) is set to 2 x cores / workers unless already set.\n"
           "\n";
    for (const auto& item : options) {
        out << "  --" << item.name << "=VALUE  " << item.description << " (" << item.default_text
            << ")\n";
    }
}

} // namespace

int main(int argc, char** argv) {
    const std::vector<std::string> args(argv + 1, argv + argc);
    // The probe is a client: it reads no HALFWAY_* setting, so the daemon's environment in a
    // container cannot make its own health check fail.
    if (std::any_of(args.begin(), args.end(), [](const std::string& arg) {
            return arg == "--probe" || arg.rfind("--probe=", 0) == 0;
        })) {
        return server::probe_command(args, std::cout, std::cerr);
    }
    // Before the environment is read: a bad HALFWAY_* setting does not hide the version.
    if (std::find(args.begin(), args.end(), "--version") != args.end()) {
        std::cout << "halfwayd " << server::daemon_version() << "\n";
        return server::exit_ok;
    }
    const auto options = make_options();
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    server::server_config config;
    config.workers = server::default_worker_count(cores);

    const auto find = [&](std::string_view name) -> const option* {
        for (const auto& item : options) {
            if (item.name == name) {
                return &item;
            }
        }
        return nullptr;
    };

    // The environment first, so that flags override it.
    for (const auto& item : options) {
        if (const char* value = std::getenv(env_name(item.name).c_str());
            value != nullptr && *value != '\0') {
            if (const auto error = item.apply(config, value); !error.empty()) {
                std::cerr << "halfwayd: " << env_name(item.name) << ": " << error << "\n";
                return server::exit_usage;
            }
        }
    }
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        if (arg == "--help" || arg == "-h") {
            print_usage(std::cout, options);
            return server::exit_ok;
        }
        if (arg == "--routes") {
            // The route table as JSON ({"pattern": ["METHOD", ...]}), for checks and docs.
            std::cout << server::describe_routes(config).dump(2) << "\n";
            return server::exit_ok;
        }
        if (arg.rfind("--", 0) != 0) {
            std::cerr << "halfwayd: unexpected argument '" << arg << "'\n";
            print_usage(std::cerr, options);
            return server::exit_usage;
        }
        const auto equals = arg.find('=');
        const std::string name =
            arg.substr(2, equals == std::string::npos ? std::string::npos : equals - 2);
        const option* item = find(name);
        if (item == nullptr) {
            std::cerr << "halfwayd: unknown option --" << name << "\n";
            print_usage(std::cerr, options);
            return server::exit_usage;
        }
        std::string value;
        if (equals != std::string::npos) {
            value = arg.substr(equals + 1);
        } else if (item->is_switch) {
            value = "true";
        } else if (i + 1 < args.size()) {
            value = args[++i];
        } else {
            std::cerr << "halfwayd: --" << name << " needs a value\n";
            return server::exit_usage;
        }
        if (const auto error = item->apply(config, value); !error.empty()) {
            std::cerr << "halfwayd: --" << name << ": " << error << "\n";
            return server::exit_usage;
        }
    }

    if (config.importer.empty()) {
        config.importer = server::default_importer_path();
    }

    // llvmpipe sizes its rasteriser thread pool from LP_NUM_THREADS when the first context is
    // made. Set here, before any thread exists (setenv is not thread-safe), so that workers x
    // rasteriser threads stays near the core count; a value from the user is kept.
    if (std::getenv("LP_NUM_THREADS") == nullptr) {
        const std::string threads =
            std::to_string(server::rasteriser_threads(cores, config.workers));
        ::setenv("LP_NUM_THREADS", threads.c_str(), 0);
    }

    try {
        return server::run_server(config, std::cout);
    } catch (const std::exception& error) {
        std::cerr << "halfwayd: " << error.what() << "\n";
        return server::exit_usage;
    }
}
