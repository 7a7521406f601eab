// halfwayd: the render daemon. Its flags and environment variables are the rows of the settings
// table (app/settings.hpp), which --help prints and docs/daemon.md lists.

#include <halfway/server/app/settings.hpp>
#include <halfway/server/daemon/probe.hpp>
#include <halfway/server/daemon/server.hpp>
#include <halfway/server/endpoints/halfway_routes.hpp>
#include <halfway/server/meshes/model_import_process.hpp>
#include <halfway/server/ops/build_info.hpp>

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace server = halfway::server;

void print_usage(std::ostream& out) {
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
    server::print_settings(out);
}

// Applies each --FLAG=VALUE or --FLAG VALUE of `args` to `config`, in order (of one flag given
// twice the last wins; a repeatable one adds). Returns the exit status when halfwayd ends here
// (--help, --routes, a usage error), nullopt to go on.
std::optional<int> apply_flags(const std::vector<std::string>& args,
                               server::server_config& config) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return server::exit_ok;
        }
        if (arg == "--routes") {
            // The route table as JSON ({"pattern": ["METHOD", ...]}), for checks and docs.
            std::cout << server::describe_routes(config).dump(2) << "\n";
            return server::exit_ok;
        }
        if (arg.rfind("--", 0) != 0) {
            std::cerr << "halfwayd: unexpected argument '" << arg << "'\n";
            print_usage(std::cerr);
            return server::exit_usage;
        }
        const auto equals = arg.find('=');
        const std::string name =
            arg.substr(2, equals == std::string::npos ? std::string::npos : equals - 2);
        const server::setting* row = server::find_setting(name);
        if (row == nullptr) {
            std::cerr << "halfwayd: unknown option --" << name << "\n";
            print_usage(std::cerr);
            return server::exit_usage;
        }
        std::string value;
        if (equals != std::string::npos) {
            value = arg.substr(equals + 1);
        } else if (server::is_switch(*row)) {
            value = "true";
        } else if (i + 1 < args.size()) {
            value = args[++i];
        } else {
            std::cerr << "halfwayd: --" << name << " needs a value\n";
            return server::exit_usage;
        }
        if (const auto error = server::apply_setting(*row, value, config); !error.empty()) {
            std::cerr << "halfwayd: --" << name << ": " << error << "\n";
            return server::exit_usage;
        }
    }
    return std::nullopt;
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
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    server::server_config config;
    config.workers = server::default_worker_count(cores);

    // The environment first, so that flags override it.
    if (const auto error = server::apply_environment(config); !error.empty()) {
        std::cerr << "halfwayd: " << error << "\n";
        return server::exit_usage;
    }
    if (const auto status = apply_flags(args, config)) {
        return *status;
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
