#!/usr/bin/env bash
# Stage asan: the unit tier and the daemon's integration test under AddressSanitizer +
# UndefinedBehaviorSanitizer.
source "$(dirname "$0")/lib.sh"

# One AddressSanitizer + UndefinedBehaviorSanitizer build serves the unit tier, the daemon
# and the fuzzers: tests/fuzz/fuzz.sh's clang-14 build (libFuzzer's coverage instrumentation
# costs the tests little). Only what runs under it, not the GL tiers and benchmarks.
log "unit tier under AddressSanitizer + UndefinedBehaviorSanitizer (clang-14, build-fuzz)"
tests/fuzz/fuzz.sh --build halfway_unit_tests halfwayd
export_sanitizer_options
# Each GoogleTest binary started once rather than once per test: under the sanitizers a
# process start costs a third of a second, and the tier's 650 of them took 165 s.
/usr/bin/python3 tests/run_tier_by_binary.py build-fuzz unit --parallel "$jobs"
# The daemon's sessions, timers, tickets and workers race by design: its black-box test
# against the sanitizer build is where a use-after-free or a leak there would show.
log "the daemon's integration test under the sanitizers"
ctest --test-dir build-fuzz --output-on-failure -R '^daemon$'
