#!/usr/bin/env bash
# Stage format: clang-format-14 on every tracked C++ file, changing nothing.
source "$(dirname "$0")/lib.sh"

files=()
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || true)
if [ ${#files[@]} -eq 0 ]; then
    mapfile -t files < <(find protocol renderer tools tests -name '*.cpp' -o -name '*.hpp')
fi
log "checking clang-format-14 on ${#files[@]} files"
clang-format-14 --dry-run -Werror "${files[@]}"
