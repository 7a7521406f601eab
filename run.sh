#!/usr/bin/env bash
# The two commands of the README:
#   ./run.sh serve   install what is missing, build, and start the main job
#   ./run.sh test    install what is missing, then the test stages in order, each a script
#                    of tests/stages/ (tests/README.md): check formatting, build (warnings are
#                    errors), the tests' npm packages, every test tier, the unit tier and the
#                    daemon test again under ASan + UBSan, the daemon test under TSan, each fuzz
#                    target for 45 s, and the soak
#   ./run.sh test STAGE...   install what is missing, then only those stages
# Works on a fresh Debian 12 as root (or with sudo); re-running is fast once all is present.
source "$(dirname "$0")/tests/stages/lib.sh"

# The stages of `./run.sh test`, in order: tests/stages/STAGE.sh each.
test_stages=(format build npm ctest asan tsan fuzz soak)

usage() {
    echo "usage: $0 serve|test [STAGE...]   (stages: ${test_stages[*]})" >&2
    exit 2
}

# Debian 12 packages the build, the image and the tests need: one list each in docker/, shared
# with docker/Dockerfile (its build stage installs packages-build.txt, its runtime stage
# packages-runtime.txt); packages-test.txt is what only the tests and tools need. Add a package
# to the file it belongs to, not here.
mapfile -t packages < <(sed 's/#.*//' docker/packages-build.txt docker/packages-runtime.txt \
    docker/packages-test.txt | tr -s ' \t' '\n' | sed '/^$/d')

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
    shift
    stages=("$@")
    [ ${#stages[@]} -gt 0 ] || stages=("${test_stages[@]}")
    for stage in "${stages[@]}"; do
        [[ " ${test_stages[*]} " == *" $stage "* ]] || usage
    done
    install_missing
    for stage in "${stages[@]}"; do
        "tests/stages/$stage.sh"
    done
    ;;
*)
    usage
    ;;
esac
