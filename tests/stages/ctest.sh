#!/usr/bin/env bash
# Stage ctest: every tier of build/ (unit, gl, integration with the browser test).
source "$(dirname "$0")/lib.sh"

log "all tiers"
ctest --test-dir build --output-on-failure --parallel "$jobs"
