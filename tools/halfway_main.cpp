// halfway: the command-line face of the library, for scripts and for people.
//
//   halfway validate [options] [FILE | - | --default]...
//     prints the canonical form of each valid scene (or its content hash with --hash, or one
//     JSON line per file with --jsonl), and the RFC 9457 problem document of an invalid one on
//     stderr.
//   halfway render [options] [FILE | - | --default]... -o OUT
//     renders scenes offline through the same EGL + GL pipeline as the daemon, or through a
//     running daemon with --server URL; several scenes go to the folder OUT.
//   halfway import [options] MODEL [-o scene.json]
//     reads a model file (OBJ, PLY, STL, OFF, glTF, GLB) in a resource-limited child process
//     and writes it as a scene (docs/import.md).
//   halfway --version
//
// Exit status: 0 success, 1 invalid scene (or a model that cannot be imported), 2 usage or I/O
// error (a daemon that cannot be reached included), 3 no GL context could be created, 4 the
// render or the encoding failed.
// With several scenes each is tried and the status is the largest of theirs.

#include <halfway/protocol/build_version.hpp>
#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/encoding/encode.hpp>
#include <halfway/renderer/gl/scene_renderer.hpp>
#include <halfway/renderer/prediction/auto_tessellation.hpp>
#include <halfway/server/http/http_client.hpp>
#include <halfway/server/ops/clock.hpp>

#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <isolated_import.hpp>
#include <iterator>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
using halfway::server::milliseconds_since;
using nlohmann::json;

constexpr int exit_invalid = 1;
constexpr int exit_usage = 2;
constexpr int exit_no_context = 3;
constexpr int exit_render_failed = 4;

void print_usage(std::ostream& out) {
    out << "usage: halfway validate [options] [FILE | - | --default]...\n"
           "       halfway render [options] [FILE | - | --default]... -o OUT\n"
           "       halfway import [options] MODEL [-o scene.json]\n"
           "       halfway --version\n"
           "\n"
           "validate checks scenes against the halfway scene format (docs/scene.md).\n"
           "  FILE          a scene file; '-' reads standard input (the default)\n"
           "  --default     the embedded default scene\n"
           "  --hash        print only the content hash of each valid scene\n"
           "  --jsonl       one JSON object per scene and line: file, valid, hash or problem\n"
           "  --quiet       print nothing for valid scenes\n"
           "\n"
           "render draws scenes with OpenGL through EGL (no window) and writes the images.\n"
           "  -o OUT        the output file; '-' writes to standard output; a folder (made if\n"
           "                absent, and required for several scenes) gets NAME.EXT for each\n"
           "                scene file NAME.json (default.EXT for --default, stdin.EXT for -)\n"
           "  --server URL  render through the halfwayd at URL (http://HOST:PORT) with\n"
           "                POST /v1/render instead of here; the daemon's limits apply\n"
           "  --server-timeout-ms N  the most one render through --server may take (60000)\n"
           "  --format F    png (default), exr (float colour, unclamped), tiff, jpeg or webp\n"
           "                (lossy, at the scene's output.quality); without it the extension\n"
           "                of OUT decides (.jpg is jpeg, .tif tiff)\n"
           "  --verbose     print the GL renderer and the stage timings on stderr\n"
           "  --egl-device D  auto (default: a GPU if there is one, else Mesa surfaceless),\n"
           "                surfaceless, an EGL device index, or a DRM node such as\n"
           "                /dev/dri/renderD128; the environment variable HALFWAY_EGL_DEVICE\n"
           "                sets the same\n"
           "\n"
           "import reads a model file (obj + mtl, ply, stl, off, gltf, glb) and writes a scene\n"
           "(docs/import.md); the scene is checked against the limits before it is written.\n"
           "  -o FILE       the scene file; '-' (the default) writes to standard output\n"
           "  --frame       add a camera and a light that frame the model\n"
           "  --scale-to-unit  centre the model on the origin, its largest extent 1\n"
           "  --max-memory-mb N  address space of the importer process (4096; 0: none)\n"
           "  --max-cpu-seconds N  CPU time of the importer process (60); it is also\n"
           "                stopped after 4 times this + 10 s of wall-clock time\n"
           "\n"
           "All three take --LIMIT=N to override a limit, e.g. --max-width=1024.\n"
           "Limits (defaults in parentheses):\n";
    const protocol::limits defaults;
    const json values = protocol::to_json(defaults);
    for (const auto& field : protocol::limit_fields()) {
        std::string flag(field.name);
        std::replace(flag.begin(), flag.end(), '_', '-');
        out << "  --" << flag << "  " << field.description << " ("
            << values.at(std::string(field.name)).dump() << ")\n";
    }
}

