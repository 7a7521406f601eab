#!/usr/bin/python3
"""Load-test a halfwayd deployment with your own scene and get a report.

Drives the project's load generator, bench_load (bench/load.cpp: C++/Beast, keep-alive, the
open loop's latency measured from each request's due time so that a stalled server is not
hidden), once per load level, then writes into --out:
  report.md     throughput, latency p50/p90/p99/max, errors by status and problem code, and
                how many answers came from the daemon's cache (Halfway-Cache hit or joined)
  report.json   the same numbers, and each run's bench_load line as it came
  latency.svg   latency over time (every request; errors marked) and its histogram, per run
  samples-*.csv one line per request: seconds, latency ms, status (0: no answer), code,
                Halfway-Cache

  clients/loadtest/halfway_load.py --url http://127.0.0.1:8080 --scene my_scene.json \\
      --closed 1,4 --rate 5,10 --seconds 10 --out load-report

Every request moves the scene's first light by a relative 1e-12 per request (--vary light, the
default), so that neither the result cache nor single flight answers it: the load is renders.
--vary none sends the same scene every time (then the cache answers). The runs of one
invocation start at a random block of request numbers (--first to choose it), so that a second
invocation against the same daemon does not meet the first one's cached images either.
Standard library only.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
from typing import Any, Dict, List, Optional, Sequence, Tuple

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
# Request numbers per run: each run of an invocation gets its own block.
RUN_STRIDE = 10**6
COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f", "#aec7e8"]


def find_generator(given: Optional[str]) -> str:
    candidates = [given, os.environ.get("HALFWAY_BENCH_LOAD"),
                  os.path.join(ROOT, "build", "bench", "bench_load"), shutil.which("bench_load")]
    for candidate in candidates:
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    raise SystemExit("bench_load not found: build it (cmake --build build --target bench_load) "
                     "and pass --bench-load PATH or set HALFWAY_BENCH_LOAD")


def numbers(text: str, kind: type) -> List[Any]:
    return [kind(part) for part in text.split(",") if part.strip()] if text else []


class Run:
    """One load level: bench_load's JSON line and its samples."""

    def __init__(self, mode: str, level: float, result: Dict[str, Any],
                 samples: List[Tuple[float, float, int, str]], samples_path: str) -> None:
        self.mode = mode
        self.level = level
        self.result = result
        self.samples = samples
        self.samples_path = samples_path

    @property
    def label(self) -> str:
        return (f"closed {int(self.level)}" if self.mode == "closed"
                else f"open {self.level:g}/s")

    @property
    def from_cache(self) -> int:
        """Answers the daemon did not render for this request (result cache, single flight)."""
        return sum(count for how, count in self.result["cache"].items()
                   if how in ("hit", "joined"))

    @property
    def errors(self) -> int:
        return sum(self.result["codes"].values()) + int(self.result["failed"])


def run_level(arguments: argparse.Namespace, generator: str, mode: str, level: float,
              first: int) -> Run:
    name = f"samples-{mode}-{level:g}.csv"
    samples_path = os.path.join(arguments.out, name)
    command = [generator, "--url", arguments.url, "--seconds", str(arguments.seconds),
               "--warmup", str(arguments.warmup), "--vary", arguments.vary, "--first", str(first),
               "--samples", samples_path]
    if arguments.scene in ("s1", "s2", "s3", "s4"):
        command += ["--scene", arguments.scene]
    else:
        command += ["--scene-file", arguments.scene]
    for header in arguments.header:
        command += ["--header", header]
    if mode == "closed":
        command += ["--closed", str(int(level))]
    else:
        command += ["--rate", f"{level:g}", "--connections", str(arguments.connections)]
    print(f"{mode} {level:g}: {arguments.seconds} s after {arguments.warmup} s of warm-up...",
          file=sys.stderr, flush=True)
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_load failed ({done.returncode}): {done.stderr.strip()}")
    result = json.loads(done.stdout)
    samples = []
    with open(samples_path, newline="") as file:
        for row in csv.DictReader(file):
            samples.append((float(row["at_s"]), float(row["latency_ms"]), int(row["status"]),
                            row["code"]))
    return Run(mode, level, result, samples, name)


