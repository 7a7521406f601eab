#!/usr/bin/python3
"""Admission as a hostile or careless client meets it: a tiny scene that asks for seconds of a
worker is refused before it is queued (422 too_costly), the queue is bounded by predicted work
and by bytes as well as by count, and parsing happens off the I/O thread, so /healthz answers
promptly while 8 clients upload 30 MiB scenes at once.

usage: check_admission.py HALFWAYD HALFWAY
"""

import json
import os
import socket
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check, problem, slow_scene, wait_until, busy_workers  # noqa: E402

ROOT = daemon_support.ROOT


def costly_scene():
    """About 200 bytes that ask for a 4096 x 4096 x 2-sample image lit per fragment by 16
    lights: tens of seconds of one worker, within every size limit."""
    lights = ",".join('{"position": [%d, 2, 3, 1]}' % i for i in range(16))
    return ('{"image": {"width": 4096, "height": 4096, "samples": 2}, "shading": "fragment",'
            ' "lights": [' + lights + '], "objects": [{"mesh": {"sphere": {}}}]}')


def metric_value(daemon, name, **labels):
    return daemon_support.metric(daemon_support.scrape(daemon, name), name, **labels)


def check_cost_refusal(binary):
    daemon = Daemon(binary)
    try:
        status, headers, body = daemon.request("GET", "/v1/info")
        info = json.loads(body)
        check(info.get("max_render_cost_ms") == 2000,
              "/v1/info reports max_render_cost_ms = 2000 by default", info.get("max_render_cost_ms"))
        model = info.get("render_cost_model", {})
        check(isinstance(model.get("terms"), list) and len(model["terms"]) >= 5 and
              all({"name", "coefficient_ms", "per"} <= set(term) for term in model["terms"]),
              "/v1/info reports the cost model's terms", model)
        check("max_queued_cost_ms" in info and "max_queued_bytes" in info,
              "/v1/info reports the queue's cost and byte bounds")

        before = metric_value(daemon, "halfway_jobs_total", status="done")
        scene = costly_scene()
        check(len(scene) < 1024, "the costly scene is tiny", len(scene))
        started = time.monotonic()
        document = problem(*daemon.render(scene), 422, "too_costly", "a tiny costly render")
        elapsed = time.monotonic() - started
        detail = document.get("detail", "")
        check("predicted" in detail and "2000" in detail,
              "too_costly names the estimate and the limit", detail)
        check(document.get("pointer") == "", "too_costly points at the whole scene",
              document.get("pointer"))
        check(elapsed < 5, "too_costly is answered without rendering", f"{elapsed:.2f} s")
        problem(*daemon.request("POST", "/v1/jobs", scene.encode(),
                                {"Content-Type": "application/json"}),
                422, "too_costly", "a tiny costly job")
        after = metric_value(daemon, "halfway_jobs_total", status="done")
        check(after == before, "a refused scene renders nothing", (before, after))
        status, _, image = daemon.render(open(daemon_support.DEFAULT_SCENE_PATH).read())
        check(status == 200 and image.startswith(daemon_support.PNG_SIGNATURE),
              "the default scene is admitted", status)
    finally:
        check(daemon.stop() == 0, "admission daemon exits 0")

    strict = Daemon(binary, "--max-render-cost-ms=1")
    try:
        problem(*strict.render(open(daemon_support.DEFAULT_SCENE_PATH).read()), 422, "too_costly",
                "--max-render-cost-ms=1 refuses the default scene")
    finally:
        check(strict.stop() == 0, "strict admission daemon exits 0")


