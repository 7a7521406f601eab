#!/usr/bin/python3
"""The render workers under stress, as a client sees them: cancellation, the watchdog, faults.

usage: check_workers.py HALFWAYD

- Cancellation: a ~1M-triangle render whose client goes away, or whose Halfway-Deadline-Ms
  passes, mid-way stops at the next draw batch; the worker is free (/readyz busy_workers 0,
  polled every 5 ms) within 100 ms of the cancel. Prints the measured latencies.
- The watchdog: with --inject-hang-every=2 the second render hangs for ever; past
  --render-timeout-ms /readyz turns 503, the hung job answers 500 render_failed, a new worker
  takes the place (/readyz 200 again) and renders continue; with --abort-on-hang the process
  exits with status 4 instead.
- Faults stay local: --inject-alloc-fault-every, --inject-encode-fault-every and
  --inject-complete-fault-every each fail exactly their job with 500 render_failed
  (problem+json); the next request renders and the process lives.
- An outcome decided before the deadline and delivered after it (--inject-complete-delay-ms)
  is still the answer: the request is never left without one.
- --worker-nice: the worker threads (named halfway-wN) run that much below the process's
  priority (default 10), llvmpipe's rasteriser threads and the main thread at the process's;
  past 19 is refused at start-up.

CHECK_WORKERS_DAEMON_ARGS (split on spaces) is added to the cancellation daemon's flags:
"--draw-batch-triangles=0" (no batches) shows that the latency checks fail without them.
Reuses daemon_support.py's helpers. Standard library only.
"""

import json
import os
import socket
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check, metric, problem, scrape, wait_until  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CANCEL_LIMIT_S = 0.100


def million_triangle_scene(light_red):
    """2 x 1024 x 511 = 1,046,528 triangles at 2048 x 2048 with 4 samples: about a second on
    llvmpipe on 2 cores, and within every default limit (max_tessellation 2^20)."""
    return daemon_support.slow_scene(slices=1024, stacks=512, light_red=light_red)


class ReadyzPoller:
    """GET /readyz over one keep-alive connection, as fast as `interval` allows."""

    def __init__(self, daemon):
        self.connection = daemon.connection(timeout=30)

    def get(self):
        self.connection.request("GET", "/readyz")
        response = self.connection.getresponse()
        return response.status, json.loads(response.read())

    def busy(self):
        status, document = self.get()
        report = document.get("report") or {}
        if "busy_workers" in report:
            return report["busy_workers"]
        # 503: the report is in the problem's detail; a busy worker is all that matters here.
        return None if status != 200 else 0

    def wait_free(self, interval=0.005, timeout=30):
        """Seconds until busy_workers reads 0 (polled every `interval`), or None."""
        started = time.monotonic()
        while time.monotonic() - started < timeout:
            status, document = self.get()
            if status == 200 and document["report"]["busy_workers"] == 0:
                return time.monotonic()
            time.sleep(interval)
        return None

    def close(self):
        self.connection.close()


def send_render(daemon, scene_text, extra_headers=b""):
    """A POST /v1/render on a raw socket, left open: the caller closes it to go away."""
    body = scene_text.encode()
    sock = socket.create_connection((daemon.host, daemon.port), timeout=30)
    sock.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" +
                 extra_headers + f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
    return sock


