"""Limits and load: the body limit and two workers, queue_full with Retry-After and the
SIGTERM drain, deadlines and a client going away, the readiness canary and worker restarts.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import json
import signal
import socket
import threading
import time

import daemon_support as support
from daemon_support import (Daemon, PNG_SIGNATURE, busy_workers, check, check_concurrent,
                            check_histograms, in_background, metric, offline_render, problem,
                            raw_exchange, scene_with, scrape, slow_scene, wait_until)


def check_body_limit_and_workers(binary, halfway, default_scene, scratch):
    # Two workers, each with its own context; a limit from the environment, another from a flag.
    daemon = Daemon(binary, "--max-body-bytes=1000", "--workers", "2",
                    env_extra={"HALFWAY_MAX_WIDTH": "1000", "HALFWAY_MAX_BODY_BYTES": "5"})
    try:
        info = json.loads(daemon.request("GET", "/v1/info")[2])
        check(info.get("workers") == 2, "--workers 2 in /v1/info", info.get("workers"))
        check(info["limits"]["max_width"] == 1000, "HALFWAY_MAX_WIDTH from the environment")
        check(info["limits"]["max_body_bytes"] == 1000, "a flag wins over the environment")
        check(daemon.request("GET", "/readyz")[0] == 200, "/readyz 200 with 2 workers")
        problem(*daemon.render(scene_with(1001, 16)), 413, "too_large", "width over 1000")
        check_concurrent(daemon, halfway, scratch, 4, "2 workers")
        big = default_scene + " " * 5000
        status, headers, body = daemon.render(big)
        problem(status, headers, body, 413, "too_large", "body over --max-body-bytes")
        # With Expect: 100-continue the 413 comes from the headers alone, no body sent.
        answer = raw_exchange(daemon, b"POST /v1/render HTTP/1.1\r\nHost: x\r\n"
                              b"Content-Type: application/json\r\nExpect: 100-continue\r\n"
                              b"Content-Length: 100000000\r\n\r\n")
        check(answer.startswith(b"HTTP/1.1 413 "), "oversize Content-Length -> 413 at once",
              answer[:40])
        check(b"Connection: close" in answer, "413 before the body closes the connection")
        # A chunked body has no Content-Length: the 413 comes once it grows past the limit.
        chunk = b"{" + b" " * 1500 + b"}"
        answer = raw_exchange(daemon, b"POST /v1/render HTTP/1.1\r\nHost: x\r\n"
                              b"Content-Type: application/json\r\n"
                              b"Transfer-Encoding: chunked\r\n\r\n" +
                              f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n0\r\n\r\n")
        check(answer.startswith(b"HTTP/1.1 413 ") and b'"code":"too_large"' in answer,
              "chunked body over --max-body-bytes -> 413", answer[:40])
        status, headers, body = daemon.render(default_scene)
        check(status == 200, "small body still renders under --max-body-bytes=1000", status)
    finally:
        check(daemon.stop() == 0, "daemon with 2 workers exits 0 on SIGTERM")


def check_queue_full_and_drain(binary):
    daemon = Daemon(binary, "--queue-capacity=1", "--workers=1")
    try:
        slow = scene_with(2048, 2048, 4)
        # 2 M triangles, about 2 s on llvmpipe: long enough that what the test sees while it
        # renders does not depend on how fast the machine is.
        heavy = json.loads(slow)
        heavy["objects"][0]["mesh"]["sphere"] = {"slices": 1024, "stacks": 1000}
        heavy = json.dumps(heavy)
        results = []
        lock = threading.Lock()

        def client(scene):
            try:
                result = daemon.render(scene)
            except Exception as error:  # noqa: BLE001 - reported as a failure below
                result = (None, {}, str(error).encode())
            with lock:
                results.append(result)

        def busy_workers():
            status, headers, body = daemon.request("GET", "/readyz")
            return json.loads(body)["report"]["busy_workers"] if status == 200 else None

        # The heavy scene goes first and holds the one worker; only then come four more, so
        # one of them waits in the queue of 1 while the worker is surely still busy. (Five at
        # once left it to chance whether a poll fell inside a first render of a few hundred ms:
        # a CI run under AddressSanitizer once saw none do.)
        # A light of its own: the SIGTERM check below renders the heavy scene itself, which
        # the result cache would otherwise answer without a render.
        heavy_first = json.loads(heavy)
        heavy_first["lights"][0]["diffuse"][0] = 0.4
        threads = [threading.Thread(target=client, args=(json.dumps(heavy_first),))]
        threads[0].start()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and busy_workers() != 1 and threads[0].is_alive():
            time.sleep(0.02)
        # Four different scenes: identical ones would share one render (single flight).
        threads += [threading.Thread(target=client,
                                     args=(scene_with(2048, 2048, 4, 0.5 + 0.1 * i),))
                    for i in range(4)]
        for thread in threads[1:]:
            thread.start()
        not_ready = False
        last_answer = None
        deadline = time.monotonic() + 60
        while (time.monotonic() < deadline and not not_ready and
               any(thread.is_alive() for thread in threads)):
            last_answer = daemon.request("GET", "/readyz")
            not_ready = last_answer[0] == 503
            time.sleep(0.02)
        check(not_ready, "/readyz 503 while the queue is full",
              last_answer and (last_answer[0], last_answer[2][:300]))
        for thread in threads:
            thread.join(120)
        statuses = sorted(r[0] for r in results)
        check(statuses.count(200) >= 1, "queue of 1: some slow renders succeed", statuses)
        rejected = [r for r in results if r[0] == 503]
        check(len(rejected) >= 1, "queue of 1: at least one 503", statuses)
        for status, headers, body in rejected[:1]:
            problem(status, headers, body, 503, "queue_full", "queue_full")
            check(headers.get("retry-after", "").isdigit(), "503 carries Retry-After",
                  headers.get("retry-after"))
        check(all(s in (200, 503) for s in statuses), "queue of 1: only 200 and 503", statuses)
        samples = scrape(daemon, "queue of 1")
        check(metric(samples, "halfway_jobs_total", status="rejected") == len(rejected),
              "metrics: every 503 queue_full is a rejected job",
              metric(samples, "halfway_jobs_total", status="rejected"))
        check(metric(samples, "halfway_jobs_total", status="done") == statuses.count(200),
              "metrics: every 200 is a done job")
        check_histograms(samples, "queue of 1")

        # SIGTERM with a job in flight: its client still gets the image, then exit 0.
        # The heavy scene again, so that the signal surely comes while it renders.
        outcome = {}

        def in_flight():
            try:
                outcome["result"] = daemon.render(heavy)
            except Exception as error:  # noqa: BLE001 - reported as a failure below
                outcome["result"] = (None, {}, str(error).encode())

        thread = threading.Thread(target=in_flight)
        thread.start()
        # Signal once the job is on the worker (the /readyz report counts busy workers).
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            status, headers, body = daemon.request("GET", "/readyz")
            if status == 200 and json.loads(body)["report"]["busy_workers"] == 1:
                break
            time.sleep(0.02)
        time.sleep(0.1)
        daemon.process.send_signal(signal.SIGTERM)
        thread.join(120)
        status, headers, body = outcome.get("result", (None, {}, b""))
        check(status == 200 and body.startswith(PNG_SIGNATURE),
              "SIGTERM: the job in flight is answered with its image", status)
        check(headers.get("connection", "").lower() == "close",
              "SIGTERM: the answer says Connection: close", headers)
        check(daemon.process.wait(60) == 0, "SIGTERM: exit status 0", daemon.process.returncode)
        log = daemon.stderr()
        drain_at = log.find("draining")
        check(0 <= drain_at < log.rfind("POST /v1/render 200"),
              "SIGTERM: the signal came before the job was answered", log[-600:])
    finally:
        daemon.stop()


def check_deadlines_and_disconnect(binary, halfway, default_scene, scratch):
    """504 at the deadline (queued, and while rendering); a client that goes away cancels."""
    daemon = Daemon(binary, "--workers=1", "--queue-capacity=1")
    try:
        for value in ("0", "abc", "-5", "1.5", "30001", "99999999999999999999"):
            problem(*daemon.render(default_scene, {"Halfway-Deadline-Ms": value}), 400,
                    "invalid_value", f"deadline header {value!r}")
        check(daemon.render(default_scene, {"Halfway-Deadline-Ms": "30000"})[0] == 200,
              "deadline header at the limit renders")

        before = scrape(daemon, "deadline before")
        # While rendering: the answer comes at the deadline, not when the render ends.
        started = time.monotonic()
        status, headers, body = daemon.render(slow_scene(), {"Halfway-Deadline-Ms": "400"})
        elapsed = time.monotonic() - started
        problem(status, headers, body, 504, "deadline_exceeded", "deadline while rendering")
        check(0.35 < elapsed < 1.5, "deadline while rendering: answered at the deadline",
              f"{elapsed:.3f} s")
        check(wait_until(lambda: busy_workers(daemon) == 0, 30), "deadline: the worker ends")

        # While queued behind a slow render.
        thread, slow_result = in_background(daemon.render, slow_scene())
        check(wait_until(lambda: busy_workers(daemon) == 1, 10), "deadline: slow job running")
        started = time.monotonic()
        status, headers, body = daemon.render(default_scene, {"Halfway-Deadline-Ms": "300"})
        elapsed = time.monotonic() - started
        problem(status, headers, body, 504, "deadline_exceeded", "deadline while queued")
        check(0.25 < elapsed < 1.2, "deadline while queued: answered at the deadline",
              f"{elapsed:.3f} s")

        # A client that goes away while queued: its job is cancelled and frees its slot (the
        # queue holds 1), so the next client is queued rather than refused.
        body = default_scene.encode()
        with socket.create_connection((daemon.host, daemon.port), timeout=10) as sock:
            sock.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\n"
                         b"Content-Type: application/json\r\n" +
                         f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
            check(wait_until(lambda: metric(scrape(daemon, "queued"), "halfway_queue_depth") == 1,
                             5), "disconnect: the job is queued")
        check(wait_until(lambda: metric(scrape(daemon, "cancel"), "halfway_jobs_cancelled_total",
                                        reason="disconnect") == 1, 5),
              "disconnect: /metrics counts the cancel")
        check(metric(scrape(daemon, "after cancel"), "halfway_queue_depth") == 0,
              "disconnect: the cancelled job left the queue")
        expected = offline_render(halfway, default_scene, scratch, "after-cancel")
        status, _, image = daemon.render(default_scene)
        check(status == 200 and image == expected,
              "disconnect: the next client takes the freed slot and gets its image", status)
        thread.join(60)
        check(slow_result[0] is not None and slow_result[0][0] == 200,
              "deadline: the slow render itself still answers 200")
        after = scrape(daemon, "deadline after")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(moved("halfway_jobs_total", status="deadline_exceeded") == 2,
              "deadline: metrics count two deadline_exceeded jobs",
              moved("halfway_jobs_total", status="deadline_exceeded"))
        check(moved("halfway_jobs_total", status="cancelled") == 1,
              "disconnect: one cancelled job in jobs_total")
        check(moved("halfway_jobs_total", status="done") == 2,
              "deadline: only the slow render and the last one are done",
              moved("halfway_jobs_total", status="done"))
        check(moved("halfway_http_requests_total", route="/v1/render", code="504") == 2,
              "deadline: two 504s counted")
        check("client went away: job cancelled" in daemon.stderr(),
              "disconnect: the log says the client went away")
    finally:
        check(daemon.stop() == 0, "deadline daemon exits 0 on SIGTERM")
        if support.failed:
            print("--- halfwayd stderr (deadline) ---\n" + daemon.stderr()[-3000:])


def check_canary_and_restart(binary, halfway, default_scene, scratch):
    """A lost context is replaced; a failing canary takes readiness away until it passes."""
    expected = offline_render(halfway, default_scene, scratch, "restart")
    daemon = Daemon(binary, "--workers=1", "--inject-context-loss-every=2")
    try:
        first = daemon.render(default_scene)
        second = daemon.render(default_scene)
        third = daemon.render(default_scene)
        check(first[0] == 200 and first[2] == expected, "restart: job 1 renders")
        document = problem(*second, 500, "render_failed", "restart: job 2 hits the lost context")
        check("lost" in document.get("detail", ""), "restart: the detail says the context was lost",
              document.get("detail"))
        check(third[0] == 200 and third[2] == expected,
              "restart: job 3 renders on the replaced context, the same bytes")
        check(daemon.request("GET", "/readyz")[0] == 200, "restart: ready again")
        samples = scrape(daemon, "restart")
        check(metric(samples, "halfway_worker_restarts_total") == 1, "restart: one restart counted",
              metric(samples, "halfway_worker_restarts_total"))
        check(metric(samples, "halfway_canary_renders_total", result="pass") == 2,
              "restart: a canary at start and one for the new context",
              metric(samples, "halfway_canary_renders_total", result="pass"))
        check(metric(samples, "halfway_jobs_total", status="failed") == 1, "restart: 1 failed job")
    finally:
        check(daemon.stop() == 0, "restart daemon exits 0")

    daemon = Daemon(binary, "--workers=1", "--canary-interval-ms=700", "--inject-canary-failures=2")
    try:
        check(daemon.request("GET", "/readyz")[0] == 200, "canary: ready after the start canary")
        reports = []

        def not_ready():
            status, _, body = daemon.request("GET", "/readyz")
            if status == 503:
                reports.append(json.loads(body))
            return status == 503

        check(wait_until(not_ready, 5, 0.01), "canary: /readyz 503 once a canary fails")
        check(bool(reports) and '"ready_workers":0' in reports[0].get("detail", ""),
              "canary: the report shows no ready worker", reports[:1])
        check(wait_until(lambda: daemon.request("GET", "/readyz")[0] == 200, 5),
              "canary: ready again once a canary passes")
        samples = scrape(daemon, "canary")
        check(metric(samples, "halfway_canary_renders_total", result="fail") == 2,
              "canary: two failed canaries counted")
        check(metric(samples, "halfway_worker_restarts_total") >= 2,
              "canary: each failure replaced the renderer",
              metric(samples, "halfway_worker_restarts_total"))
        status, _, image = daemon.render(default_scene)
        check(status == 200 and image == expected, "canary: renders after recovering")
    finally:
        check(daemon.stop() == 0, "canary daemon exits 0")
