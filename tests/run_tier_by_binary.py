#!/usr/bin/env python3
"""Runs one label of a build's CTest suite with each GoogleTest executable started once.

CTest runs a GoogleTest binary once per test (gtest_discover_tests): right for the plain build,
where a process costs milliseconds, but under AddressSanitizer each start maps the sanitizer's
shadow and loads OpenImageIO and Mesa's libraries again, and the unit tier's 650 processes took
165 s of CI where its 12 binaries, each run once, take a fraction of that. The tests are the
ones CTest lists (`ctest --show-only=json-v1 -L LABEL`), with their working directories,
timeouts and skip codes; a command that is not a discovered GoogleTest runs as it is.

usage: run_tier_by_binary.py BUILD_DIR LABEL [--parallel N]
"""

import argparse
import concurrent.futures
import json
import subprocess
import sys
import time


def properties_of(test):
    return {p["name"]: p["value"] for p in test.get("properties", [])}


def plan(build_dir, label):
    """The commands to run: one per GoogleTest binary, and every other test as CTest has it."""
    listing = subprocess.run(["ctest", "--test-dir", build_dir, "-L", label,
                              "--show-only=json-v1"], check=True, capture_output=True,
                             text=True).stdout
    binaries = {}  # executable -> (working directory, number of tests)
    others = []
    for test in json.loads(listing)["tests"]:
        command = test["command"]
        props = properties_of(test)
        workdir = props.get("WORKING_DIRECTORY", build_dir)
        if any(arg.startswith("--gtest_filter=") for arg in command[1:]):
            seen = binaries.get(command[0], (workdir, 0))
            binaries[command[0]] = (workdir, seen[1] + 1)
        else:
            others.append({"name": test["name"], "command": command, "cwd": workdir,
                           "timeout": props.get("TIMEOUT", 1500),
                           "skip_code": props.get("SKIP_RETURN_CODE")})
    runs = [{"name": f"{exe.rsplit('/', 1)[-1]} ({count} tests)", "command": [exe],
             "cwd": workdir, "timeout": 1500, "skip_code": None}
            for exe, (workdir, count) in sorted(binaries.items())]
    return runs + others


def run(entry):
    start = time.monotonic()
    try:
        done = subprocess.run(entry["command"], cwd=entry["cwd"], capture_output=True,
                              timeout=entry["timeout"])
        code, output = done.returncode, done.stdout + done.stderr
    except subprocess.TimeoutExpired as expired:
        code = "timeout"
        output = (expired.stdout or b"") + (expired.stderr or b"")
    return entry, code, output.decode(errors="replace"), time.monotonic() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("build_dir")
    parser.add_argument("label")
    parser.add_argument("--parallel", type=int, default=2)
    args = parser.parse_args()
    entries = plan(args.build_dir, args.label)
    if not entries:
        print(f"no test has the label {args.label!r} in {args.build_dir}", file=sys.stderr)
        return 1
    failed = []
    started = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(args.parallel) as pool:
        for entry, code, output, seconds in pool.map(run, entries):
            if code == 0:
                verdict = "Passed"
            elif entry["skip_code"] is not None and code == entry["skip_code"]:
                verdict = "Skipped"
            else:
                verdict = f"***Failed ({code})"
                failed.append(entry["name"])
                print(output[-20000:], flush=True)
            print(f"{verdict:>20}  {seconds:7.2f} s  {entry['name']}", flush=True)
    print(f"{len(entries) - len(failed)} of {len(entries)} passed in "
          f"{time.monotonic() - started:.1f} s" + (f"; failed: {', '.join(failed)}" if failed
                                                     else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
