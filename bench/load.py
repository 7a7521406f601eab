#!/usr/bin/python3
"""End-to-end load through halfwayd against the in-process bound, one command, one run.

For one configuration (scene, worker count, LP_NUM_THREADS) it measures, side by side:
  - the in-process bound at that worker count: `bench_pipeline --bound` (as many renderers on
    their own threads, parse -> render -> read back -> encode without pause);
  - closed loop through a daemon started with those settings: `bench_load --closed C` for C in
    1, 2, 4, 8, 16 (keep-alive loopback, every request a different scene so nothing is cached);
  - open loop at fixed arrival rates, a share of the highest closed-loop throughput:
    `bench_load --rate R` (latency from each request's due time: no coordinated omission).
Each point is the median of --runs runs. Prints markdown tables and the ratios: end-to-end over
the bound (at concurrency 4 and at the best concurrency) and open-loop p99 over p50 at 70%.

  bench/load.py [--scene s1] [--workers 2] [--lp 2] [--runs 5] [--seconds 2]
  bench/load.py --sweep [--configs 1x1,1x2,...] [--scene s1]
                                          worker count x LP_NUM_THREADS, closed loop 4 and 8
  bench/load.py --baseline BUILD_DIR [--scenes s1,s2,s4] [--workers 2] [--lp 2] [--runs 5]
      this build's halfwayd against another build's (e.g. a worktree of an older commit), in
      one run: per scene, closed loop 4 alternately against each (ABAB..., --runs pairs, both
      daemons up throughout, one loaded at a time), the medians and the throughput ratio
      current / baseline with the range of the pairs' ratios; then this build's maximum over
      closed loop 4, 8 and 16 and its open loop at 70% of it (p99 / p50). The same bench_load
      (--build's) drives both; both daemons get the same flags (--workers, --result-cache-bytes,
      which every build since issue 6 has) and LP_NUM_THREADS.
  bench/load.py --cpu-per-request [--scenes s1,s2,s4]
      the daemon's CPU time (every thread) per answer at closed loop 4, rendered (no cache) and
      answered from the result cache (one scene repeated): what a request costs besides its
      frame (docs/performance.md, "Beyond this machine").

The daemon runs with --result-cache-bytes=0; requests differ anyway (bench/standard_scenes.hpp).
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import urllib.request

import halfwayd_process

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def environment(lp):
    env = dict(os.environ)
    env["LP_NUM_THREADS"] = str(lp)
    return env


def bound(build, scene, workers, lp, seconds, runs):
    out = subprocess.run([os.path.join(build, "bench", "bench_pipeline"), "--bound", scene,
                          str(workers), str(seconds), str(runs)],
                         env=environment(lp), check=True, capture_output=True, text=True).stdout
    return float(re.search(r"median ([0-9.]+)", out).group(1))


class Daemon:
    def __init__(self, build, workers, lp, extra=(), result_cache_bytes=0):
        self.process, self.port = halfwayd_process.start(
            os.path.join(build, "server", "halfwayd"), "--workers", str(workers),
            f"--result-cache-bytes={result_cache_bytes}", *extra, env=environment(lp))

    def cpu_seconds(self):
        """User + system CPU time of the daemon so far, all its threads (llvmpipe's included)."""
        with open(f"/proc/{self.process.pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def close(self):
        self.process.terminate()
        self.process.wait(30)


def load(build, port, scene, seconds, closed=None, rate=None, extra=()):
    command = [os.path.join(build, "bench", "bench_load"), "--port", str(port), "--scene", scene,
               "--seconds", str(seconds), "--warmup", "0.5", *extra]
    command += ["--closed", str(closed)] if closed else ["--rate", f"{rate:.3f}"]
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)


def median_of(results, key):
    values = [r[key] for r in results if r[key] is not None]
    return statistics.median(values) if values else float("nan")


def errors_of(results):
    bad = sum(count for r in results for status, count in r["statuses"].items() if status != "200")
    return bad + sum(r["failed"] for r in results)


def sweep(arguments):
    print("| workers | LP_NUM_THREADS | bound renders/s | closed 4 req/s | closed 8 req/s | "
          "closed 4 / bound | p50 ms at 4 |")
    print("|---|---|---|---|---|---|---|")
    for workers, lp in (tuple(int(n) for n in pair.split("x"))
                        for pair in arguments.configs.split(",")):
        b = bound(arguments.build, arguments.scene, workers, lp, arguments.seconds,
                  arguments.runs)
        daemon = Daemon(arguments.build, workers, lp)
        try:
            four = [load(arguments.build, daemon.port, arguments.scene, arguments.seconds, 4)
                    for _ in range(arguments.runs)]
            eight = [load(arguments.build, daemon.port, arguments.scene, arguments.seconds, 8)
                     for _ in range(arguments.runs)]
        finally:
            daemon.close()
        t4 = median_of(four, "throughput")
        print(f"| {workers} | {lp} | {b:.1f} | {t4:.1f} | {median_of(eight, 'throughput'):.1f}"
              f" | {t4 / b:.2f} | {median_of(four, 'p50_ms'):.1f} |", flush=True)


def report(arguments):
    b = bound(arguments.build, arguments.scene, arguments.workers, arguments.lp,
              arguments.seconds, arguments.runs)
    print(f"{arguments.scene}, {arguments.workers} worker(s), LP_NUM_THREADS={arguments.lp}, "
          f"medians of {arguments.runs} runs of {arguments.seconds} s\n")
    print(f"in-process bound at {arguments.workers} renderer thread(s): {b:.1f} renders/s\n")
    daemon = Daemon(arguments.build, arguments.workers, arguments.lp)
    try:
        print("| closed loop C | req/s | / bound | p50 ms | p90 ms | p99 ms | max ms | errors |")
        print("|---|---|---|---|---|---|---|---|")
        best = 0
        at_four = None
        for c in (1, 2, 4, 8, 16):
            runs = [load(arguments.build, daemon.port, arguments.scene, arguments.seconds, c)
                    for _ in range(arguments.runs)]
            t = median_of(runs, "throughput")
            best = max(best, t)
            if c == 4:
                at_four = t
            print(f"| {c} | {t:.1f} | {t / b:.2f} | {median_of(runs, 'p50_ms'):.1f} | "
                  f"{median_of(runs, 'p90_ms'):.1f} | {median_of(runs, 'p99_ms'):.1f} | "
                  f"{median_of(runs, 'max_ms'):.1f} | {errors_of(runs)} |", flush=True)
        print("\n| open loop, share of best | rate req/s | achieved req/s | p50 ms | p90 ms | "
              "p99 ms | p99.9 ms | max ms | p99 / p50 | errors | generator late ms |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        seventy = None
        for share in (0.5, 0.7, 0.9):
            rate = best * share
            runs = [load(arguments.build, daemon.port, arguments.scene, arguments.seconds + 1,
                         rate=rate) for _ in range(arguments.runs)]
            p50, p99 = median_of(runs, "p50_ms"), median_of(runs, "p99_ms")
            if share == 0.7:
                seventy = p99 / p50
            print(f"| {share:.0%} | {rate:.1f} | {median_of(runs, 'throughput'):.1f} | {p50:.1f} | "
                  f"{median_of(runs, 'p90_ms'):.1f} | {p99:.1f} | {median_of(runs, 'p999_ms'):.1f}"
                  f" | {median_of(runs, 'max_ms'):.1f} | {p99 / p50:.2f} | {errors_of(runs)} | "
                  f"{median_of(runs, 'late_ms'):.1f} |", flush=True)
    finally:
        daemon.close()
    print(f"\nratios: end to end at concurrency 4 / bound = {at_four / b:.2f} (target >= 0.85); "
          f"best / bound = {best / b:.2f}; open loop at 70%: p99 / p50 = {seventy:.2f} "
          f"(target <= 3)")
    return 0


def source_commit(build):
    """The commit a build directory was configured from (its source tree's HEAD, with '+' when
    that tree has uncommitted changes), for the report; '?' when it cannot be told."""
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as cache:
            source = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.*)$", cache.read(),
                               re.MULTILINE).group(1)
        head = subprocess.run(["git", "-C", source, "rev-parse", "--short", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", source, "status", "--porcelain",
                                "--untracked-files=no"], check=True, capture_output=True,
                               text=True).stdout.strip()
        return head + ("+" if dirty else "")
    except (OSError, AttributeError, subprocess.CalledProcessError):
        return "?"