struct input {
    std::string name; // as printed: the path, "-" or "(default)"
    std::optional<std::string> text;
};

std::optional<std::string> read_all(std::istream& in) {
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) {
        return std::nullopt;
    }
    return buffer.str();
}

input load(const std::string& name) {
    if (name == "--default") {
        return {"(default)", std::string(protocol::default_scene_json())};
    }
    if (name == "-") {
        return {"-", read_all(std::cin)};
    }
    std::ifstream file(name, std::ios::binary);
    if (!file) {
        return {name, std::nullopt};
    }
    return {name, read_all(file)};
}

// "--max-width=1024" sets that limit; returns an error sentence, or "" on success.
std::string apply_limit_flag(const std::string& arg, protocol::limits& bounds) {
    const auto equals = arg.find('=');
    if (arg.rfind("--", 0) != 0 || equals == std::string::npos) {
        return "unknown option " + arg;
    }
    std::string name = arg.substr(2, equals - 2);
    std::replace(name.begin(), name.end(), '-', '_');
    return protocol::set_limit(bounds, name, std::string_view(arg).substr(equals + 1));
}

int validate(const std::vector<std::string>& args) {
    protocol::limits bounds;
    bool hash_only = false;
    bool jsonl = false;
    bool quiet = false;
    std::vector<std::string> names;
    for (const auto& arg : args) {
        if (arg == "--hash") {
            hash_only = true;
        } else if (arg == "--jsonl") {
            jsonl = true;
        } else if (arg == "--quiet") {
            quiet = true;
        } else if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return 0;
        } else if (arg == "--default" || arg == "-" || arg.rfind("--", 0) != 0) {
            names.push_back(arg);
        } else if (const std::string error = apply_limit_flag(arg, bounds); !error.empty()) {
            std::cerr << "halfway validate: " << error << "\n";
            print_usage(std::cerr);
            return exit_usage;
        }
    }
    if (names.empty()) {
        names.push_back("-");
    }
    int status = 0;
    for (const auto& name : names) {
        const input scene_input = load(name);
        if (!scene_input.text) {
            std::cerr << "halfway validate: cannot read " << name << "\n";
            return exit_usage;
        }
        const auto result = protocol::parse_scene(*scene_input.text, bounds);
        const bool valid = result.value.has_value();
        if (!valid) {
            status = exit_invalid;
        }
        if (jsonl) {
            json line{{"file", scene_input.name}, {"valid", valid}};
            if (valid) {
                line["hash"] = protocol::content_hash(*result.value);
            } else {
                line["problem"] = protocol::problem_document(result.faults);
            }
            std::cout << line.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
        } else if (!valid) {
            std::cerr << protocol::problem_document(result.faults)
                             .dump(2, ' ', false, json::error_handler_t::replace)
                      << "\n";
        } else if (hash_only) {
            std::cout << protocol::content_hash(*result.value) << "\n";
        } else if (!quiet) {
            std::cout << protocol::canonical_json(*result.value).dump(2) << "\n";
        }
    }
    return status;
}

std::optional<renderer::image_format> format_of_path(const std::string& path) {
    const auto dot = path.rfind('.');
    if (dot == std::string::npos) {
        return std::nullopt;
    }
    std::string extension = path.substr(dot + 1);
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return renderer::format_from_name(extension == "tif"   ? "tiff"
                                      : extension == "jpg" ? "jpeg"
                                                           : extension);
}

// One scene to render and where its image goes.
struct render_item {
    std::string source;      // a path, "-" or "--default"
    std::string output_path; // a path or "-"
};

// The file name a scene's image gets in an output folder: its file's stem, or default / stdin.
std::string output_name(const std::string& source, renderer::image_format format) {
    std::string stem = source == "--default" ? "default"
                       : source == "-"       ? "stdin"
                                             : std::filesystem::path(source).stem().string();
    return stem + "." + std::string(renderer::format_name(format));
}

