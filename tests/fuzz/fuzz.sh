#!/usr/bin/env bash
# Fuzzes the scene parser with libFuzzer for SECONDS (default 60), seeded from the scene corpus.
# New inputs stay in a temporary folder; copy the small ones that found bugs into tests/fuzz/corpus/;
# a crash leaves crash-* files in build-fuzz/. Needs clang-14 and libclang-rt-14-dev (installed if absent).
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
for package in clang-14 libclang-rt-14-dev; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q 'install ok installed' ||
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$package" >/dev/null
done
[ -d build/protocol/embedded ] || cmake -S . -B build -G Ninja >/dev/null
out=build-fuzz
mkdir -p "$out" tests/fuzz/corpus
clang++-14 -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -Iprotocol/include -Iprotocol/src \
    tests/fuzz/parse_scene_fuzzer.cpp protocol/src/*.cpp build/protocol/embedded/*.cpp \
    -o "$out/parse_scene_fuzzer"
work=$(mktemp -d)
cp tests/data/scenes/valid/*.json tests/data/scenes/invalid/*.json "$work"/
"$out/parse_scene_fuzzer" -max_total_time="$seconds" -max_len=4096 -dict=tests/fuzz/scene.dict \
    -artifact_prefix="$out/" "$work" tests/fuzz/corpus