# issue 16's end-to-end targets: current / baseline throughput at closed loop 4.
BASELINE_TARGETS = {"s1": 2.0, "s2": 1.5, "s4": 1.5}


def compare(arguments):
    scenes = arguments.scenes.split(",")
    print(f"current {arguments.build} ({source_commit(arguments.build)}) against baseline "
          f"{arguments.baseline} ({source_commit(arguments.baseline)}); both halfwayd "
          f"--workers {arguments.workers} --result-cache-bytes=0, LP_NUM_THREADS={arguments.lp}; "
          f"closed loop 4, {arguments.runs} alternating pairs of {arguments.seconds} s runs, "
          f"medians\n")
    current = Daemon(arguments.build, arguments.workers, arguments.lp)
    try:
        baseline = Daemon(arguments.baseline, arguments.workers, arguments.lp)
    except BaseException:
        current.close()
        raise
    rows, open_rows, failures = [], [], []
    try:
        for scene in scenes:
            ours, theirs = [], []
            for _ in range(arguments.runs):
                ours.append(load(arguments.build, current.port, scene, arguments.seconds, 4))
                theirs.append(load(arguments.build, baseline.port, scene, arguments.seconds, 4))
            t_ours, t_theirs = median_of(ours, "throughput"), median_of(theirs, "throughput")
            ratio = t_ours / t_theirs
            pairs = sorted(a["throughput"] / b["throughput"] for a, b in zip(ours, theirs)
                           if b["throughput"])
            target = BASELINE_TARGETS.get(scene)
            if target is not None and ratio < target:
                failures.append(f"{scene} throughput ratio {ratio:.2f} < {target}")
            rows.append(f"| {scene.upper()} | {t_ours:.1f} | {t_theirs:.1f} | **{ratio:.2f}** "
                        f"({pairs[0]:.2f}-{pairs[-1]:.2f}) | "
                        f"{'≥ ' + str(target) if target else '-'} | "
                        f"{median_of(ours, 'p50_ms'):.1f} / {median_of(ours, 'p99_ms'):.1f} | "
                        f"{median_of(theirs, 'p50_ms'):.1f} / {median_of(theirs, 'p99_ms'):.1f} | "
                        f"{errors_of(ours)} / {errors_of(theirs)} |")
            print(rows[-1], file=sys.stderr, flush=True)

            best, best_c = t_ours, 4
            for c in (8, 16):
                t = median_of([load(arguments.build, current.port, scene, arguments.seconds, c)
                               for _ in range(arguments.runs)], "throughput")
                if t > best:
                    best, best_c = t, c
            rate = 0.7 * best
            runs = [load(arguments.build, current.port, scene, arguments.seconds + 1, rate=rate)
                    for _ in range(arguments.runs)]
            p50, p99 = median_of(runs, "p50_ms"), median_of(runs, "p99_ms")
            if not p99 <= 3 * p50:
                failures.append(f"{scene} open loop at 70%: p99 / p50 = {p99 / p50:.2f} > 3")
            open_rows.append(f"| {scene.upper()} | {best:.1f} (C = {best_c}) | {rate:.1f} | "
                             f"{median_of(runs, 'throughput'):.1f} | {p50:.1f} | {p99:.1f} | "
                             f"**{p99 / p50:.2f}** | {errors_of(runs)} | "
                             f"{median_of(runs, 'late_ms'):.1f} |")
            print(open_rows[-1], file=sys.stderr, flush=True)
    finally:
        baseline.close()
        current.close()
    print("| scene | current req/s | baseline req/s | current / baseline (pairs' range) | "
          "target | current p50 / p99 ms | baseline p50 / p99 ms | errors current / baseline |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print("\n| scene (current build) | max closed-loop req/s | 70% rate req/s | achieved req/s | "
          "p50 ms | p99 ms | p99 / p50 (≤ 3) | errors | generator late ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(open_rows))
    print("\n" + ("targets met" if not failures else "targets missed: " + "; ".join(failures)))
    return 0 if not failures else 1


def render_answers(port):
    """halfway_http_requests_total of /v1/render, every status, from the daemon's /metrics."""
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10) as answer:
        text = answer.read().decode()
    return sum(float(line.rsplit(" ", 1)[1]) for line in text.splitlines()
               if line.startswith("halfway_http_requests_total{") and 'route="/v1/render"' in line)