// Where each scene's image goes: -o itself for one scene (unless it is a folder), else a file
// in the folder -o names. "" on success, else the usage error.
std::string plan_outputs(const std::vector<std::string>& sources, const std::string& output,
                         renderer::image_format format, std::vector<render_item>& items) {
    namespace fs = std::filesystem;
    std::error_code ignored;
    const bool into_folder = sources.size() > 1 || fs::is_directory(output, ignored);
    if (!into_folder) {
        items.push_back({sources.front(), output});
        return {};
    }
    if (output == "-") {
        return "several scenes need -o DIR, not standard output";
    }
    if (std::count(sources.begin(), sources.end(), "-") > 1) {
        return "standard input ('-') can be read once";
    }
    std::error_code made;
    fs::create_directories(output, made);
    if (made || !fs::is_directory(output, ignored)) {
        return "cannot make the folder " + output;
    }
    std::set<std::string> names;
    for (const auto& source : sources) {
        const auto name = output_name(source, format);
        if (!names.insert(name).second) {
            return "two scenes would both write " + name + " in " + output +
                   " (render them into different folders)";
        }
        items.push_back({source, (fs::path(output) / name).string()});
    }
    return {};
}

bool write_output(const std::string& path, std::string_view bytes) {
    if (path == "-") {
        std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        std::cout.flush();
        return static_cast<bool>(std::cout);
    }
    std::ofstream file(path, std::ios::binary);
    file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return static_cast<bool>(file);
}

// Renders here, one GL context for every scene (made at the first valid one).
class local_renderer {
public:
    local_renderer(const protocol::limits& bounds, renderer::context_options context, bool verbose)
        : bounds_(bounds), context_(std::move(context)), verbose_(verbose) {}

    int render(const render_item& item, const std::string& text, renderer::image_format format) {
        const auto parsed = protocol::parse_scene(text, bounds_);
        if (!parsed.value) {
            std::cerr << protocol::problem_document(parsed.faults)
                             .dump(2, ' ', false, json::error_handler_t::replace)
                      << "\n";
            return exit_invalid;
        }
        if (!scene_renderer_) {
            try {
                scene_renderer_.emplace(renderer::gl_context::create(context_));
            } catch (const renderer::context_error& error) {
                std::cerr << "halfway render: no OpenGL 4.5 context: " << error.what() << "\n";
                return exit_no_context;
            }
        }
        protocol::scene scene = *parsed.value;
        // "auto" slices and stacks: chosen for this scene, and said on stderr.
        if (const auto choices = renderer::resolve_auto_tessellation(scene); !choices.empty()) {
            std::cerr << "halfway render: auto tessellation: " << renderer::describe(choices)
                      << "\n";
        }
        const auto rendered = scene_renderer_->render(
            scene, {.float_samples = renderer::wants_float_samples(format)});
        if (!rendered.picture) {
            std::cerr << "halfway render: render failed: " << rendered.error << "\n";
            return exit_render_failed;
        }
        const auto encode_start = std::chrono::steady_clock::now();
        const auto encoded = renderer::encode(*rendered.picture, format, parsed.value->output,
                                              parsed.value->image.background);
        const double encode_ms = milliseconds_since(encode_start);
        if (!encoded.error.empty()) {
            std::cerr << "halfway render: " << encoded.error << "\n";
            return exit_render_failed;
        }
        if (!write_output(item.output_path,
                          std::string_view(reinterpret_cast<const char*>(encoded.bytes.data()),
                                           encoded.bytes.size()))) {
            std::cerr << "halfway render: cannot write " << item.output_path << "\n";
            return exit_usage;
        }
        if (verbose_) {
            const auto& info = scene_renderer_->info();
            std::cerr << "halfway render: " << item.output_path << ": " << rendered.picture->width
                      << "x" << rendered.picture->height << " " << renderer::format_name(format)
                      << ", " << encoded.bytes.size() << " bytes; render "
                      << rendered.timings.render_ms << " ms, read-back "
                      << rendered.timings.readback_ms << " ms, encode " << encode_ms << " ms; "
                      << info.gl_renderer << " (" << info.device << ")\n";
        }
        return 0;
    }

private:
    protocol::limits bounds_;
    renderer::context_options context_;
    bool verbose_;
    std::optional<renderer::scene_renderer> scene_renderer_;
};

