// halfway: the command-line face of the library, for scripts and for people.
//
//   halfway validate [options] [FILE | - | --default]...
//     prints the canonical form of each valid scene (or its content hash with --hash, or one
//     JSON line per file with --jsonl), and the RFC 9457 problem document of an invalid one on
//     stderr.
//   halfway render [options] [FILE | - | --default] -o OUT
//     renders one scene offline through the same EGL + GL pipeline as the daemon.
//   halfway import [options] MODEL [-o scene.json]
//     reads a model file (OBJ, PLY, STL, OFF, glTF, GLB) in a resource-limited child process
//     and writes it as a scene (docs/import.md).
//
// Exit status: 0 success, 1 invalid scene (or a model that cannot be imported), 2 usage or I/O
// error, 3 no GL context could be created, 4 the render or the encoding failed.

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>
#include <halfway/renderer/auto_tessellation.hpp>
#include <halfway/renderer/encode.hpp>
#include <halfway/renderer/scene_renderer.hpp>

#include <isolated_import.hpp>

#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace protocol = halfway::protocol;
namespace renderer = halfway::renderer;
using nlohmann::json;

constexpr int exit_invalid = 1;
constexpr int exit_usage = 2;
constexpr int exit_no_context = 3;
constexpr int exit_render_failed = 4;

void print_usage(std::ostream& out) {
    out << "usage: halfway validate [options] [FILE | - | --default]...\n"
           "       halfway render [options] [FILE | - | --default] -o OUT\n"
           "       halfway import [options] MODEL [-o scene.json]\n"
           "\n"
           "validate checks scenes against the halfway scene format (docs/scene.md).\n"
           "  FILE          a scene file; '-' reads standard input (the default)\n"
           "  --default     the embedded default scene\n"
           "  --hash        print only the content hash of each valid scene\n"
           "  --jsonl       one JSON object per scene and line: file, valid, hash or problem\n"
           "  --quiet       print nothing for valid scenes\n"
           "\n"
           "render draws one scene with OpenGL through EGL (no window) and writes the image.\n"
           "  -o OUT        the output file; '-' writes to standard output\n"
           "  --format F    png (default), exr (float colour, unclamped) or tiff; without it\n"
           "                the extension of OUT decides\n"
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

double milliseconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
        .count();
}

std::optional<renderer::image_format> format_of_path(const std::string& path) {
    const auto dot = path.rfind('.');
    if (dot == std::string::npos) {
        return std::nullopt;
    }
    std::string extension = path.substr(dot + 1);
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return renderer::format_from_name(extension == "tif" ? "tiff" : extension);
}

int render(const std::vector<std::string>& args) {
    protocol::limits bounds;
    std::optional<std::string> source;
    std::optional<std::string> output_path;
    std::optional<renderer::image_format> format;
    bool verbose = false;
    renderer::context_options context = renderer::context_options_from_environment();
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        const bool has_value = i + 1 < args.size();
        if ((arg == "-o" || arg == "--output") && has_value) {
            output_path = args[++i];
        } else if (arg == "--format" && has_value) {
            format = renderer::format_from_name(args[++i]);
            if (!format) {
                std::cerr << "halfway render: unknown format '" << args[i]
                          << "' (png, exr or tiff)\n";
                return exit_usage;
            }
        } else if (arg == "--egl-device" && has_value) {
            context.device = args[++i];
        } else if (arg == "--verbose" || arg == "-v") {
            verbose = true;
        } else if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return 0;
        } else if ((arg == "--default" || arg == "-" || arg.rfind("--", 0) != 0) && !source) {
            source = arg;
        } else if (const std::string error = apply_limit_flag(arg, bounds); !error.empty()) {
            std::cerr << "halfway render: " << error << "\n";
            print_usage(std::cerr);
            return exit_usage;
        }
    }
    if (!output_path) {
        std::cerr << "halfway render: -o OUT is required ('-' for standard output)\n";
        return exit_usage;
    }
    if (!format) {
        format = format_of_path(*output_path).value_or(renderer::image_format::png);
    }
    const input scene_input = load(source.value_or("-"));
    if (!scene_input.text) {
        std::cerr << "halfway render: cannot read " << scene_input.name << "\n";
        return exit_usage;
    }
    const auto parsed = protocol::parse_scene(*scene_input.text, bounds);
    if (!parsed.value) {
        std::cerr << protocol::problem_document(parsed.faults)
                         .dump(2, ' ', false, json::error_handler_t::replace)
                  << "\n";
        return exit_invalid;
    }
    std::optional<renderer::scene_renderer> scene_renderer;
    try {
        scene_renderer.emplace(renderer::gl_context::create(context));
    } catch (const renderer::context_error& error) {
        std::cerr << "halfway render: no OpenGL 4.5 context: " << error.what() << "\n";
        return exit_no_context;
    }
    protocol::scene scene = *parsed.value;
    // "auto" slices and stacks: chosen for this scene, and said on stderr.
    if (const auto choices = renderer::resolve_auto_tessellation(scene); !choices.empty()) {
        std::cerr << "halfway render: auto tessellation: " << renderer::describe(choices) << "\n";
    }
    const auto rendered =
        scene_renderer->render(scene, {.float_samples = renderer::wants_float_samples(*format)});
    if (!rendered.picture) {
        std::cerr << "halfway render: render failed: " << rendered.error << "\n";
        return exit_render_failed;
    }
    const auto encode_start = std::chrono::steady_clock::now();
    const auto encoded =
        renderer::encode(*rendered.picture, *format, parsed.value->output.compression);
    const double encode_ms = milliseconds_since(encode_start);
    if (!encoded.error.empty()) {
        std::cerr << "halfway render: " << encoded.error << "\n";
        return exit_render_failed;
    }
    if (*output_path == "-") {
        std::cout.write(reinterpret_cast<const char*>(encoded.bytes.data()),
                        static_cast<std::streamsize>(encoded.bytes.size()));
        std::cout.flush();
    } else {
        std::ofstream file(*output_path, std::ios::binary);
        file.write(reinterpret_cast<const char*>(encoded.bytes.data()),
                   static_cast<std::streamsize>(encoded.bytes.size()));
        if (!file) {
            std::cerr << "halfway render: cannot write " << *output_path << "\n";
            return exit_usage;
        }
    }
    if (verbose) {
        const auto& info = scene_renderer->info();
        std::cerr << "halfway render: " << rendered.picture->width << "x"
                  << rendered.picture->height << " " << renderer::format_name(*format) << ", "
                  << encoded.bytes.size() << " bytes; render " << rendered.timings.render_ms
                  << " ms, read-back " << rendered.timings.readback_ms << " ms, encode "
                  << encode_ms << " ms; " << info.gl_renderer << " (" << info.device << ")\n";
    }
    return 0;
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

