#pragma once

// Model bodies of POST /v1/meshes are read by Assimp in a process of their own, never in
// halfwayd (docs/import.md "As a mesh upload", docs/reliability.md): a malformed or
// malicious file can at most crash, exhaust or hang that process. The daemon is multi-threaded
// with GL contexts, so nothing of it is forked to run a reader; the importer is a separate
// program (halfway-import-worker) started with fork + exec, its address space and CPU time
// bounded with setrlimit in the child before exec (only async-signal-safe calls run between
// the two), its wall-clock time by the parent, which kills it with SIGKILL past the timeout, and
// its output by a byte cap. The model goes in on stdin and the mesh comes out on stdout, both
// through pipes served together by one poll loop, so neither side can block the other.
//
// run_model_import blocks its caller until the child is gone: run it on a thread of its own
// (app_state's importers), never on the I/O thread.

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace halfway::server {

struct model_import_bounds {
    // The importer program. It is run as PROGRAM --format EXT --max-face-vertices N with the
    // model on stdin; it writes one explicit mesh as JSON on stdout and exits 0, or writes a
    // reason on stderr and exits 1 (refused) or 3 (out of memory).
    std::string program;
    std::chrono::milliseconds timeout{10'000}; // wall clock; also RLIMIT_CPU, rounded up
    std::uint64_t memory_mib = 1024;           // RLIMIT_AS; 0: none
    std::uint64_t max_output_bytes = 256ull << 20;
    std::size_t max_face_vertices = 256;
};

struct model_import_outcome {
    enum class kind {
        imported,   // mesh_json holds the importer's answer (still to be parsed as a mesh)
        refused,    // the importer read the file and refused it: message is its reason
        bounded,    // the importer was stopped by a bound (time, memory, output) or crashed
        not_started // the program could not be run (a fault of the daemon's set-up)
    };
    kind result = kind::not_started;
    std::string mesh_json;
    std::string message; // for a person: what went wrong, with the bound that stopped it
};

// Whether memory_mib is applied: not under AddressSanitizer, whose shadow memory reserves
// terabytes of address space (the importer is built with the same sanitizer).
bool address_space_bound_applies();

model_import_outcome run_model_import(const model_import_bounds& bounds, std::string_view format,
                                      std::string_view model);

// The importer format ("obj", "glb", "gltf", "stl", "ply") of a model media type (its
// parameters ignored, case-insensitive), or nullopt for any other type.
std::optional<std::string_view> model_format_of_media_type(std::string_view content_type);

// Where halfwayd looks for halfway-import-worker when --importer is not given: next to its own
// executable (an installed layout: /usr/local/bin/halfwayd and /usr/local/bin/
// halfway-import-worker), else ../tools/ from it (the build tree: server/halfwayd and
// tools/halfway-import-worker). Empty when neither is an executable file.
std::string default_importer_path();

} // namespace halfway::server
