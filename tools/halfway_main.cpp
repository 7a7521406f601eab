// halfway: the command-line face of the library, for scripts and for people.
//
//   halfway validate [options] [FILE | - | --default]...
//
// prints the canonical form of each valid scene (or its content hash with --hash, or one JSON
// line per file with --jsonl), and the RFC 9457 problem document of an invalid one on stderr.
// Exit status: 0 all valid, 1 some scene invalid, 2 usage or I/O error.

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>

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
using nlohmann::json;

constexpr int exit_invalid = 1;
constexpr int exit_usage = 2;

void print_usage(std::ostream& out) {
    out << "usage: halfway validate [options] [FILE | - | --default]...\n"
           "\n"
           "Checks scenes against the halfway scene format (docs/scene.md).\n"
           "  FILE          a scene file; '-' reads standard input (the default)\n"
           "  --default     the embedded default scene\n"
           "  --hash        print only the content hash of each valid scene\n"
           "  --jsonl       one JSON object per scene and line: file, valid, hash or problem\n"
           "  --quiet       print nothing for valid scenes\n"
           "  --LIMIT=N     override a limit, e.g. --max-width=1024 (see below)\n"
           "\n"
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
        } else {
            const auto equals = arg.find('=');
            std::string name = arg.substr(2, equals == std::string::npos ? equals : equals - 2);
            std::replace(name.begin(), name.end(), '-', '_');
            const std::string error =
                equals == std::string::npos
                    ? "unknown option " + arg
                    : protocol::set_limit(bounds, name, std::string_view(arg).substr(equals + 1));
            if (!error.empty()) {
                std::cerr << "halfway validate: " << error << "\n";
                print_usage(std::cerr);
                return exit_usage;
            }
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
    std::cerr << "halfway: unknown command '" << command << "'\n";
    print_usage(std::cerr);
    return exit_usage;
}
