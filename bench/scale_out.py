#!/usr/bin/python3
"""One replica straight against the same replica behind nginx (docker/nginx.conf), per scene.

For each standard scene, closed loop at --closed C through bench_load, runs alternating
direct / through nginx (so that the machine's drift falls on both), medians of --runs:
throughput, p50 and p99, and the CPU time per request of halfwayd and of nginx (master and
workers, from /proc, summed over the runs), which is what carries to N machines: nginx's CPU per request against a
replica's says how many replicas one nginx core can front.

  bench/scale_out.py [--build build] [--scenes s1,s2,s3,s4] [--closed 4] [--seconds 3]
                     [--runs 3] [--workers 2] [--lp 2]

nginx runs docker/nginx.conf itself, its three upstream servers all pointed at the one
replica (tests/integration/scale_out_support.py renders it for loopback). Results:
docs/scaling.md, "Capacity model".
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import halfwayd_process  # noqa: E402
from scale_out_support import Nginx  # noqa: E402

TICKS = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pids):
    total = 0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as file:
                fields = file.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])  # utime, stime
        except OSError:
            pass
    return total / TICKS


def nginx_pids(master):
    pids = [master]
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as file:
                    if int(file.read().rsplit(")", 1)[1].split()[1]) == master:
                        pids.append(int(entry))
            except OSError:
                pass
    return pids


def run_load(build, port, scene, closed, seconds):
    command = [os.path.join(build, "bench", "bench_load"), "--port", str(port), "--scene", scene,
               "--seconds", str(seconds), "--warmup", "0", "--closed", str(closed)]
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--scenes", default="s1,s2,s3,s4")
    parser.add_argument("--closed", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=3)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--lp", type=int, default=2)
    arguments = parser.parse_args()

    env = dict(os.environ, LP_NUM_THREADS=str(arguments.lp))
    daemon, port = halfwayd_process.start(
        os.path.join(arguments.build, "server", "halfwayd"), "--workers", str(arguments.workers),
        "--result-cache-bytes=0", env=env)
    scratch = tempfile.TemporaryDirectory()
    nginx = Nginx([port, port, port], scratch.name)
    workers = nginx_pids(nginx.process.pid)
    print(f"one replica: --workers {arguments.workers}, LP_NUM_THREADS={arguments.lp}; closed "
          f"loop {arguments.closed}, {arguments.seconds} s x {arguments.runs} runs each, "
          f"medians; nginx {len(workers) - 1} worker processes\n")
    print("| scene | path | req/s | p50 ms | p99 ms | halfwayd CPU ms/req | nginx CPU ms/req | "
          "requests | errors |")
    print("|---|---|---|---|---|---|---|---|---|")
    try:
        for scene in arguments.scenes.split(","):
            results = {"direct": [], "nginx": []}
            for _ in range(arguments.runs):
                for path, target in (("direct", port), ("nginx", nginx.port)):
                    daemon_before = cpu_seconds([daemon.pid])
                    nginx_before = cpu_seconds(workers)
                    result = run_load(arguments.build, target, scene, arguments.closed,
                                      arguments.seconds)
                    # No warm-up (the daemon is warm from the runs before): CPU over exactly
                    # the requests counted.
                    requests = max(1, result["ok"] + result["failed"] + sum(
                        n for s, n in result["statuses"].items() if s != "200"))
                    result["requests"] = requests
                    result["daemon_cpu_s"] = cpu_seconds([daemon.pid]) - daemon_before
                    result["nginx_cpu_s"] = cpu_seconds(workers) - nginx_before
                    result["errors"] = result["failed"] + sum(
                        n for s, n in result["statuses"].items() if s != "200")
                    results[path].append(result)
            for path in ("direct", "nginx"):
                rows = results[path]

                def median(key):
                    return statistics.median(r[key] for r in rows if r[key] is not None)

                # CPU per request over all runs together: /proc counts in clock ticks (10 ms),
                # too coarse for one run of a fast scene.
                requests = sum(r["requests"] for r in rows)
                daemon_ms = sum(r["daemon_cpu_s"] for r in rows) * 1000 / requests
                nginx_ms = (f"{sum(r['nginx_cpu_s'] for r in rows) * 1000 / requests:.3f}"
                            if path == "nginx" else "-")
                print(f"| {scene.upper()} | {path} | {median('throughput'):.1f} | "
                      f"{median('p50_ms'):.2f} | {median('p99_ms'):.2f} | "
                      f"{daemon_ms:.2f} | {nginx_ms} | {requests} | "
                      f"{sum(r['errors'] for r in rows)} |", flush=True)
    finally:
        nginx.stop()
        daemon.terminate()
        daemon.wait(30)
        scratch.cleanup()


if __name__ == "__main__":
    main()
