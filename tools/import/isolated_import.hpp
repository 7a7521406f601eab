#pragma once

// import_model_file run in a forked child under resource limits, so that a malformed or
// malicious model file can at most take that child down: a crash, a runaway allocation or an
// endless loop in a reader becomes an error message in the parent (docs/import.md, "Bounds").

#include "model_import.hpp"

#include <chrono>
#include <cstdint>
#include <string>

namespace halfway::importer {

struct isolation_bounds {
    // RLIMIT_AS of the child, in MiB; 0 for none. Not applied under AddressSanitizer, whose
    // shadow memory reserves terabytes of address space.
    std::uint64_t max_memory_mib = 4096;
    // RLIMIT_CPU of the child (SIGXCPU, SIGKILL one second later); the parent also kills the
    // child after wall_limit() (a reader blocked rather than busy). >= 1.
    std::uint64_t max_cpu_seconds = 60;
};

struct isolated_result {
    bool ok = false;
    std::string scene_text; // the scene as compact JSON, when ok
    import_summary summary; // when ok
    std::string error;      // why not, for a person, when !ok
};

// 4 x max_cpu_seconds + 10 s: a backstop, loose enough that a loaded machine's share of CPU
// does not turn a CPU-bounded import into a wall-clock failure.
std::chrono::seconds wall_limit(const isolation_bounds& bounds);

isolated_result import_isolated(const std::string& path, const import_options& options,
                                const isolation_bounds& bounds);

} // namespace halfway::importer
