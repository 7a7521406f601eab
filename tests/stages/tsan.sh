#!/usr/bin/env bash
# Stage tsan: the daemon's integration test under ThreadSanitizer (build-tsan/).
source "$(dirname "$0")/lib.sh"
export_sanitizer_options

# The same test as the asan stage's: halfwayd and the halfway tool it renders against.
# Every report goes to a file under tsan-logs as well, so that one from a daemon whose exit
# status the test does not look at still fails the run. tests/tsan.supp holds only races
# entirely inside libraries that are not instrumented (Mesa, LLVM, OpenImageIO, libgcc's
# unwinder registry), each with its reason.
log "the daemon's integration test under ThreadSanitizer"
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHALFWAY_WERROR=ON \
    -DHALFWAY_SANITIZE=thread >/dev/null
cmake --build build-tsan --parallel "$jobs" --target halfwayd halfway
rm -rf build-tsan/tsan-logs
mkdir -p build-tsan/tsan-logs
tsan_status=0
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp log_path=$PWD/build-tsan/tsan-logs/report" \
    ctest --test-dir build-tsan --output-on-failure -R '^daemon$' || tsan_status=$?
if compgen -G 'build-tsan/tsan-logs/report*' >/dev/null; then
    cat build-tsan/tsan-logs/report* >&2
    log "ThreadSanitizer reported the above"
    tsan_status=1
fi
[ "$tsan_status" -eq 0 ] || exit "$tsan_status"