def ms(value: Optional[float]) -> str:
    return "-" if value is None else f"{value:.1f}"


def markdown(arguments: argparse.Namespace, runs: Sequence[Run]) -> str:
    lines = [f"# Load test of {arguments.url}", "",
             f"Scene `{arguments.scene}`, light varied: {arguments.vary}; {arguments.seconds} s "
             f"per run after {arguments.warmup} s of warm-up. Latency of answered (200) requests, "
             "from send to last byte (closed loop) or from the request's due time (open loop). "
             "Plot: `latency.svg`.", "",
             "| run | requests | ok | req/s | p50 ms | p90 ms | p99 ms | max ms | errors | "
             "errors by status and code | ok from cache | generator late ms |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for run in runs:
        r = run.result
        by_code = dict(r["codes"])
        if r["failed"]:
            by_code["no answer"] = r["failed"]
        detail = ", ".join(f"{code}: {count}" for code, count in sorted(by_code.items())) or "none"
        lines.append(f"| {run.label} | {len(run.samples)} | {r['ok']} | {r['throughput']:.1f} | "
                     f"{ms(r['p50_ms'])} | {ms(r['p90_ms'])} | {ms(r['p99_ms'])} | "
                     f"{ms(r['max_ms'])} | {run.errors} | {detail} | {run.from_cache} | "
                     f"{r['late_ms']:.1f} |")
    lines += ["", f"Generator: `bench_load` (bench/load.cpp); samples per run in "
              f"{', '.join('`' + run.samples_path + '`' for run in runs)}.", ""]
    return "\n".join(lines)


def nice_step(span: float, count: int = 5) -> float:
    raw = span / max(1, count)
    magnitude = 10 ** math.floor(math.log10(raw)) if raw > 0 else 1
    for factor in (1, 2, 5, 10):
        if raw <= factor * magnitude:
            return factor * magnitude
    return 10 * magnitude


def svg(runs: Sequence[Run], title: str) -> str:
    """Two panels: latency of every request over time (runs one after the other, errors as
    red crosses at their own latency) and the histogram of the answered requests' latency
    (log-spaced bins, one line per run)."""
    width, height = 960, 760
    left, right = 70, 20
    top1, bottom1 = 50, 360
    top2, bottom2 = 430, 700
    plot_width = width - left - right
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">',
             '<rect width="100%" height="100%" fill="white"/>',
             f'<text x="{width / 2}" y="24" text-anchor="middle" font-size="15">'
             f'{escape(title)}</text>']
    # Runs laid end to end on one time axis.
    offsets, total = [], 0.0
    for run in runs:
        offsets.append(total)
        total += max([0.0] + [max(0.0, s[0]) for s in run.samples]) + 0.5
    total = max(total, 1e-3)
    latencies = [s[1] for run in runs for s in run.samples] or [1.0]
    top_ms = max(latencies) * 1.05 or 1.0

    def x_of(t: float) -> float:
        return left + plot_width * t / total

    def y_of(latency: float) -> float:
        return bottom1 - (bottom1 - top1) * min(latency, top_ms) / top_ms

    parts += axes(left, top1, width - right, bottom1, "seconds (runs one after another)",
                  "latency ms", [(x_of(t), f"{t:g}") for t in ticks(total)],
                  [(y_of(v), f"{v:g}") for v in ticks(top_ms)])
    for index, (run, offset) in enumerate(zip(runs, offsets)):
        colour = COLOURS[index % len(COLOURS)]
        dots = []
        crosses = []
        for at, latency, status, _ in run.samples:
            x, y = x_of(offset + max(0.0, at)), y_of(latency)
            if status == 200:
                dots.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="1.6"/>')
            else:
                crosses.append(f'<path d="M{x - 3:.1f},{y - 3:.1f}l6,6m0,-6l-6,6"/>')
        parts.append(f'<g fill="{colour}" fill-opacity="0.6">{"".join(dots)}</g>')
        parts.append(f'<g stroke="#d62728" stroke-width="1.2">{"".join(crosses)}</g>')
        parts.append(f'<text x="{x_of(offset) + 4:.1f}" y="{top1 + 14}" fill="{colour}">'
                     f'{escape(run.label)}</text>')
    if any(s[2] != 200 for run in runs for s in run.samples):
        parts.append(f'<text x="{width - right}" y="{top1 - 6}" text-anchor="end" '
                     'fill="#d62728">x: error answer or no answer</text>')

    # Histogram: log-spaced latency bins over every run's 200 answers.
    ok = [[s[1] for s in run.samples if s[2] == 200] for run in runs]
    every = [v for values in ok for v in values if v > 0]
    if every:
        low, high = math.log10(min(every)), math.log10(max(every))
        if high - low < 1e-6:
            low, high = low - 0.5, high + 0.5
        bins = 40
        counts = []
        for values in ok:
            row = [0] * bins
            for v in values:
                if v > 0:
                    row[min(bins - 1, int((math.log10(v) - low) / (high - low) * bins))] += 1
            counts.append(row)
        peak = (max(max(row) for row in counts) or 1) * 1.08

        def hx(position: float) -> float:
            return left + plot_width * (position - low) / (high - low)

        def hy(count: float) -> float:
            return bottom2 - (bottom2 - top2) * count / peak

        decade_ticks = [(hx(math.log10(v)), f"{v:g}") for v in log_ticks(10**low, 10**high)]
        parts += axes(left, top2, width - right, bottom2, "latency ms (log scale), answered "
                      "requests", "requests", decade_ticks, [(hy(v), f"{v:g}")
                                                             for v in ticks(peak)])
        for index, row in enumerate(counts):
            colour = COLOURS[index % len(COLOURS)]
            points = []
            for b, count in enumerate(row):
                x0 = hx(low + (high - low) * b / bins)
                x1 = hx(low + (high - low) * (b + 1) / bins)
                points += [f"{x0:.1f},{hy(count):.1f}", f"{x1:.1f},{hy(count):.1f}"]
            parts.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" '
                         f'points="{" ".join(points)}"/>')
            parts.append(f'<text x="{width - right - 4}" y="{top2 + 14 + 14 * index}" '
                         f'text-anchor="end" fill="{colour}">{escape(runs[index].label)}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def ticks(high: float) -> List[float]:
    step = nice_step(high)
    return [step * i for i in range(int(high / step) + 1)]


def log_ticks(low: float, high: float) -> List[float]:
    values = []
    decade = 10 ** math.floor(math.log10(low))
    while decade <= high:
        for factor in (1, 2, 5):
            if low <= factor * decade <= high:
                values.append(factor * decade)
        decade *= 10
    return values


def axes(x0: float, y0: float, x1: float, y1: float, x_label: str, y_label: str,
         x_ticks: List[Tuple[float, str]], y_ticks: List[Tuple[float, str]]) -> List[str]:
    parts = [f'<rect x="{x0}" y="{y0}" width="{x1 - x0}" height="{y1 - y0}" fill="none" '
             'stroke="#333"/>']
    for x, text in x_ticks:
        parts.append(f'<line x1="{x:.1f}" y1="{y1}" x2="{x:.1f}" y2="{y1 + 4}" stroke="#333"/>'
                     f'<text x="{x:.1f}" y="{y1 + 17}" text-anchor="middle">{text}</text>')
    for y, text in y_ticks:
        parts.append(f'<line x1="{x0 - 4}" y1="{y:.1f}" x2="{x1}" y2="{y:.1f}" stroke="#ddd"/>'
                     f'<text x="{x0 - 7}" y="{y + 4:.1f}" text-anchor="end">{text}</text>')
    parts.append(f'<text x="{(x0 + x1) / 2}" y="{y1 + 34}" text-anchor="middle">'
                 f'{escape(x_label)}</text>')
    parts.append(f'<text transform="translate({x0 - 50},{(y0 + y1) / 2}) rotate(-90)" '
                 f'text-anchor="middle">{escape(y_label)}</text>')
    return parts


def escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--url", default=os.environ.get("HALFWAY_URL", "http://127.0.0.1:8080"),
                        help="the deployment: http://HOST:PORT[/PREFIX] (default $HALFWAY_URL "
                             "or http://127.0.0.1:8080)")
    parser.add_argument("--scene", default="s1",
                        help="a JSON scene file with at least one light, or s1..s4 (the "
                             "project's standard scenes); default s1")
    parser.add_argument("--vary", choices=["light", "none"], default="light")
    parser.add_argument("--closed", default="", metavar="C,C,...",
                        help="closed-loop runs: this many connections, each sending its next "
                             "request when its answer came")
    parser.add_argument("--rate", default="", metavar="R,R,...",
                        help="open-loop runs: requests per second, due on a fixed schedule")
    parser.add_argument("--connections", type=int, default=64,
                        help="open loop: connections taking due requests (default 64)")
    parser.add_argument("--seconds", type=float, default=10, help="per run (default 10)")
    parser.add_argument("--warmup", type=float, default=1,
                        help="seconds of each run not counted (default 1)")
    parser.add_argument("--header", action="append", default=[], metavar="'NAME: VALUE'",
                        help="sent with every request, e.g. 'Halfway-Deadline-Ms: 2000'")
    parser.add_argument("--first", type=int, default=None,
                        help="the first request's number (default: a random block)")
    parser.add_argument("--out", default="load-report", help="report folder (default load-report)")
    parser.add_argument("--bench-load", default=None, help="the generator (default: "
                        "$HALFWAY_BENCH_LOAD, build/bench/bench_load, or bench_load on PATH)")
    arguments = parser.parse_args(argv)
    closed, rates = numbers(arguments.closed, int), numbers(arguments.rate, float)
    if not closed and not rates:
        closed = [4]
    if any(c < 1 for c in closed) or any(r <= 0 for r in rates):
        parser.error("--closed needs counts >= 1 and --rate rates > 0")
    if arguments.scene not in ("s1", "s2", "s3", "s4") and not os.path.isfile(arguments.scene):
        parser.error(f"--scene {arguments.scene}: no such file")
    generator = find_generator(arguments.bench_load)
    os.makedirs(arguments.out, exist_ok=True)
    first = arguments.first if arguments.first is not None else random.randrange(100) * 10**7
    levels = [("closed", float(c)) for c in closed] + [("open", r) for r in rates]
    runs = [run_level(arguments, generator, mode, level, first + index * RUN_STRIDE)
            for index, (mode, level) in enumerate(levels)]
    report = markdown(arguments, runs)
    with open(os.path.join(arguments.out, "report.md"), "w") as file:
        file.write(report)
    with open(os.path.join(arguments.out, "report.json"), "w") as file:
        json.dump({"url": arguments.url, "scene": arguments.scene, "vary": arguments.vary,
                   "runs": [dict(run.result, label=run.label, requests=len(run.samples),
                                 errors=run.errors, from_cache=run.from_cache,
                                 samples=run.samples_path) for run in runs]},
                  file, indent=2)
    with open(os.path.join(arguments.out, "latency.svg"), "w") as file:
        file.write(svg(runs, f"halfwayd at {arguments.url}: {arguments.scene}"))
    print(report)
    print(f"written: {arguments.out}/report.md, report.json, latency.svg", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