def check_cancellation(binary):
    extra = os.environ.get("CHECK_WORKERS_DAEMON_ARGS", "").split()
    daemon = Daemon(binary, "--workers=1", *extra)
    try:
        poller = ReadyzPoller(daemon)
        # The first render builds and uploads the geometry; the second, like the cancelled
        # ones, finds it cached and spends its time drawing: it says how long one takes.
        status, _, image = daemon.render(million_triangle_scene(0.9))
        check(status == 200 and image.startswith(PNG_SIGNATURE), "cancel: the 1M-triangle scene "
              "renders", status)
        started = time.monotonic()
        status, _, _ = daemon.render(million_triangle_scene(0.6))
        whole = time.monotonic() - started
        check(status == 200, "cancel: the 1M-triangle scene renders again", status)
        print(f"cancel: a whole 1M-triangle render takes {whole * 1000:.0f} ms end to end")
        before = scrape(daemon, "cancel before")

        # The client goes away a third of the way in.
        sock = send_render(daemon, million_triangle_scene(0.8))
        check(wait_until(lambda: poller.busy() == 1, 10, 0.002), "cancel: the render runs")
        time.sleep(whole / 3)
        check(poller.busy() == 1, "cancel: still rendering when the client goes away")
        cancelled_at = time.monotonic()
        sock.close()
        free_at = poller.wait_free()
        latency = None if free_at is None else free_at - cancelled_at
        print("cancel: worker free " +
              (f"{latency * 1000:.1f} ms" if latency is not None else "never") +
              " after the client went away")
        check(latency is not None and latency < CANCEL_LIMIT_S,
              "cancel: the worker is free within 100 ms of the disconnect", latency)

        # The deadline passes a third of the way in.
        deadline_ms = int(whole * 1000 / 3)
        sock = send_render(daemon, million_triangle_scene(0.7),
                           f"Halfway-Deadline-Ms: {deadline_ms}\r\n".encode())
        sent_at = time.monotonic()
        sock.settimeout(10)
        answer = sock.recv(65536)
        answered_at = time.monotonic()
        free_at = poller.wait_free()
        sock.close()
        check(answer.startswith(b"HTTP/1.1 504"), "cancel: the deadline answers 504", answer[:40])
        # The deadline itself is when the session's timer fires: no earlier than sent_at +
        # deadline, and the 504 is written then.
        latency = None if free_at is None else free_at - max(answered_at, sent_at + deadline_ms / 1000)
        print("cancel: worker free " +
              (f"{latency * 1000:.1f} ms" if latency is not None else "never") +
              f" after the deadline of {deadline_ms} ms passed")
        check(latency is not None and latency < CANCEL_LIMIT_S,
              "cancel: the worker is free within 100 ms of the deadline", latency)

        after = scrape(daemon, "cancel after")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(moved("halfway_renders_stopped_total") == 2,
              "cancel: both renders were stopped part-way, not finished",
              moved("halfway_renders_stopped_total"))
        check(moved("halfway_jobs_cancelled_total", reason="disconnect") == 1,
              "cancel: the disconnect is counted once")
        check(moved("halfway_jobs_total", status="deadline_exceeded") == 1,
              "cancel: the deadline is counted once")
        check(moved("halfway_jobs_total", status="done") == 0, "cancel: nothing counted done")
        check(moved("halfway_worker_restarts_total") == 0,
              "cancel: a stopped render does not cost the worker its renderer")
        status, _, again = daemon.render(million_triangle_scene(0.9))
        check(status == 200 and again == image,
              "cancel: the worker then renders the scene whole, the same bytes")
        poller.close()
    finally:
        check(daemon.stop() == 0, "cancel daemon exits 0")
        if daemon_support.failed:
            print("--- halfwayd stderr (cancel) ---\n" + daemon.stderr()[-3000:])


