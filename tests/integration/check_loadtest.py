#!/usr/bin/python3
"""clients/loadtest against a real daemon: halfwayd on an ephemeral port.

usage: check_loadtest.py HALFWAYD BENCH_LOAD WRK

halfway_load.py with a user's scene file, closed and open loop for a second or so each
(--workers=1 --queue-capacity=1, so that the closed loop may meet 503s): report.json has
throughput and ordered percentiles for every run, its counts agree with the samples (answers,
errors by status and code), report.md has the table, latency.svg is SVG with one dot per
answered request; no request was answered from the result cache (the light varies), while with
--vary none the cache answers; a run whose every request is refused (a bad
Halfway-Deadline-Ms) counts all of them as 400 invalid_value and still writes its plot. Then
clients/loadtest/halfway.lua under wrk: answers, every one a cache miss, and hits with `none`.
Reuses daemon_support.py's daemon and checks. Standard library only.
"""

import csv
import json
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check  # noqa: E402

LOADTEST = os.path.join(daemon_support.ROOT, "clients", "loadtest")
SVG = "{http://www.w3.org/2000/svg}"


def load(daemon, bench_load, out, scene, *arguments):
    command = [sys.executable, os.path.join(LOADTEST, "halfway_load.py"), "--url",
               f"http://{daemon.host}:{daemon.port}", "--scene", scene, "--out", out,
               "--bench-load", bench_load, "--warmup", "0.3", *arguments]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120)
    check(done.returncode == 0, f"halfway_load {' '.join(arguments)}: exit 0", done.stderr[-2000:])
    try:
        with open(os.path.join(out, "report.json")) as file:
            return json.load(file), done.stdout
    except (OSError, ValueError) as error:
        check(False, "halfway_load: report.json written", str(error))
        return {"runs": []}, done.stdout


def samples_of(out, run):
    with open(os.path.join(out, run["samples"]), newline="") as file:
        return list(csv.DictReader(file))


def check_run(out, run):
    what = f"report: {run['label']}"
    rows = samples_of(out, run)
    answered = [row for row in rows if row["status"] == "200"]
    check(run["requests"] == len(rows) > 0, f"{what}: requests counted",
          (run["requests"], len(rows)))
    check(run["ok"] == len(answered) > 0 and run["throughput"] > 0,
          f"{what}: answers and throughput", (run["ok"], run["throughput"]))
    percentiles = [run[key] for key in ("p50_ms", "p90_ms", "p99_ms", "max_ms")]
    check(all(isinstance(p, (int, float)) and p > 0 for p in percentiles) and
          percentiles == sorted(percentiles), f"{what}: p50 <= p90 <= p99 <= max", percentiles)
    codes = {}
    for row in rows:
        if row["status"] not in ("200", "0"):
            key = f"{row['status']} {row['code'] or '(no problem document)'}"
            codes[key] = codes.get(key, 0) + 1
    check(run["codes"] == codes and run["errors"] == len(rows) - len(answered),
          f"{what}: errors by status and code agree with the samples", (run["codes"], codes))
    cache = {}
    for row in answered:
        cache[row["cache"]] = cache.get(row["cache"], 0) + 1
    check(run["cache"] == cache, f"{what}: Halfway-Cache counts agree with the samples",
          (run["cache"], cache))
    return len(answered)


def check_plot(out, answered, what):
    path = os.path.join(out, "latency.svg")
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError) as error:
        check(False, f"{what}: latency.svg is SVG", str(error))
        return
    check(root.tag == SVG + "svg", f"{what}: latency.svg is SVG", root.tag)
    dots = len(root.findall(f".//{SVG}circle"))
    check(dots == answered, f"{what}: one dot per answered request", (dots, answered))


