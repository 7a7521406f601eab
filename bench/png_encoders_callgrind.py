#!/usr/bin/python3
"""Instruction counts of the PNG encoder candidates (bench/png_encoders.cpp) under callgrind.

    /usr/bin/python3 bench/png_encoders_callgrind.py [--build build] [--only TEXT ...]

Renders the frames once (bench_png_encoders --save-frames), then runs bench_png_encoders
--callgrind under `valgrind --tool=callgrind` (Debian's valgrind; not a build dependency): each
candidate encodes each frame once after a warm-up encoding, between CALLGRIND_ZERO_STATS and a
dump, so each dump's total is that one encoding's instructions. Prints a markdown table: scene,
candidate, instructions, and today's encoder's count over the candidate's. Instruction counts
are repeatable on a shared machine where times are not; they do not see memory stalls.

valgrind 3.19 cannot execute libhwy's timer probe (RDTSCP) in its static initialiser, and
OpenImageIO loads libhwy through libjxl: a one-function stub is compiled and preloaded under
valgrind only.
"""

import argparse
import glob
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

HWY_STUB = r"""
#include <stdint.h>
uint64_t _ZN3hwy8platform15TimerResolutionEv(void) { return 1; }
"""

DEFAULT_ONLY = ["zlib 1, up", "zlib 1 Z_RLE, up", "zlib 1 Z_FIXED, up", "libdeflate 1, up",
                "libdeflate 2, up", "libdeflate 6, sub", "pixel runs, up", "pixel runs, sub",
                "balanced", "small"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--only", action="append", help="candidates whose name holds TEXT")
    args = parser.parse_args()
    bench = os.path.join(args.build, "bench", "bench_png_encoders")
    only = args.only or DEFAULT_ONLY
    with tempfile.TemporaryDirectory(prefix="png_callgrind_") as work:
        stub_c = os.path.join(work, "hwy_stub.c")
        stub = os.path.join(work, "hwy_stub.so")
        with open(stub_c, "w") as f:
            f.write(HWY_STUB)
        subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-o", stub, stub_c], check=True)
        frames = os.path.join(work, "frames")
        os.mkdir(frames)
        subprocess.run([bench, "--save-frames", frames], check=True)
        command = ["valgrind", "--tool=callgrind",
                   "--callgrind-out-file=" + os.path.join(work, "cg.out"),
                   bench, "--frames", frames, "--callgrind"]
        for text in only:
            command += ["--only", text]
        environment = dict(os.environ, LD_PRELOAD=stub)
        result = subprocess.run(command, env=environment, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        if result.returncode != 0:
            sys.stderr.write(result.stderr)
            return 1
        rows = []
        for path in glob.glob(os.path.join(work, "cg.out.*")):
            with open(path, "rb") as f:
                text = f.read().decode("utf-8", "replace")
            label = re.search(r"^desc: Trigger: Client Request: (.*)$", text, re.M)
            total = re.search(r"^totals: (\d+)", text, re.M)
            number = int(path.rsplit(".", 1)[1])
            rows.append((number, label.group(1), int(total.group(1))))
        rows.sort()
        print("| scene | encoder | instructions | today / encoder |")
        print("|---|---|---|---|")
        today = {}
        for _, label, total in rows:
            scene, encoder = label.split("|", 1)
            if encoder.startswith("today: "):
                today[scene] = total
            ratio = today[scene] / total if scene in today else float("nan")
            print(f"| {scene} | {encoder} | {total:,} | {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