def check_queue_bound(binary, flag, what):
    """One worker busy on a slow job; then the queue takes one more job alone (a job is always
    admitted to an empty queue) and refuses the next by `flag`, though its count has room."""
    daemon = Daemon(binary, "--workers=1", flag)
    try:
        first = daemon_support.in_background(daemon.render, slow_scene(1024, 1000, 0.9))
        check(wait_until(lambda: busy_workers(daemon) == 1, 20), f"{what}: the worker is busy")
        second = daemon_support.in_background(daemon.render, slow_scene(1024, 1000, 0.8))
        check(wait_until(lambda: metric_value(daemon, "halfway_queue_depth") == 1, 20),
              f"{what}: one job waits")
        status, headers, body = daemon.render(slow_scene(1024, 1000, 0.7))
        problem(status, headers, body, 503, "queue_full", f"{what}: the next job is refused")
        check(headers.get("retry-after") == "1", f"{what}: with Retry-After")
        for thread, result in (first, second):
            thread.join(120)
            check(result[0] is not None and result[0][0] == 200, f"{what}: admitted jobs render",
                  result[0] and result[0][0])
    finally:
        check(daemon.stop() == 0, f"{what}: daemon exits 0")


def big_scene(index, target_bytes=30 << 20):
    """A valid explicit-mesh scene of about target_bytes (a grid of vertices, few triangles)."""
    head = ('{"image": {"width": 64, "height": 64}, "lights": [{"position": [1, 2, 3, 1]}],'
            ' "objects": [{"mesh": {"triangles": [0, 1, 2], "positions": [')
    tail = "]}}]}"
    vertex = "%d.25,0.5,0.75," % index
    count = (target_bytes - len(head) - len(tail) - len("0,1,0")) // len(vertex)
    return (head + vertex * count + "0,1,0" + tail).encode()


def check_parsing_off_the_io_thread(binary):
    # Every upload is parsed to the end and then refused by cost: the parse is the load.
    daemon = Daemon(binary, "--mesh-cache-bytes=0", "--max-render-cost-ms=1")
    bodies = [big_scene(i) for i in range(8)]
    check(all(30 << 20 >= len(b) > 29 << 20 for b in bodies), "the uploads are 30 MiB each")
    latencies = []
    statuses = []
    done = threading.Event()

    def upload(body):
        try:
            statuses.append(daemon.request("POST", "/v1/render", body,
                                           {"Content-Type": "application/json"}, timeout=300)[0])
        except OSError as error:
            statuses.append(repr(error))

    def probe():
        connection = daemon.connection(30)
        while not done.is_set():
            started = time.monotonic()
            connection.request("GET", "/healthz")
            response = connection.getresponse()
            response.read()
            latencies.append((time.monotonic() - started) * 1000)
            time.sleep(0.005)
        connection.close()

    try:
        prober = threading.Thread(target=probe)
        prober.start()
        time.sleep(0.2)
        uploads = [threading.Thread(target=upload, args=(b,)) for b in bodies]
        started = time.monotonic()
        for thread in uploads:
            thread.start()
        for thread in uploads:
            thread.join(300)
        elapsed = time.monotonic() - started
        done.set()
        prober.join(30)
        check(statuses.count(422) == 8, "every 30 MiB upload was parsed and judged", statuses)
        latencies.sort()
        p99 = latencies[int(len(latencies) * 0.99)] if latencies else float("inf")
        print(f"admission: /healthz p50 {latencies[len(latencies) // 2]:.2f} ms, "
              f"p99 {p99:.2f} ms, max {latencies[-1]:.2f} ms over {len(latencies)} probes "
              f"while 8 clients uploaded 30 MiB each ({elapsed:.1f} s)", flush=True)
        check(p99 < 20, "/healthz p99 stays under 20 ms during the uploads", f"{p99:.1f} ms")
    finally:
        check(daemon.stop() == 0, "upload daemon exits 0")


def main():
    binary = sys.argv[1]
    started = time.monotonic()
    check_cost_refusal(binary)
    check_queue_bound(binary, "--max-queued-cost-ms=1", "queued cost")
    check_queue_bound(binary, "--max-queued-bytes=1", "queued bytes")
    check_parsing_off_the_io_thread(binary)
    print(f"admission: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