def cpu_per_request(arguments):
    """The daemon's CPU time per answer at closed loop 4: every request a new scene with the
    result cache off (rendered), and one scene repeated with the cache on (answered from
    memory: the request's HTTP, parse, hash and the write of the PNG, no frame)."""
    print(f"halfwayd --workers {arguments.workers}, LP_NUM_THREADS={arguments.lp}, closed loop 4,"
          f" medians of {arguments.runs} runs of {arguments.seconds} s; the daemon's CPU time "
          f"(user + system, every thread) per /v1/render answer\n")
    print("| scene | rendered: req/s | rendered: CPU ms / answer | from the result cache: "
          "req/s | from the cache: CPU ms / answer |")
    print("|---|---|---|---|---|")
    for scene in arguments.scenes.split(","):
        row = []
        for cache_bytes, extra in ((0, ()), (256 << 20, ("--vary", "none"))):
            daemon = Daemon(arguments.build, arguments.workers, arguments.lp,
                            result_cache_bytes=cache_bytes)
            try:
                throughputs, costs = [], []
                for _ in range(arguments.runs):
                    cpu, answers = daemon.cpu_seconds(), render_answers(daemon.port)
                    result = load(arguments.build, daemon.port, scene, arguments.seconds, 4,
                                  extra=extra)
                    costs.append((daemon.cpu_seconds() - cpu) * 1000 /
                                 (render_answers(daemon.port) - answers))
                    throughputs.append(result["throughput"])
            finally:
                daemon.close()
            row += [statistics.median(throughputs), statistics.median(costs)]
        print(f"| {scene.upper()} | {row[0]:.1f} | {row[1]:.2f} | {row[2]:.1f} | {row[3]:.3f} |",
              flush=True)
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--scene", default="s1", choices=["s1", "s2", "s3", "s4"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--lp", type=int, default=2, help="LP_NUM_THREADS")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=2)
    parser.add_argument("--sweep", action="store_true")
    parser.add_argument("--baseline", metavar="BUILD_DIR",
                        help="compare this build's halfwayd with BUILD_DIR's (see above)")
    parser.add_argument("--scenes", default="s1,s2,s4",
                        help="--baseline, --cpu-per-request: the scenes measured")
    parser.add_argument("--cpu-per-request", action="store_true",
                        help="the daemon's CPU time per answer, rendered and from the cache")
    parser.add_argument("--configs", default="1x1,1x2,2x1,2x2,3x1,3x2,4x1,4x2",
                        help="--sweep: WORKERSxLP_NUM_THREADS pairs")
    arguments = parser.parse_args()
    if arguments.sweep:
        sweep(arguments)
        return 0
    if arguments.baseline or arguments.cpu_per_request:
        unknown = set(arguments.scenes.split(",")) - {"s1", "s2", "s3", "s4"}
        if unknown:
            parser.error(f"--scenes: unknown {', '.join(sorted(unknown))} (s1, s2, s3, s4)")
        return compare(arguments) if arguments.baseline else cpu_per_request(arguments)
    return report(arguments)


if __name__ == "__main__":
    sys.exit(main())
