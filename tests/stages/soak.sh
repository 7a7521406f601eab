#!/usr/bin/env bash
# Stage soak: a 2-minute mixed workload against one daemon of build/: RSS, descriptors and
# threads flat, every status expected, every job accounted for (tests/soak/soak; its checks
# proved by --self-test first).
source "$(dirname "$0")/lib.sh"
export_sanitizer_options

log "soak: 2 minutes of mixed traffic"
/usr/bin/python3 tests/soak/soak --self-test
/usr/bin/python3 tests/soak/soak build/server/halfwayd --seconds 120 --daemon-log build/soak-halfwayd.log