// `path` below the URL's path: http://host:8080 and http://host:8080/ name the daemon's root,
// http://proxy/halfway/ a daemon behind a path prefix.
std::string under_prefix(std::string prefix, std::string_view path) {
    while (!prefix.empty() && prefix.back() == '/') {
        prefix.pop_back();
    }
    return prefix + std::string(path);
}

// Renders through a running daemon: POST /v1/render with the scene as it was read (the daemon
// parses and validates it, under its own limits) and Accept of the chosen format.
int render_on_server(const halfway::server::http_url& server, std::chrono::milliseconds timeout,
                     const render_item& item, const std::string& text,
                     renderer::image_format format, bool verbose) {
    const halfway::server::http_request_spec request{
        .method = "POST",
        .target = under_prefix(server.target, "/v1/render"),
        .headers = {{"Content-Type", "application/json"},
                    {"Accept", std::string(renderer::media_type(format))},
                    {"User-Agent", "halfway/" + std::string(protocol::build_version())}},
        .body = text};
    // The daemon's limits bound the image it answers with; the tool adds none of its own.
    const auto reply = halfway::server::call_http(server, request, timeout,
                                                  std::numeric_limits<std::uint64_t>::max());
    if (!reply.answered) {
        std::cerr << "halfway render: " << server.host << ":" << server.port << ": "
                  << reply.failure << "\n";
        return exit_usage;
    }
    if (reply.status != 200) {
        // A problem document: printed as the offline path prints one.
        const auto problem = json::parse(reply.body, nullptr, false);
        std::cerr << (problem.is_discarded()
                          ? "HTTP " + std::to_string(reply.status) + " " + reply.reason
                          : problem.dump(2, ' ', false, json::error_handler_t::replace))
                  << "\n";
        // The scene's fault (400, 413, 422) is an invalid scene, as offline; anything else
        // (503 queue_full, 504, 500) is the render's.
        const bool scene_fault = reply.status == 400 || reply.status == 413 || reply.status == 422;
        return scene_fault ? exit_invalid : exit_render_failed;
    }
    if (!write_output(item.output_path, reply.body)) {
        std::cerr << "halfway render: cannot write " << item.output_path << "\n";
        return exit_usage;
    }
    if (verbose) {
        std::cerr << "halfway render: " << item.output_path << ": " << reply.body.size()
                  << " bytes from " << server.host << ":" << server.port
                  << "; Server-Timing: " << reply.header("Server-Timing")
                  << "; Halfway-Cache: " << reply.header("Halfway-Cache") << "\n";
    }
    return 0;
}

// What `halfway render` was asked to do.
struct render_request {
    protocol::limits bounds;
    bool limits_set = false;
    std::vector<std::string> sources;
    std::optional<std::string> output_path;
    std::optional<renderer::image_format> format;
    std::optional<halfway::server::http_url> server;
    std::chrono::milliseconds server_timeout{60000};
    bool verbose = false;
    bool device_set = false;
    renderer::context_options context = renderer::context_options_from_environment();
};