def check_kit(daemon, bench_load, scratch, scene):
    out = os.path.join(scratch, "report")
    report, printed = load(daemon, bench_load, out, scene, "--closed", "3", "--rate", "40",
                           "--seconds", "1.2")
    runs = report["runs"]
    check([run["mode"] for run in runs] == ["closed", "open"], "report: a closed and an open run",
          [run.get("mode") for run in runs])
    answered = sum(check_run(out, run) for run in runs)
    check(all(run["cache"] == {"miss": run["ok"]} and run["from_cache"] == 0 for run in runs),
          "report: every answer rendered, none from the cache (the light varies)",
          [run["cache"] for run in runs])
    check_plot(out, answered, "report")
    with open(os.path.join(out, "report.md")) as file:
        markdown = file.read()
    check(markdown.strip() == printed.strip(),
          "report.md is what it printed")
    check("| run | requests | ok | req/s | p50 ms | p90 ms | p99 ms | max ms |" in markdown and
          "| closed 3 |" in markdown and "| open 40/s |" in markdown,
          "report.md: the table with both runs", markdown[:400])

    report, _ = load(daemon, bench_load, os.path.join(scratch, "same"), scene, "--closed", "1",
                     "--seconds", "0.5", "--vary", "none")
    run = (report["runs"] or [{}])[0]
    check(run.get("from_cache", 0) >= 5 and run.get("cache", {}).get("hit") == run["from_cache"],
          "--vary none: the result cache answers", run.get("cache"))

    refused = os.path.join(scratch, "refused")
    report, printed = load(daemon, bench_load, refused, scene, "--closed", "1", "--seconds",
                           "0.5", "--header", "Halfway-Deadline-Ms: 0")
    run = (report["runs"] or [{}])[0]
    rows = samples_of(refused, run) if run else []
    check(run.get("ok") == 0 and run.get("p50_ms") is None and len(rows) > 0 and
          run.get("codes") == {"400 invalid_value": len(rows)} and run.get("errors") == len(rows),
          "errors: every refused request counted as 400 invalid_value",
          {key: run.get(key) for key in ("ok", "codes", "errors")})
    check("400 invalid_value:" in printed, "errors: the report names them", printed[-600:])
    check_plot(refused, 0, "errors")


def wrk(binary, daemon, scene, *extra):
    done = subprocess.run([binary, "-t1", "-c2", "-d1s", "-s",
                           os.path.join(LOADTEST, "halfway.lua"),
                           f"http://{daemon.host}:{daemon.port}/v1/render", "--", scene, *extra],
                          capture_output=True, text=True, timeout=60)
    check(done.returncode == 0, f"wrk {' '.join(extra)}: exit 0", done.stderr[-1000:])
    try:
        return json.loads(done.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        check(False, "wrk: the script's JSON line", done.stdout[-1000:])
        return {}


def check_wrk(binary, daemon, scene):
    if not os.access(binary, os.X_OK):
        check(False, "wrk installed (docker/packages-test.txt)", binary)
        return
    varied = wrk(binary, daemon, scene)
    answered = varied.get("statuses", {}).get("200", 0)
    check(answered > 0 and varied.get("requests") == sum(varied["statuses"].values()),
          "wrk: answers counted by status", varied)
    # Refusals (503 from the one-job queue) carry no Halfway-Cache: "none".
    check(varied.get("cache", {}).get("miss") == answered and
          not {"hit", "joined"} & set(varied.get("cache", {})),
          "wrk: every request rendered (light varied)", varied.get("cache"))
    check(0 < varied.get("p50_ms", 0) <= varied.get("p99_ms", 0), "wrk: latency percentiles",
          varied)
    same = wrk(binary, daemon, scene, "none")
    check(same.get("cache", {}).get("hit", 0) > 0, "wrk none: the result cache answers",
          same.get("cache"))


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    binary, bench_load, wrk_binary = sys.argv[1:]
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        scene = os.path.join(scratch, "scene.json")
        with open(scene, "w") as file:
            file.write(daemon_support.scene_with(96, 96))
        daemon = Daemon(binary, "--workers=1", "--queue-capacity=1", result_cache=True)
        try:
            check_kit(daemon, bench_load, scratch, scene)
            check_wrk(wrk_binary, daemon, scene)
        finally:
            check(daemon.stop() == 0, "daemon exits 0 on SIGTERM")
            if daemon_support.failed:
                print("--- halfwayd stderr ---\n" + daemon.stderr()[-3000:])
    print(f"loadtest: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
