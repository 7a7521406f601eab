#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (HALFWAY_FUZZ=ON, clang-14, ASan + UBSan) in
# build-fuzz and runs each for SECONDS (default 60) on a copy of its committed corpus,
# one after another. Fails when any target crashes, leaks, breaks an invariant or times out on an
# input; the input that did it is left in build-fuzz/artifacts/<target>/. Prints, per target,
# the executions, executions per second, inputs added and coverage at start and end.
#
#   tests/fuzz/fuzz.sh [SECONDS] [TARGET...]        fuzz (all targets when none are named)
#   FUZZ_UPDATE_CORPUS=1 tests/fuzz/fuzz.sh ...      then minimise each corpus and what the run
#                                                   found into tests/fuzz/corpus/<target>/ (-merge=1)
#   tests/fuzz/fuzz.sh --build TARGET...            only build those targets of build-fuzz (run.sh
#                                                   runs the unit tier and the daemon from it: one
#                                                   ASan + UBSan build for both, not two)
#
# Needs clang-14 and libclang-rt-14-dev (installed if absent, as root or with sudo).
set -euo pipefail
cd "$(dirname "$0")/../.."

build_only=()
if [ "${1:-}" = --build ]; then
    shift
    build_only=("$@")
    [ ${#build_only[@]} -gt 0 ] || { echo "usage: $0 --build TARGET..." >&2; exit 2; }
    set --
fi
seconds=${1:-60}
shift || true
# model_import is fuzzed only when named: Assimp's readers, run in-process there, leak on some
# malformed STL (tests/fuzz/lsan.supp) and spend past -timeout on some PLY, which `halfway
# import` contains by reading every model in a child under rlimits (docs/import.md); its corpus
# is still replayed in every build (fuzz_model_import, unit tier).
all_targets=(parse_scene mesh_spans http_headers http_session)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=("${all_targets[@]}")
fi

log() { printf '==> %s\n' "$*" >&2; }

missing=()
for package in clang-14 libclang-rt-14-dev; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed' ||
        missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
    sudo=()
    [ "$(id -u)" -eq 0 ] || sudo=(sudo)
    log "installing ${missing[*]}"
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        "${missing[@]}" >/dev/null
fi

build=build-fuzz
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
    -DHALFWAY_WERROR=ON -DHALFWAY_FUZZ=ON >/dev/null
if [ ${#build_only[@]} -gt 0 ]; then
    log "building ${build_only[*]} in $build"
    cmake --build "$build" --parallel "$(nproc)" --target "${build_only[@]}"
    exit 0
fi
log "building the fuzz targets in $build"
cmake --build "$build" --parallel "$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")

# Per target: the dictionary and the seed folders fuzzed along with the corpus (read only).
dictionary_of() {
    case $1 in
    parse_scene | mesh_spans) echo tests/fuzz/scene.dict ;;
    http_headers) echo tests/fuzz/http_headers.dict ;;
    http_session) echo tests/fuzz/http_session.dict ;;
    model_import) echo tests/fuzz/model_import.dict ;;
    esac
}
seeds_of() {
    case $1 in
    parse_scene) echo tests/data/scenes/valid tests/data/scenes/invalid ;;
    esac
}
max_len_of() {
    case $1 in
    http_headers) echo 512 ;;
    http_session) echo 8192 ;;
    *) echo 4096 ;;
    esac
}

# Leaks inside libraries we do not build, each listed with its reason (tests/fuzz/lsan.supp).
export LSAN_OPTIONS="suppressions=$PWD/tests/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
summary=()
failed=0
for target in "${targets[@]}"; do
    corpus=tests/fuzz/corpus/$target
    artifacts=$build/artifacts/$target
    mkdir -p "$artifacts" "$work/$target"
    cp "$corpus"/* "$work/$target"/
    dictionary=()
    [ -z "$(dictionary_of "$target")" ] || dictionary=(-dict="$(dictionary_of "$target")")
    # shellcheck disable=SC2046 # the seed folders are words
    set +e
    "$build/tests/fuzz/fuzz_$target" -max_total_time="$seconds" -timeout=25 \
        -max_len="$(max_len_of "$target")" "${dictionary[@]}" \
        -artifact_prefix="$artifacts/" -print_final_stats=1 \
        "$work/$target" $(seeds_of "$target") >"$work/$target.log" 2>&1
    status=$?
    set -e
    # libFuzzer's own lines: "#N INITED cov: C ft: F corp: ..." then "#N DONE cov: ...".
    start_cov=$(sed -n 's/.*INITED cov: \([0-9]*\) ft: \([0-9]*\).*/\1 \2/p' "$work/$target.log" | tail -1)
    end_cov=$(sed -n 's/.*DONE *cov: \([0-9]*\) ft: \([0-9]*\).*/\1 \2/p' "$work/$target.log" | tail -1)
    stat() { sed -n "s/^stat::$1: *//p" "$work/$target.log" | tail -1; }
    result=ok
    if [ $status -ne 0 ]; then
        result="FAILED (exit $status; see $artifacts/)"
        failed=1
        tail -n 60 "$work/$target.log" >&2
    fi
    summary+=("$(printf '%-13s %10s %8s %6s %6s %14s %14s  %s' "$target" \
        "$(stat number_of_executed_units)" "$(stat average_exec_per_sec)" \
        "$(stat new_units_added)" "$(find "$work/$target" -type f | wc -l)" \
        "${start_cov:-?}" "${end_cov:-?}" "$result")")
    if [ $status -eq 0 ] && [ "${FUZZ_UPDATE_CORPUS:-0}" = 1 ]; then
        log "minimising $corpus"
        mkdir -p "$work/$target.merged"
        "$build/tests/fuzz/fuzz_$target" -merge=1 -max_len="$(max_len_of "$target")" \
            "$work/$target.merged" "$corpus" "$work/$target" >>"$work/$target.log" 2>&1
        rm -f "$corpus"/*
        cp "$work/$target.merged"/* "$corpus"/
    fi
done

printf '%-13s %10s %8s %6s %6s %14s %14s  %s\n' target executions exec/s added corpus \
    'cov ft (start)' 'cov ft (end)' result
printf '%s\n' "${summary[@]}"
exit $failed
