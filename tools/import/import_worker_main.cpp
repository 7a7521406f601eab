// halfway-import-worker: the process halfwayd runs for each model body of POST /v1/meshes
// (server/src/meshes/model_import_process.cpp, docs/import.md "As a mesh upload"). It reads one
// model file from stdin, imports it with Assimp (model_import.hpp) and writes it to stdout as ONE
// explicit mesh in the scene's mesh syntax (merge_into_one_mesh). A program of its own rather
// than a mode of `halfway`: it links Assimp and JSON only (no EGL, no GL driver, no HTTP
// client), so that its address-space bound can be tight, it starts quickly, and a reader's bug
// exploited through a hostile file finds nothing else in the process.
//
//   halfway-import-worker --format obj|ply|stl|off|gltf|glb [--max-face-vertices N]
//                         [--max-objects N] < MODEL > MESH.json
//
// Exit status: 0 the mesh is on stdout; 1 the model is refused, the reason on stderr (one
// line); 2 usage; 3 out of memory (the parent's RLIMIT_AS). halfwayd sets the resource bounds
// before it runs this program; the program sets none of its own.

#include "model_import.hpp"

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <new>
#include <string>
#include <string_view>
#include <unistd.h>

namespace {

constexpr int exit_refused = 1;
constexpr int exit_usage = 2;
constexpr int exit_out_of_memory = 3;

bool read_count(std::string_view text, std::size_t& out) {
    std::size_t value = 0;
    const auto parsed = std::from_chars(text.data(), text.data() + text.size(), value);
    if (parsed.ec != std::errc() || parsed.ptr != text.data() + text.size() || value == 0) {
        return false;
    }
    out = value;
    return true;
}

// stdout's bytes, all of them or a failure (the parent closed its end: nothing to do).
bool write_all(std::string_view bytes) {
    while (!bytes.empty()) {
        const ssize_t n = ::write(STDOUT_FILENO, bytes.data(), bytes.size());
        if (n <= 0) {
            return false;
        }
        bytes.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
}

int run(int argc, char** argv) {
    std::string format;
    halfway::importer::import_options options;
    // Objects are merged into one mesh here, so the scene's max_objects does not apply; this
    // bounds the (node, mesh) pairs a hostile node graph can make the merge walk.
    options.max_objects = 1u << 16;
    for (int i = 1; i < argc; ++i) {
        const std::string_view arg = argv[i];
        const bool has_value = i + 1 < argc;
        if (arg == "--format" && has_value) {
            format = argv[++i];
        } else if (arg == "--max-face-vertices" && has_value) {
            if (!read_count(argv[++i], options.max_face_vertices)) {
                std::cerr << "--max-face-vertices needs a whole number >= 1\n";
                return exit_usage;
            }
        } else if (arg == "--max-objects" && has_value) {
            if (!read_count(argv[++i], options.max_objects)) {
                std::cerr << "--max-objects needs a whole number >= 1\n";
                return exit_usage;
            }
        } else {
            std::cerr << "usage: halfway-import-worker --format EXT [--max-face-vertices N] "
                         "[--max-objects N] < MODEL\n";
            return exit_usage;
        }
    }
    if (format.empty()) {
        std::cerr << "halfway-import-worker: --format is required\n";
        return exit_usage;
    }
    std::string model;
    char buffer[1 << 16];
    for (;;) {
        const ssize_t n = ::read(STDIN_FILENO, buffer, sizeof buffer);
        if (n == 0) {
            break;
        }
        if (n < 0) {
            std::cerr << "cannot read the model from stdin\n";
            return exit_usage;
        }
        model.append(buffer, static_cast<std::size_t>(n));
    }
    const auto imported = halfway::importer::import_model_memory(model, format, options);
    model.clear();
    model.shrink_to_fit();
    const auto merged = halfway::importer::merge_into_one_mesh(imported.scene);
    return write_all(merged.mesh.dump()) ? 0 : exit_refused;
}

} // namespace

int answer(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::bad_alloc&) {
        std::cerr << "ran out of memory\n";
        return exit_out_of_memory;
    } catch (const std::exception& error) {
        const std::string what = error.what();
        // Assimp turns a reader's std::bad_alloc into its error text.
        if (what.find("bad_alloc") != std::string::npos) {
            std::cerr << "ran out of memory\n";
            return exit_out_of_memory;
        }
        // Assimp names a model read from memory by a made-up file name.
        std::string said = what;
        for (const std::string_view made_up : {"$$$___magic___$$$.", "$$$___magic___$$$"}) {
            for (auto at = said.find(made_up); at != std::string::npos; at = said.find(made_up)) {
                said.replace(at, made_up.size(), "model.");
            }
        }
        std::cerr << said << "\n";
        return exit_refused;
    }
}

int main(int argc, char** argv) {
    const int status = answer(argc, argv);
    std::cerr.flush();
    // The process ends here with its status: freeing the scene's and the mesh's JSON node by
    // node (hundreds of MB for a large model) would only delay the daemon's answer, and under
    // LeakSanitizer a reader's leak (Assimp's STL reader has one, docs/reliability.md) would
    // turn a refusal into a failure; whatever was allocated dies with the process.
    ::_exit(status);
}
