#!/usr/bin/env python3
"""The product's functions of N lines or more, longest first, from Universal Ctags' end: field.

Usage: tools/long_functions.py [N] [FOLDER ...]   (default: 80 server renderer protocol tools)
Needs the `universal-ctags` package.
"""
import json
import subprocess
import sys


def main():
    limit = int(sys.argv[1]) if len(sys.argv) > 1 else 80
    roots = sys.argv[2:] or ["server", "renderer", "protocol", "tools"]
    listing = subprocess.run(
        ["ctags", "-R", "--languages=C++", "--kinds-C++=f", "--fields=+ne",
         "--output-format=json", "-f", "-", *roots],
        capture_output=True, text=True, check=True).stdout
    rows = []
    for line in listing.splitlines():
        tag = json.loads(line)
        if tag.get("_type") != "tag" or "end" not in tag:
            continue
        lines = tag["end"] - tag["line"] + 1
        if lines >= limit:
            scope = tag.get("scope", "")
            rows.append((lines, f'{tag["path"]}:{tag["line"]} {scope + "::" if scope else ""}{tag["name"]}'))
    for lines, where in sorted(rows, reverse=True):
        print(lines, where)
    print(f"{len(rows)} functions of {limit} lines or more")


if __name__ == "__main__":
    main()
