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

Two more, in the same run and the same way (issue 15): S3 by reference (its mesh POSTed once
to /v1/meshes, timed apart, then every scene names it as {"mesh": {"ref": ...}}: a few hundred
bytes per change), and a primitive scene of the same triangle count (S3's 316 x 316 grid as a
plane primitive of 316 x 316 divisions, 199,712 triangles, turned to face the camera as S3's
grid does), the cost a by-reference change aims at. Each of the --runs rounds starts the four
daemons one after another, so that the drifting load of a shared machine weighs on all four.

usage: bench/light_change.py [--build DIR] [--runs 5] [--changes 5]    (docs/performance.md)
"""

import argparse
import http.client
import json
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


def by_reference(bodies, mesh_id):
    """The same scenes with the mesh named by `mesh_id` instead of written out."""
    out = []
    for body in bodies:
        document = json.loads(body)
        document["objects"][0]["mesh"] = {"ref": mesh_id}
        out.append(json.dumps(document).encode())
    return out


def as_plane(bodies):
    """The same scenes with S3's 316 x 316 grid (x and y from -1 to 1) as a plane primitive of
    as many cells: the plane lies in xz facing +y, so a quarter turn about x makes it face +z."""
    out = []
    for body in bodies:
        document = json.loads(body)
        document["objects"][0]["mesh"] = {"plane": {"size": [2, 2], "divisions": [316, 316]}}
        document["objects"][0]["transform"] = [{"rotate": {"angle": 90, "axis": [1, 0, 0]}}]
        out.append(json.dumps(document).encode())
    return out


def upload_mesh(connection, body):
    """POSTs the explicit mesh of S3's body to /v1/meshes: (its id, ms)."""
    mesh = json.dumps(json.loads(body)["objects"][0]["mesh"]).encode()
    started = time.perf_counter()
    connection.request("POST", "/v1/meshes", mesh, {"Content-Type": "application/json"})
    response = connection.getresponse()
    answer = response.read()
    elapsed = (time.perf_counter() - started) * 1000
    if response.status not in (200, 201):
        raise RuntimeError(f"upload: status {response.status}: {answer[:300]!r}")
    return json.loads(answer)["id"], elapsed


def one_daemon(build, bodies, extra, mode="inline"):
    """Times of POSTing each body in turn to a fresh daemon, ms, and its cache counters. S1
    goes first, untimed, so that the shader program and a framebuffer exist: the first S3
    render then pays for its new mesh only. mode "reference" uploads the mesh first (its time
    is the last element of the times) and names it in every body; "plane" sends the plane
    primitive instead of the mesh."""
    process, port = halfwayd_process.start(os.path.join(build, "server", "halfwayd"),
                                           "--workers", "1", "--result-cache-bytes=0", *extra)
    try:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
        times = []
        upload_ms = None
        if mode == "reference":
            mesh_id, upload_ms = upload_mesh(connection, bodies[0])
            bodies = by_reference(bodies, mesh_id)
        elif mode == "plane":
            bodies = as_plane(bodies)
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
        if upload_ms is not None:
            times.append(upload_ms)
        return times, hits
    finally:
        process.terminate()
        process.wait(30)


# The four daemons of each round, run one after another in every round, so that the load of
# this shared machine, which drifts over a run, weighs on all four alike.
VARIANTS = [
    ("caches on", [], "inline"),
    ("caches off", ["--mesh-cache-bytes=0", "--geometry-cache-bytes=0"], "inline"),
    ("by reference", [], "reference"),
    ("plane primitive", [], "plane"),
]


def measure(build, bodies, runs):
    """{variant: (median first ms, median change ms, last daemon's hits, median upload ms)}."""
    samples = {name: ([], [], [], None) for name, _, _ in VARIANTS}
    for _ in range(runs):
        for name, extra, mode in VARIANTS:
            times, hits = one_daemon(build, bodies, extra, mode)
            firsts, changes, uploads, _ = samples[name]
            if mode == "reference":
                uploads.append(times.pop())
            firsts.append(times[0])
            changes += times[1:]
            samples[name] = (firsts, changes, uploads, hits)
    return {name: (statistics.median(firsts), statistics.median(changes), hits,
                   statistics.median(uploads) if uploads else None)
            for name, (firsts, changes, uploads, hits) in samples.items()}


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
    print(f"S3: {len(bodies[0]) / 1e6:.2f} MB of JSON, {arguments.runs} rounds of 4 daemons, "
          f"1 first render + {arguments.changes} light-only changes each")
    results = measure(arguments.build, bodies, arguments.runs)
    first, change, hits, _ = results["caches on"]
    print(f"caches on:  first {first:.1f} ms, light-only change {change:.1f} ms, "
          f"first / change = {first / change:.2f}x (target >= 2); last daemon's hits: "
          f"mesh {hits['mesh']:.0f}, geometry {hits['geometry']:.0f}")
    first_off, change_off, _, _ = results["caches off"]
    print(f"caches off: first {first_off:.1f} ms, light-only change {change_off:.1f} ms, "
          f"first / change = {first_off / change_off:.2f}x")
    print(f"light-only change, off / on = {change_off / change:.2f}x")
    first_ref, change_ref, hits_ref, upload = results["by reference"]
    print(f"by reference: upload {upload:.1f} ms once, first {first_ref:.1f} ms, light-only "
          f"change {change_ref:.1f} ms ({len(by_reference(bodies[:1], 'sha256:' + '0' * 64)[0])}"
          f" bytes), first / change = {first_ref / change_ref:.2f}x; last daemon's hits: "
          f"geometry {hits_ref['geometry']:.0f}")
    first_plane, change_plane, _, _ = results["plane primitive"]
    print(f"plane primitive, 199,712 triangles: first {first_plane:.1f} ms, light-only change "
          f"{change_plane:.1f} ms")
    print(f"light-only change: inline / by reference = {change / change_ref:.2f}x; "
          f"by reference / plane primitive = {change_ref / change_plane:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
