#!/usr/bin/env bash
# The two commands of the README:
#   ./run.sh serve   install what is missing, build, and start the main job
#   ./run.sh test    install what is missing, build (warnings are errors), run every test tier,
#                    then the unit tier and the daemon test again under ASan + UBSan, the daemon
#                    test under TSan, each fuzz target for 45 s, and check formatting
# Works on a fresh Debian 12 as root (or with sudo); re-running is fast once all is present.
set -euo pipefail
cd "$(dirname "$0")"

# Debian 12 packages the build, the image and the tests need: one list each in docker/, shared
# with docker/Dockerfile (its build stage installs packages-build.txt, its runtime stage
# packages-runtime.txt); packages-test.txt is what only the tests and tools need. Add a package
# to the file it belongs to, not here.
mapfile -t packages < <(sed 's/#.*//' docker/packages-build.txt docker/packages-runtime.txt \
    docker/packages-test.txt | tr -s ' \t' '\n' | sed '/^$/d')

log() { printf '==> %s\n' "$*" >&2; }

install_missing() {
    local missing=()
    for package in "${packages[@]}"; do
        # A Node.js that bundles npm (as NodeSource's does) conflicts with Debian's npm.
        if [ "$package" = npm ] && command -v npm >/dev/null; then
            continue
        fi
        if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed'; then
            missing+=("$package")
        fi
    done
    if [ ${#missing[@]} -eq 0 ]; then
        return
    fi
    log "installing ${missing[*]}"
    local sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        sudo=(sudo)
    fi
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -qq
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
}

jobs=$(nproc)

# build DIR [extra cmake args...]
build() {
    local dir=$1
    shift
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
    cmake --build "$dir" --parallel "$jobs"
}

check_format() {
    local files
    mapfile -t files < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || true)
    if [ ${#files[@]} -eq 0 ]; then
        mapfile -t files < <(find protocol renderer tools tests -name '*.cpp' -o -name '*.hpp')
    fi
    log "checking clang-format-14 on ${#files[@]} files"
    clang-format-14 --dry-run -Werror "${files[@]}"
}

case "${1:-}" in
serve)
    install_missing
    build build
    # The embedded default scene (the classic lit gold sphere under a red light), rendered
    # offline as a check of the GL stack, then the daemon in the foreground (Ctrl-C stops it).
    mkdir -p out
    ./build/tools/halfway render --default -o out/default.png --verbose
    log "wrote out/default.png (content hash $(./build/tools/halfway validate --hash --default))"
    port=${HALFWAY_PORT:-8080}
    log "starting halfwayd; render the default scene with:"
    log "  curl --data-binary @protocol/default_scene.json -H 'Content-Type: application/json' -o out.png http://127.0.0.1:$port/v1/render"
    log "the web page: http://127.0.0.1:$port/"
    exec ./build/server/halfwayd --port "$port" --static clients/web
    ;;
test)
    install_missing
    check_format
    log "build with warnings as errors"
    build build -DHALFWAY_WERROR=ON
    # playwright-core for the browser test, exactly as tests/browser/package-lock.json says.
    if ! cmp -s tests/browser/package-lock.json tests/browser/node_modules/.installed-lock.json; then
        log "npm ci in tests/browser"
        npm ci --prefix tests/browser --no-audit --no-fund >/dev/null
        cp tests/browser/package-lock.json tests/browser/node_modules/.installed-lock.json
    fi
    # Redocly CLI for the openapi_lint test, exactly as tests/unit/openapi/package-lock.json says.
    if ! cmp -s tests/unit/openapi/package-lock.json tests/unit/openapi/node_modules/.installed-lock.json; then
        log "npm ci in tests/unit/openapi"
        npm ci --prefix tests/unit/openapi --no-audit --no-fund >/dev/null
        cp tests/unit/openapi/package-lock.json tests/unit/openapi/node_modules/.installed-lock.json
    fi
    log "all tiers"
    ctest --test-dir build --output-on-failure --parallel "$jobs"
    # One AddressSanitizer + UndefinedBehaviorSanitizer build serves the unit tier, the daemon
    # and the fuzzers: tests/fuzz/fuzz.sh's clang-14 build (libFuzzer's coverage instrumentation
    # costs the tests little). Only what runs under it, not the GL tiers and benchmarks.
    log "unit tier under AddressSanitizer + UndefinedBehaviorSanitizer (clang-14, build-fuzz)"
    tests/fuzz/fuzz.sh --build halfway_unit_tests halfwayd
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
    # Each GoogleTest binary started once rather than once per test: under the sanitizers a
    # process start costs a third of a second, and the tier's 650 of them took 165 s.
    /usr/bin/python3 tests/run_tier_by_binary.py build-fuzz unit --parallel "$jobs"
    # The daemon's sessions, timers, tickets and workers race by design: its black-box test
    # against the sanitizer build is where a use-after-free or a leak there would show.
    log "the daemon's integration test under the sanitizers"
    ctest --test-dir build-fuzz --output-on-failure -R '^daemon$'
    # The same test under ThreadSanitizer: halfwayd and the halfway tool it renders against.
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
    # libFuzzer on each target's committed corpus, for a bounded time (tests/fuzz/fuzz.sh).
    log "fuzzing each target for 45 s"
    tests/fuzz/fuzz.sh 45
    # A 2-minute mixed workload against one daemon: RSS, descriptors and threads flat, every
    # status expected, every job accounted for (tests/soak/soak; its checks proved by --self-test).
    log "soak: 2 minutes of mixed traffic"
    /usr/bin/python3 tests/soak/soak --self-test
    /usr/bin/python3 tests/soak/soak build/server/halfwayd --seconds 120 --daemon-log build/soak-halfwayd.log
    ;;
*)
    echo "usage: $0 serve|test" >&2
    exit 2
    ;;
esac
