#!/usr/bin/env bash
# Stage build: build/ with warnings as errors, every target.
source "$(dirname "$0")/lib.sh"

log "build with warnings as errors"
build build -DHALFWAY_WERROR=ON
