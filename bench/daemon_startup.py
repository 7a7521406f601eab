#!/usr/bin/python3
"""How long halfwayd takes to be ready: process start to the 'listening on' line and to the
first 200 from /readyz (the workers' contexts made and their canaries passed).

usage: bench/daemon_startup.py [--build DIR] [--runs N]     (docs/performance.md)
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
import urllib.error
import urllib.request

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--runs", type=int, default=7)
    arguments = parser.parse_args()
    binary = os.path.join(arguments.build, "server", "halfwayd")
    listening, ready = [], []
    for _ in range(arguments.runs):
        started = time.perf_counter()
        process = subprocess.Popen([binary, "--port", "0"], stdout=subprocess.PIPE,
                                   stderr=subprocess.DEVNULL)
        try:
            line = process.stdout.readline().decode()
            listening.append((time.perf_counter() - started) * 1000)
            port = re.search(r":(\d+)\n", line).group(1)
            while True:
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=5) as r:
                        if r.status == 200:
                            break
                except (urllib.error.URLError, ConnectionError):
                    time.sleep(0.001)
            ready.append((time.perf_counter() - started) * 1000)
        finally:
            process.terminate()
            process.wait(30)
    print(f"listening line: median {statistics.median(listening):.1f} ms, "
          f"max {max(listening):.1f} ms; /readyz 200: median {statistics.median(ready):.1f} ms, "
          f"max {max(ready):.1f} ms ({arguments.runs} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