def check_watchdog(binary, default_scene):
    daemon = Daemon(binary, "--workers=1", "--render-timeout-ms=400", "--inject-hang-every=2")
    try:
        status, _, expected = daemon.render(default_scene)
        check(status == 200, "hang: job 1 renders")
        statuses = []
        poller = ReadyzPoller(daemon)
        hung = [None]

        def hang():
            hung[0] = daemon.render(default_scene, timeout=30)

        thread = threading.Thread(target=hang)
        started = time.monotonic()
        thread.start()
        # Every /readyz answer until the hung job is answered and /readyz is 200 again.
        while time.monotonic() - started < 10:
            code, _ = poller.get()
            statuses.append(code)
            if not thread.is_alive() and code == 200 and 503 in statuses:
                break
            time.sleep(0.002)
        thread.join(30)
        answered = time.monotonic() - started
        first_503 = statuses.index(503) if 503 in statuses else None
        check(first_503 is not None, "hang: /readyz turns 503 once the render is past the timeout")
        check(first_503 is not None and 200 in statuses[first_503:],
              "hang: /readyz is 200 again once the replacement worker is ready")
        document = problem(*hung[0], 500, "render_failed", "hang: the hung job")
        check("render timeout" in document.get("detail", ""),
              "hang: the detail names the render timeout", document.get("detail"))
        check(0.35 < answered < 5, "hang: answered soon after the timeout", f"{answered:.2f} s")
        status, _, image = daemon.render(default_scene)
        check(status == 200 and image == expected, "hang: the replacement renders the same bytes")
        samples = scrape(daemon, "hang")
        check(metric(samples, "halfway_worker_hangs_total") == 1, "hang: one hang counted",
              metric(samples, "halfway_worker_hangs_total"))
        check(metric(samples, "halfway_jobs_total", status="failed") == 1,
              "hang: the hung job counted failed once")
        check(daemon.stderr().count("past --render-timeout-ms") == 1, "hang: logged once")
        poller.close()
    finally:
        check(daemon.stop() == 0, "hang daemon exits 0 with a hung thread abandoned")
        if daemon_support.failed:
            print("--- halfwayd stderr (hang) ---\n" + daemon.stderr()[-3000:])

    daemon = Daemon(binary, "--workers=1", "--render-timeout-ms=400", "--inject-hang-every=1",
                    "--abort-on-hang")
    try:
        started = time.monotonic()
        status, _, _ = daemon.render(default_scene, timeout=30)
        check(status is None or status >= 500, "abort: the hung request gets no image", status)
    except OSError:
        pass  # the process went away under the request: what --abort-on-hang is for
    try:
        code = daemon.process.wait(10)
    except Exception:  # noqa: BLE001 - reported as the check below
        code = None
    elapsed = time.monotonic() - started
    check(code == 4, "abort: --abort-on-hang exits with status 4", code)
    check(elapsed < 5, "abort: soon after the timeout", f"{elapsed:.2f} s")
    check("exiting (--abort-on-hang)" in daemon.stderr(), "abort: the log says why")
    daemon.stop()


def check_faults(binary, default_scene):
    cases = [
        ("alloc", "render", "bad_alloc"),
        ("encode", "encode", "encoder failed"),
        ("complete", "complete", "completion failed"),
    ]
    for kind, stage, words in cases:
        daemon = Daemon(binary, "--workers=1", f"--inject-{kind}-fault-every=2")
        try:
            first = daemon.render(default_scene)
            check(first[0] == 200, f"fault {kind}: job 1 renders")
            document = problem(*daemon.render(default_scene), 500, "render_failed",
                               f"fault {kind}: job 2")
            check(words in document.get("detail", ""), f"fault {kind}: the detail says what failed",
                  document.get("detail"))
            third = daemon.render(default_scene)
            check(third[0] == 200 and third[2] == first[2],
                  f"fault {kind}: job 3 renders the same bytes")
            check(daemon.process.poll() is None and daemon.request("GET", "/healthz")[0] == 200,
                  f"fault {kind}: the daemon lives")
            check(wait_until(lambda: daemon.request("GET", "/readyz")[0] == 200, 5),
                  f"fault {kind}: ready")
            samples = scrape(daemon, f"fault {kind}")
            check(metric(samples, "halfway_worker_faults_total", stage=stage) == 1,
                  f"fault {kind}: one {stage} fault counted",
                  metric(samples, "halfway_worker_faults_total", stage=stage))
            if kind == "alloc":
                check(metric(samples, "halfway_worker_restarts_total") == 1,
                      "fault alloc: the renderer it may have left broken was replaced")
        finally:
            check(daemon.stop() == 0, f"fault {kind}: daemon exits 0")
            if daemon_support.failed:
                print(f"--- halfwayd stderr (fault {kind}) ---\n" + daemon.stderr()[-3000:])


