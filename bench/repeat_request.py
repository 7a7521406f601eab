#!/usr/bin/python3
"""A repeated identical request against a cold one, end to end through halfwayd over loopback
keep-alive: the default scene (S1) POSTed N times to a daemon without the result cache (every
request renders: cold) and N times to one with it (all but the first are hits), medians and
their ratio, measured in this one run.

usage: bench/repeat_request.py [--build DIR] [--requests N]     (docs/performance.md)
"""

import argparse
import http.client
import os
import statistics
import sys
import time

import halfwayd_process

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))


def timed_requests(binary, extra, body, count):
    process, port = halfwayd_process.start(binary, "--workers", "1", *extra)
    try:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        times = []
        for i in range(count + 1):
            started = time.perf_counter()
            connection.request("POST", "/v1/render", body, {"Content-Type": "application/json"})
            response = connection.getresponse()
            response.read()
            if response.status != 200:
                raise RuntimeError(f"status {response.status}")
            if i > 0:  # the first request compiles the shader variant either way
                times.append((time.perf_counter() - started) * 1000)
        return statistics.median(times)
    finally:
        process.terminate()
        process.wait(30)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--requests", type=int, default=31)
    arguments = parser.parse_args()
    binary = os.path.join(arguments.build, "server", "halfwayd")
    with open(os.path.join(ROOT, "protocol", "default_scene.json"), "rb") as file:
        body = file.read()
    cold = timed_requests(binary, ["--result-cache-bytes=0"], body, arguments.requests)
    repeated = timed_requests(binary, [], body, arguments.requests)
    print(f"S1 end to end, median of {arguments.requests}: cold {cold:.3f} ms, repeated "
          f"(result cache hit) {repeated:.3f} ms, cold / repeated = {cold / repeated:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
