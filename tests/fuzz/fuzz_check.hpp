#pragma once

// What the fuzz targets share: a check that says which property failed before it aborts (so a
// crash file from libFuzzer, or a failing replay test, names the broken invariant), and the
// comparison of two parse results that the mesh cache promises are the same.

#include <halfway/protocol/canonical.hpp>
#include <halfway/protocol/parse.hpp>

#include <cstdio>
#include <cstdlib>

namespace halfway::fuzz {

[[noreturn]] inline void fail(const char* what) {
    std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
    std::fflush(stderr);
    std::abort();
}

inline void require(bool holds, const char* what) {
    if (!holds) {
        fail(what);
    }
}

// Equal faults (code, pointer and detail, in order), or scenes with the same canonical text and
// the same content hash. The hash is worth checking on its own: a cached mesh brings its digest
// with it, where a plain parse computes it afresh.
inline void require_same_result(const protocol::parse_result& expected,
                                const protocol::parse_result& actual, const char* what) {
    require(expected.faults == actual.faults, what);
    require(expected.value.has_value() == actual.value.has_value(), what);
    if (expected.value) {
        require(protocol::canonical_text(*expected.value) ==
                    protocol::canonical_text(*actual.value),
                what);
        require(protocol::content_hash(*expected.value) == protocol::content_hash(*actual.value),
                what);
    }
}

} // namespace halfway::fuzz
