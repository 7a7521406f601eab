#!/usr/bin/python3
"""A light-only change of S3 against its first render, end to end through halfwayd.

S3 is a 200k-triangle explicit mesh in 6 MB of JSON (bench/standard_scenes.hpp). Each run
starts a fresh daemon (1 worker, no result cache), warms it with one S1 (shader program,
framebuffer) and POSTs S3 once (the first render: the
mesh is parsed, digested, built and uploaded), then --changes more times with only the light
moved (the mesh cache hands the parser the mesh, the worker's geometry cache the uploaded
buffers). Prints the median of the first renders over --runs daemons, the median of every
light-only change, their ratio, and the same two for a daemon with both caches off
(--mesh-cache-bytes=0 --geometry-cache-bytes=0), all measured in this one run.

usage: bench/light_change.py [--build DIR] [--runs 5] [--changes 5]    (docs/performance.md)
"""

import argparse
import http.client
import os
import re
import statistics
import subprocess
import sys
import time

import halfwayd_process

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


WARM_UP = b""


def scene(build, i, name="s3"):
    return subprocess.run([os.path.join(build, "bench", "bench_load"), "--scene", name,
                           "--print", str(i)], check=True, capture_output=True).stdout


def one_daemon(build, bodies, extra):
    """Times of POSTing each body in turn to a fresh daemon, ms, and its cache counters. S1
    goes first, untimed, so that the shader program and a framebuffer exist: the first S3
    render then pays for its new mesh only."""
    process, port = halfwayd_process.start(os.path.join(build, "server", "halfwayd"),
                                           "--workers", "1", "--result-cache-bytes=0", *extra)
    try:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
        times = []
        for i, body in enumerate([WARM_UP] + bodies):
            started = time.perf_counter()
            connection.request("POST", "/v1/render", body, {"Content-Type": "application/json"})
            response = connection.getresponse()
            response.read()
            if response.status != 200:
                raise RuntimeError(f"status {response.status}")
            if i > 0:
                times.append((time.perf_counter() - started) * 1000)
        connection.request("GET", "/metrics")
        metrics = connection.getresponse().read().decode()
        hits = {cache: float(re.search(rf'halfway_cache_hits_total{{cache="{cache}"}} (\S+)',
                                       metrics).group(1)) for cache in ("mesh", "geometry")}
        return times, hits
    finally:
        process.terminate()
        process.wait(30)


def measure(build, bodies, runs, extra):
    firsts, changes = [], []
    hits = None
    for _ in range(runs):
        times, hits = one_daemon(build, bodies, extra)
        firsts.append(times[0])
        changes += times[1:]
    return statistics.median(firsts), statistics.median(changes), hits


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--changes", type=int, default=5)
    arguments = parser.parse_args()
    global WARM_UP
    WARM_UP = scene(arguments.build, 0, "s1")
    bodies = [scene(arguments.build, i) for i in range(arguments.changes + 1)]
    print(f"S3: {len(bodies[0]) / 1e6:.2f} MB of JSON, {arguments.runs} daemons, "
          f"1 first render + {arguments.changes} light-only changes each")
    first, change, hits = measure(arguments.build, bodies, arguments.runs, [])
    print(f"caches on:  first {first:.1f} ms, light-only change {change:.1f} ms, "
          f"first / change = {first / change:.2f}x (target >= 2); last daemon's hits: "
          f"mesh {hits['mesh']:.0f}, geometry {hits['geometry']:.0f}")
    first_off, change_off, _ = measure(arguments.build, bodies, arguments.runs,
                                       ["--mesh-cache-bytes=0", "--geometry-cache-bytes=0"])
    print(f"caches off: first {first_off:.1f} ms, light-only change {change_off:.1f} ms, "
          f"first / change = {first_off / change_off:.2f}x")
    print(f"light-only change, off / on = {change_off / change:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