// `halfway render`'s arguments into `request`; an exit status when they end the command
// (--help, or a usage error already reported), nullopt when it goes on.
std::optional<int> read_render_arguments(const std::vector<std::string>& args,
                                         render_request& request) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        const bool has_value = i + 1 < args.size();
        if ((arg == "-o" || arg == "--output") && has_value) {
            request.output_path = args[++i];
        } else if (arg == "--format" && has_value) {
            request.format = renderer::format_from_name(args[++i]);
            if (!request.format) {
                std::cerr << "halfway render: unknown format '" << args[i]
                          << "' (png, exr, tiff, jpeg or webp)\n";
                return exit_usage;
            }
        } else if (arg == "--egl-device" && has_value) {
            request.context.device = args[++i];
            request.device_set = true;
        } else if (arg == "--server" && has_value) {
            std::string error;
            request.server = halfway::server::parse_http_url(args[++i], error);
            if (!request.server) {
                std::cerr << "halfway render: --server " << args[i] << ": " << error << "\n";
                return exit_usage;
            }
        } else if (arg == "--server-timeout-ms" && has_value) {
            const std::string& value = args[++i];
            std::uint64_t ms = 0;
            const auto [end, error] =
                std::from_chars(value.data(), value.data() + value.size(), ms);
            if (value.empty() || error != std::errc{} || end != value.data() + value.size() ||
                ms == 0) {
                std::cerr << "halfway render: --server-timeout-ms: '" << value
                          << "' is not a number >= 1\n";
                return exit_usage;
            }
            request.server_timeout = std::chrono::milliseconds(ms);
        } else if (arg == "--verbose" || arg == "-v") {
            request.verbose = true;
        } else if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return 0;
        } else if (arg == "--default" || arg == "-" || arg.rfind("--", 0) != 0) {
            request.sources.push_back(arg);
        } else if (const std::string error = apply_limit_flag(arg, request.bounds);
                   !error.empty()) {
            std::cerr << "halfway render: " << error << "\n";
            print_usage(std::cerr);
            return exit_usage;
        } else {
            request.limits_set = true;
        }
    }
    if (!request.output_path) {
        std::cerr << "halfway render: -o OUT is required ('-' for standard output)\n";
        return exit_usage;
    }
    if (request.server && (request.limits_set || request.device_set)) {
        std::cerr << "halfway render: with --server the daemon's limits and GPU apply: "
                     "--LIMIT=N and --egl-device are for rendering here\n";
        return exit_usage;
    }
    return std::nullopt;
}

int render(const std::vector<std::string>& args) {
    render_request request;
    if (const auto ended = read_render_arguments(args, request)) {
        return *ended;
    }
    if (request.sources.empty()) {
        request.sources.emplace_back("-");
    }
    const renderer::image_format format = request.format.value_or(
        format_of_path(*request.output_path).value_or(renderer::image_format::png));
    std::vector<render_item> items;
    if (const auto error = plan_outputs(request.sources, *request.output_path, format, items);
        !error.empty()) {
        std::cerr << "halfway render: " << error << "\n";
        return exit_usage;
    }
    local_renderer here(request.bounds, request.context, request.verbose);
    int status = 0;
    for (const auto& item : items) {
        const input scene_input = load(item.source);
        int outcome = 0;
        if (!scene_input.text) {
            std::cerr << "halfway render: cannot read " << scene_input.name << "\n";
            outcome = exit_usage;
        } else {
            if (items.size() > 1) {
                std::cerr << "halfway render: " << scene_input.name << " -> " << item.output_path
                          << "\n";
            }
            outcome = request.server
                          ? render_on_server(*request.server, request.server_timeout, item,
                                             *scene_input.text, format, request.verbose)
                          : here.render(item, *scene_input.text, format);
        }
        status = std::max(status, outcome);
        // Without a GL context nothing else can render here either.
        if (outcome == exit_no_context) {
            break;
        }
    }
    return status;
}

// "--name=N" or "--name N" as a whole number >= minimum; nullopt (and the message) otherwise.
std::optional<std::uint64_t> count_option(const std::vector<std::string>& args, std::size_t& i,
                                          const std::string& name, std::uint64_t minimum) {
    std::string text;
    if (args[i] == name && i + 1 < args.size()) {
        text = args[++i];
    } else {
        text = args[i].substr(name.size() + 1);
    }
    std::uint64_t value = 0;
    const auto parsed = std::from_chars(text.data(), text.data() + text.size(), value);
    if (parsed.ec != std::errc() || parsed.ptr != text.data() + text.size() || value < minimum) {
        std::cerr << "halfway import: " << name << " needs a whole number >= " << minimum
                  << ", got '" << text << "'\n";
        return std::nullopt;
    }
    return value;
}

// What `halfway import` was asked to do.
struct import_request {
    protocol::limits bounds;
    halfway::importer::import_options options;
    halfway::importer::isolation_bounds isolation;
    std::string output = "-";
    std::vector<std::string> models;
};