def check_outcome_after_deadline(binary, default_scene):
    """A worker that decides a job's end just before the deadline and hands its outcome over
    just after: the request still gets that outcome (once, soon), never silence."""
    delay_ms, deadline_ms = 1500, 300
    daemon = Daemon(binary, "--workers=1", f"--inject-complete-delay-ms={delay_ms}")
    try:
        small = json.loads(default_scene)
        small["image"] = {**small.get("image", {}), "width": 32, "height": 32}
        # The first render compiles the shaders; the second, a few milliseconds of drawing, ends
        # well within its deadline and its outcome comes delay_ms later.
        check(daemon.render(json.dumps(small))[0] == 200, "late outcome: warm-up render")
        small["lights"][0]["position"][0] += 1e-3
        started = time.monotonic()
        try:
            status, headers, body = daemon.render(
                json.dumps(small), {"Halfway-Deadline-Ms": str(deadline_ms)}, timeout=10)
        except OSError as error:
            status, headers, body = None, {}, repr(error).encode()
        elapsed = time.monotonic() - started
        check(status == 200 and body.startswith(PNG_SIGNATURE),
              "late outcome: the image decided before the deadline is the answer",
              f"{status} after {elapsed:.2f} s: {body[:200]!r}")
        check(delay_ms / 1000 <= elapsed < delay_ms / 1000 + 3,
              "late outcome: answered once the outcome came", f"{elapsed:.2f} s")
        samples = scrape(daemon, "late outcome")
        check(metric(samples, "halfway_jobs_total", status="deadline_exceeded") == 0,
              "late outcome: counted done, not deadline_exceeded",
              metric(samples, "halfway_jobs_total", status="deadline_exceeded"))
    finally:
        check(daemon.stop() == 0, "late outcome: daemon exits 0")
        if daemon_support.failed:
            print("--- halfwayd stderr (late outcome) ---\n" + daemon.stderr()[-3000:])


def thread_niceness(pid):
    """{thread name: [nice, ...]} of a process, from /proc (field 19 of each task's stat)."""
    threads = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as file:
                stat = file.read()
        except FileNotFoundError:
            continue  # ended meanwhile
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        nice = int(stat[stat.rindex(")") + 2:].split()[16])
        threads.setdefault(name, []).append(nice)
    return threads


def check_priority(binary, default_scene):
    """--worker-nice: the render workers (threads halfway-w0, halfway-w1) run that much below
    the process's priority, llvmpipe's rasteriser threads and the I/O thread at the process's."""
    process_nice = os.getpriority(os.PRIO_PROCESS, 0)
    for flag, increment in (([], 10), (["--worker-nice=3"], 3), (["--worker-nice=0"], 0)):
        daemon = Daemon(binary, "--workers=2", *flag)
        try:
            status, headers, body = daemon.render(default_scene)
            check(status == 200 and body.startswith(PNG_SIGNATURE), f"{flag}: renders", status)
            threads = thread_niceness(daemon.process.pid)
            expected = min(process_nice + increment, 19)
            check(threads.get("halfway-w0") == [expected] and
                  threads.get("halfway-w1") == [expected],
                  f"{flag}: both workers at nice {expected}", threads)
            check(threads.get("halfwayd", [None])[0] == process_nice,
                  f"{flag}: the main thread keeps the process's nice {process_nice}", threads)
            rasterisers = [n for name, nices in threads.items() if name.startswith("llvmpipe")
                           for n in nices]
            check(all(n == process_nice for n in rasterisers),
                  f"{flag}: llvmpipe's threads keep the process's nice", threads)
        finally:
            check(daemon.stop() == 0, f"{flag}: exits 0")
    refused = subprocess.run([binary, "--port", "0", "--worker-nice=20"], capture_output=True,
                             text=True, timeout=60)
    check(refused.returncode != 0 and "--worker-nice" in refused.stderr,
          "--worker-nice=20 is refused at start-up", (refused.returncode, refused.stderr[-200:]))


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    with open(daemon_support.DEFAULT_SCENE_PATH) as file:
        default_scene = file.read()
    started = time.monotonic()
    check_priority(binary, default_scene)
    check_faults(binary, default_scene)
    check_outcome_after_deadline(binary, default_scene)
    check_watchdog(binary, default_scene)
    check_cancellation(binary)
    print(f"workers: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
