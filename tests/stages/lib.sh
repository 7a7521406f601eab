# Sourced by run.sh and by every stage of `./run.sh test` (tests/README.md): strict mode, the
# repository root as the working directory, and what more than one of them uses.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."

log() { printf '==> %s\n' "$*" >&2; }

jobs=$(nproc)

# build DIR [extra cmake args...]
build() {
    local dir=$1
    shift
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
    cmake --build "$dir" --parallel "$jobs"
}

# The sanitizers' options, from the asan stage on: that stage and every stage after it (tsan,
# fuzz, soak) run with them exported, whether run.sh runs them in sequence or one alone.
export_sanitizer_options() {
    export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
}
