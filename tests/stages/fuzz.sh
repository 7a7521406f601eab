#!/usr/bin/env bash
# Stage fuzz: libFuzzer on each target's committed corpus, for a bounded time
# (tests/fuzz/fuzz.sh, which builds build-fuzz/).
source "$(dirname "$0")/lib.sh"
export_sanitizer_options

log "fuzzing each target for 45 s"
tests/fuzz/fuzz.sh 45
