#!/usr/bin/python3
"""Speed against error, one command: docs/accuracy.md.

usage: bench/speed_vs_error.py [--build DIR] [--out DIR] [--quick] [--repeats N]

Runs build/bench/bench_speed_vs_error (the sweep: render time in the renderer and error against
the ray-cast ground truth, from float read-back), then times every swept scene end to end
through halfwayd (a daemon on an ephemeral port, one worker, one keep-alive connection, the
median of N POST /v1/render round trips), and writes into DIR (default out/speed_vs_error):
  speed_vs_error.csv  every configuration with both times and its error,
  speed_vs_error.png  time against error, the Pareto front marked,
and prints the headline numbers for the default scene. Needs Debian's python3-matplotlib
(apt-get install python3-matplotlib) for the plot; the CSV is written without it.
"""

import argparse
import csv
import http.client
import io
import os
import statistics
import subprocess
import sys
import time

import halfwayd_process

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def start_daemon(binary):
    # No result cache: every POST must render, or the repeats would time cache hits.
    process, port = halfwayd_process.start(binary, "--workers", "1", "--result-cache-bytes=0")
    return process, "127.0.0.1", port


def end_to_end_ms(host, port, scene_text, repeats):
    """Median wall time of POST /v1/render on one keep-alive connection, after one warm-up."""
    connection = http.client.HTTPConnection(host, port, timeout=300)
    times = []
    body = scene_text.encode()
    for i in range(repeats + 1):
        started = time.perf_counter()
        connection.request("POST", "/v1/render", body, {"Content-Type": "application/json"})
        response = connection.getresponse()
        response.read()
        if response.status != 200:
            raise RuntimeError(f"render answered {response.status}")
        if i > 0:
            times.append((time.perf_counter() - started) * 1000)
    connection.close()
    return statistics.median(times)


def pareto(points):
    """Indices of the points no other point beats in both time and error."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 2, figsize=(14, 6))
    for axis, metric, label in ((axes[0], "rmse_levels", "RMSE (8-bit levels)"),
                                (axes[1], "max_abs_levels", "max abs error (8-bit levels)")):
        styles = {("vertex", "sphere"): ("o", "tab:orange"), ("fragment", "sphere"): ("s", "tab:blue"),
                  ("vertex", "torus"): ("^", "tab:red"), ("fragment", "torus"): ("v", "tab:cyan")}
        for (shading, primitive), (marker, colour) in styles.items():
            chosen = [r for r in rows if r["shading"] == shading and r["primitive"] == primitive]
            axis.scatter([float(r["render_ms"]) for r in chosen],
                         [max(float(r[metric]), 1e-3) for r in chosen], marker=marker,
                         color=colour, alpha=0.6, label=f"{primitive}, {shading} shading")
        # Pareto fronts (the fastest way to each error) of one scene each, at 512^2 without
        # MSAA: the default scene, and the highlight scene at shininess 500.
        for name, shininess, style in (("default", "100", "k-"), ("highlight", "500", "m--")):
            front_rows = [r for r in rows if r["scene"] == name and r["shininess"] == shininess
                          and r["primitive"] == "sphere" and r["size"] == "512"
                          and r["samples"] == "1"]
            points = [(float(r["render_ms"]), float(r[metric])) for r in front_rows]
            front = pareto(points)
            axis.plot([points[i][0] for i in front], [max(points[i][1], 1e-3) for i in front],
                      style, lw=1.5,
                      label=f"Pareto front: {name} scene, shininess {shininess}, sphere, 512²")
        axis.axhline(1.0, color="grey", ls="--", lw=1)
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_xlabel("median render + read-back time in the renderer (ms, llvmpipe)")
        axis.set_ylabel(label)
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=8)
    figure.suptitle("halfway: speed against error (ground truth: exact ray casting, double)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--out", default=os.path.join(ROOT, "out", "speed_vs_error"))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeats", type=int, default=5)
    arguments = parser.parse_args()
    scenes = os.path.join(arguments.out, "scenes")
    os.makedirs(scenes, exist_ok=True)
    command = [os.path.join(arguments.build, "bench", "bench_speed_vs_error"), "--repeats",
               str(arguments.repeats), "--scenes", scenes] + (["--quick"] if arguments.quick else [])
    print("sweep:", " ".join(command), file=sys.stderr)
    sweep = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    rows = list(csv.DictReader(io.StringIO(sweep)))

    process, host, port = start_daemon(os.path.join(arguments.build, "server", "halfwayd"))
    try:
        for row in rows:
            with open(os.path.join(scenes, row["id"] + ".json")) as file:
                row["end_to_end_ms"] = f"{end_to_end_ms(host, port, file.read(), arguments.repeats):.4f}"
    finally:
        process.terminate()
        process.wait(60)

    table = os.path.join(arguments.out, "speed_vs_error.csv")
    with open(table, "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {table} ({len(rows)} configurations)", file=sys.stderr)
    try:
        plot(rows, os.path.join(arguments.out, "speed_vs_error.png"))
        print(f"wrote {os.path.join(arguments.out, 'speed_vs_error.png')}", file=sys.stderr)
    except ImportError:
        print("no matplotlib: apt-get install python3-matplotlib for the plot", file=sys.stderr)

    # Headline: the default scene at 512^2 without MSAA.
    default = [r for r in rows if r["scene"] == "default" and r["size"] == "512"
               and r["samples"] == "1"]

    def describe(r):
        return (f"{r['shading']} shading, {r['slices']}x{r['stacks']} ({r['triangles']} triangles):"
                f" rmse {float(r['rmse_levels']):.3f}, max {float(r['max_abs_levels']):.3f} levels,"
                f" >1 level on {100 * float(r['fraction_over_1']):.3f}% of pixels;"
                f" {float(r['render_ms']):.2f} ms in the renderer,"
                f" {float(r['end_to_end_ms']):.2f} ms end to end")

    for r in default:
        if r["slices"] == "64" and r["shading"] == "vertex":
            print("default scene as shipped:", describe(r))
    within = [r for r in default if float(r["max_abs_levels"]) <= 1.0]
    if within:
        print("cheapest within 1 level everywhere:",
              describe(min(within, key=lambda r: float(r["render_ms"]))))
    mostly = [r for r in default if float(r["fraction_over_1"]) <= 0.001]
    if mostly:
        print("cheapest within 1 level on 99.9% of pixels:",
              describe(min(mostly, key=lambda r: float(r["render_ms"]))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