// `halfway import`'s arguments into `request`; an exit status when they end the command
// (--help, or a usage error already reported), nullopt when it goes on.
std::optional<int> read_import_arguments(const std::vector<std::string>& args,
                                         import_request& request) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        auto is_option = [&](const std::string& name) {
            return arg == name || arg.rfind(name + "=", 0) == 0;
        };
        if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return 0;
        } else if (arg == "-o" && i + 1 < args.size()) {
            request.output = args[++i];
        } else if (arg == "--frame") {
            request.options.frame = true;
        } else if (arg == "--scale-to-unit") {
            request.options.scale_to_unit = true;
        } else if (is_option("--max-memory-mb")) {
            const auto value = count_option(args, i, "--max-memory-mb", 0);
            if (!value) {
                return exit_usage;
            }
            request.isolation.max_memory_mib = *value;
        } else if (is_option("--max-cpu-seconds")) {
            const auto value = count_option(args, i, "--max-cpu-seconds", 1);
            if (!value) {
                return exit_usage;
            }
            request.isolation.max_cpu_seconds = *value;
        } else if (arg == "-" || arg.rfind("-", 0) != 0) {
            request.models.push_back(arg);
        } else if (const std::string error = apply_limit_flag(arg, request.bounds);
                   !error.empty()) {
            std::cerr << "halfway import: " << error << "\n";
            print_usage(std::cerr);
            return exit_usage;
        }
    }
    if (request.models.size() != 1 || request.models[0] == "-") {
        std::cerr << "halfway import: give exactly one model file (its extension names the "
                     "format)\n";
        return exit_usage;
    }
    return std::nullopt;
}

// The scene text to `output` ("-": standard output), with a final newline.
bool write_scene_text(const std::string& output, const std::string& text) {
    if (output == "-") {
        std::cout << text << "\n";
        return true;
    }
    std::ofstream file(output, std::ios::binary | std::ios::trunc);
    file << text << "\n";
    return static_cast<bool>(file.flush());
}

int import_model(const std::vector<std::string>& args) {
    import_request request;
    if (const auto ended = read_import_arguments(args, request)) {
        return *ended;
    }
    const std::string& model = request.models[0];
    if (!std::ifstream(model, std::ios::binary)) {
        std::cerr << "halfway import: cannot read " << model << "\n";
        return exit_usage;
    }
    request.options.max_face_vertices = request.bounds.max_face_vertices;
    request.options.max_objects = request.bounds.max_objects;
    const auto imported =
        halfway::importer::import_isolated(model, request.options, request.isolation);
    if (!imported.ok) {
        std::cerr << "halfway import: " << model << ": " << imported.error << "\n";
        return exit_invalid;
    }
    // The scene is the project's own parser's to judge, under the limits it will be used with.
    const auto parsed = protocol::parse_scene(imported.scene_text, request.bounds);
    if (!parsed.value) {
        std::cerr << "halfway import: " << model
                  << ": the scene it makes is not valid under these limits (--LIMIT=N raises "
                     "one):\n"
                  << protocol::problem_document(parsed.faults)
                         .dump(2, ' ', false, json::error_handler_t::replace)
                  << "\n";
        return exit_invalid;
    }
    if (!write_scene_text(request.output, imported.scene_text)) {
        std::cerr << "halfway import: cannot write " << request.output << "\n";
        return exit_usage;
    }
    std::cerr << "halfway import: " << model << ": " << imported.summary.objects << " objects, "
              << imported.summary.triangles << " triangles, " << imported.summary.materials
              << " materials\n";
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty() || args[0] == "--help" || args[0] == "-h") {
        print_usage(args.empty() ? std::cerr : std::cout);
        return args.empty() ? exit_usage : 0;
    }
    if (args[0] == "--version") {
        // The string halfwayd --version and GET /v1/info report (cmake/halfway_version.cmake).
        std::cout << "halfway " << protocol::build_version() << "\n";
        return 0;
    }
    const std::string command = args[0];
    args.erase(args.begin());
    if (command == "validate") {
        try {
            return validate(args);
        } catch (const std::exception& error) {
            std::cerr << "halfway validate: " << error.what() << "\n";
            return exit_usage;
        }
    }
    if (command == "render") {
        try {
            return render(args);
        } catch (const std::exception& error) {
            std::cerr << "halfway render: " << error.what() << "\n";
            return exit_render_failed;
        }
    }
    if (command == "import") {
        try {
            return import_model(args);
        } catch (const std::exception& error) {
            std::cerr << "halfway import: " << error.what() << "\n";
            return exit_invalid;
        }
    }
    std::cerr << "halfway: unknown command '" << command << "'\n";
    print_usage(std::cerr);
    return exit_usage;
}