int import_model(const std::vector<std::string>& args) {
    protocol::limits bounds;
    halfway::importer::import_options options;
    halfway::importer::isolation_bounds isolation;
    std::string output = "-";
    std::vector<std::string> models;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& arg = args[i];
        auto is_option = [&](const std::string& name) {
            return arg == name || arg.rfind(name + "=", 0) == 0;
        };
        if (arg == "--help" || arg == "-h") {
            print_usage(std::cout);
            return 0;
        } else if (arg == "-o" && i + 1 < args.size()) {
            output = args[++i];
        } else if (arg == "--frame") {
            options.frame = true;
        } else if (arg == "--scale-to-unit") {
            options.scale_to_unit = true;
        } else if (is_option("--max-memory-mb")) {
            const auto value = count_option(args, i, "--max-memory-mb", 0);
            if (!value) {
                return exit_usage;
            }
            isolation.max_memory_mib = *value;
        } else if (is_option("--max-cpu-seconds")) {
            const auto value = count_option(args, i, "--max-cpu-seconds", 1);
            if (!value) {
                return exit_usage;
            }
            isolation.max_cpu_seconds = *value;
        } else if (arg == "-" || arg.rfind("-", 0) != 0) {
            models.push_back(arg);
        } else if (const std::string error = apply_limit_flag(arg, bounds); !error.empty()) {
            std::cerr << "halfway import: " << error << "\n";
            print_usage(std::cerr);
            return exit_usage;
        }
    }
    if (models.size() != 1 || models[0] == "-") {
        std::cerr << "halfway import: give exactly one model file (its extension names the "
                     "format)\n";
        return exit_usage;
    }
    const std::string& model = models[0];
    if (!std::ifstream(model, std::ios::binary)) {
        std::cerr << "halfway import: cannot read " << model << "\n";
        return exit_usage;
    }
    options.max_face_vertices = bounds.max_face_vertices;
    options.max_objects = bounds.max_objects;
    const auto imported = halfway::importer::import_isolated(model, options, isolation);
    if (!imported.ok) {
        std::cerr << "halfway import: " << model << ": " << imported.error << "\n";
        return exit_invalid;
    }
    // The scene is the project's own parser's to judge, under the limits it will be used with.
    const auto parsed = protocol::parse_scene(imported.scene_text, bounds);
    if (!parsed.value) {
        std::cerr << "halfway import: " << model
                  << ": the scene it makes is not valid under these limits (--LIMIT=N raises "
                     "one):\n"
                  << protocol::problem_document(parsed.faults)
                         .dump(2, ' ', false, json::error_handler_t::replace)
                  << "\n";
        return exit_invalid;
    }
    if (output == "-") {
        std::cout << imported.scene_text << "\n";
    } else {
        std::ofstream file(output, std::ios::binary | std::ios::trunc);
        file << imported.scene_text << "\n";
        if (!file.flush()) {
            std::cerr << "halfway import: cannot write " << output << "\n";
            return exit_usage;
        }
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
