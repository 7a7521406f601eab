#!/usr/bin/python3
"""The shared job store (--job-store redis://...) as clients of two replicas see it.

usage: check_redis_jobs.py HALFWAYD [REDIS_SERVER]

Starts Debian's redis-server itself on a free loopback port (append-only file in a temporary
folder, so a restart keeps its data) and replicas A and B on port 0 sharing it:
- a job posted on A is read on B: status, image (the bytes and ETag of a direct /v1/render of
  the same scene), 304, HEAD; DELETE of an ended job on B is 404 on A;
- DELETE on one replica cancels a job running on the other (its worker is free within a
  second, the render stopped);
- the replica rendering a job is SIGKILLed mid-render: the other claims the job after
  --claim-after-ms and finishes it, with the image of a direct render (halfway_jobs_claimed_total);
- a job whose renderer dies every time (--inject-hang-every=1 --abort-on-hang, in its own
  database) fails with render_failed after --max-deliveries instead of looping;
- the stream's bounds: --job-stream-max-length and --job-stream-max-bytes answer 503
  queue_full with Retry-After;
- redis-server stopped: /readyz 503 with the reason, POST and GET /v1/jobs 503
  job_store_unavailable with Retry-After, /v1/render still 200, the reconnect logged at most
  about once a second; restarted: readiness comes back and the jobs acknowledged before the
  stop complete.
Standard library only; reuses daemon_support.py's helpers.
"""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import (Daemon, check, metric, post_job, problem, scrape,  # noqa: E402
                          wait_until)

CLAIM_AFTER_MS = 1000
MAX_DELIVERIES = 2


def free_port():
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class RedisError(Exception):
    pass


class Resp:
    """A minimal RESP2 client: enough to look at what the daemons wrote."""

    def __init__(self, port, database=0):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.buffer = b""
        if database:
            self.command("SELECT", database)

    def command(self, *args):
        parts = [f"*{len(args)}\r\n".encode()]
        for arg in args:
            data = arg if isinstance(arg, bytes) else str(arg).encode()
            parts.append(f"${len(data)}\r\n".encode() + data + b"\r\n")
        self.sock.sendall(b"".join(parts))
        return self._reply()

    def _line(self):
        while b"\r\n" not in self.buffer:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise RedisError("connection closed")
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\r\n", 1)
        return line

    def _exactly(self, count):
        while len(self.buffer) < count + 2:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise RedisError("connection closed")
            self.buffer += chunk
        data, self.buffer = self.buffer[:count], self.buffer[count + 2:]
        return data

    def _reply(self):
        line = self._line()
        kind, rest = line[:1], line[1:]
        if kind == b"+":
            return rest.decode()
        if kind == b"-":
            raise RedisError(rest.decode())
        if kind == b":":
            return int(rest)
        if kind == b"$":
            size = int(rest)
            return None if size < 0 else self._exactly(size)
        if kind == b"*":
            size = int(rest)
            return None if size < 0 else [self._reply() for _ in range(size)]
        raise RedisError(f"unexpected reply {line[:40]!r}")

    def close(self):
        self.sock.close()


class RedisServer:
    def __init__(self, binary, folder):
        self.binary = binary
        self.folder = folder
        self.port = free_port()
        self.process = None
        self.log = open(os.path.join(folder, "redis.log"), "ab")
        self.start()

    def start(self):
        # Every write is in the append-only file before it is answered, so a stop loses nothing
        # that was acknowledged.
        self.process = subprocess.Popen(
            [self.binary, "--port", str(self.port), "--bind", "127.0.0.1", "--dir", self.folder,
             "--save", "", "--appendonly", "yes", "--appendfsync", "always",
             "--daemonize", "no", "--protected-mode", "yes"],
            stdout=self.log, stderr=self.log)
        if not wait_until(self.answers, 10, 0.05):
            raise RuntimeError("redis-server did not start")

    def answers(self):
        try:
            client = Resp(self.port)
            try:
                return client.command("PING") == "PONG"
            finally:
                client.close()
        except (OSError, RedisError):
            return False

    def stop(self):
        if self.process and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def url(self, database=0):
        return f"redis://127.0.0.1:{self.port}/{database}"


def replica(binary, redis, name, *extra, database=0):
    return Daemon(binary, "--workers=1", f"--job-store={redis.url(database)}",
                  f"--instance={name}", f"--claim-after-ms={CLAIM_AFTER_MS}",
                  f"--max-deliveries={MAX_DELIVERIES}", *extra)


def wait_ready(daemon, what):
    """A replica is not ready until its consumer has connected to Redis (/v1/jobs is 503
    job_store_unavailable until then)."""
    check(wait_until(lambda: daemon.request("GET", "/readyz")[0] == 200, 15, 0.05),
          f"{what}: ready once connected to Redis")


def job_status(daemon, job_id):
    status, _, body = daemon.request("GET", f"/v1/jobs/{job_id}")
    if status != 200:
        return {"http_status": status}
    return json.loads(body)


def wait_done(daemon, job_id, timeout):
    deadline = time.monotonic() + timeout
    document = {}
    while time.monotonic() < deadline:
        document = job_status(daemon, job_id)
        if document.get("status") not in ("queued", "running", None):
            return document
        time.sleep(0.05)
    return document


def busy(daemon):
    status, _, body = daemon.request("GET", "/readyz")
    if status != 200:
        return None
    return json.loads(body)["report"]["busy_workers"]


def holder_of(replicas, timeout=20):
    """The replica whose worker is busy (the one rendering the only job), or None."""
    found = [None]

    def look():
        for daemon in replicas:
            if busy(daemon) == 1:
                found[0] = daemon
                return True
        return False

    wait_until(look, timeout, 0.01)
    return found[0]


def moderately_slow_scene(light_red):
    """About a second on llvmpipe on 2 cores: 1 M triangles at 2048 x 2048, 4 samples."""
    return daemon_support.slow_scene(slices=1024, stacks=512, light_red=light_red)


def check_cross_replica_reads(a, b):
    scene = daemon_support.scene_with(160, 120, 1, light_red=0.3)
    status, headers, expected = a.render(scene)
    check(status == 200, "reads: a direct /v1/render", status)
    render_etag = headers.get("etag")
    status, headers, document = post_job(a, scene)
    check(status == 202 and headers.get("location") == f"/v1/jobs/{document.get('id')}",
          "reads: POST on A is 202 with its Location", status)
    job_id = document.get("id", "")
    finished = wait_done(b, job_id, 30)
    check(finished.get("status") == "done", "reads: B sees the job posted on A done", finished)
    for field in ("queue_ms", "render_ms", "encode_ms"):
        check(isinstance(finished.get(field), (int, float)), f"reads: B's status has {field}",
              finished)
    check(finished.get("image") == f"/v1/jobs/{job_id}/image" and
          finished.get("media_type") == "image/png", "reads: B's status links the image", finished)
    status, headers, body = b.request("GET", f"/v1/jobs/{job_id}/image")
    check(status == 200 and body == expected, "reads: B's image is A's direct render", status)
    check(headers.get("etag") == render_etag, "reads: B's image carries the render's ETag",
          f"{headers.get('etag')} {render_etag}")
    status, headers, body = b.request("GET", f"/v1/jobs/{job_id}/image",
                                      headers={"If-None-Match": render_etag})
    check(status == 304 and body == b"" and headers.get("etag") == render_etag,
          "reads: If-None-Match on B is 304", status)
    status, headers, body = b.request("HEAD", f"/v1/jobs/{job_id}/image")
    check(status == 200 and body == b"" and headers.get("content-length") == str(len(expected)),
          "reads: HEAD of the image on B", (status, headers.get("content-length")))
    status, _, body = b.request("HEAD", f"/v1/jobs/{job_id}")
    check(status == 200 and body == b"", "reads: HEAD of the status on B", status)
    problem(*b.request("GET", "/v1/jobs/0123456789abcdef0123456789abcdef"), 404, "not_found",
            "reads: an unknown id on B")
    problem(*b.request("GET", "/v1/jobs/not-an-id/image"), 404, "not_found",
            "reads: a malformed id on B")
    check(b.request("DELETE", f"/v1/jobs/{job_id}")[0] == 204, "reads: DELETE on B is 204")
    problem(*a.request("GET", f"/v1/jobs/{job_id}"), 404, "not_found",
            "reads: the job deleted on B is gone on A")


def check_cancel_across(a, b):
    before = {daemon: scrape(daemon, "cancel before") for daemon in (a, b)}
    job_id = post_job(a, moderately_slow_scene(0.4))[2].get("id", "")
    holder = holder_of((a, b))
    check(holder is not None, "cancel: a replica renders the job")
    if holder is None:
        return
    other = b if holder is a else a
    time.sleep(0.2)
    deleted_at = time.monotonic()
    check(other.request("DELETE", f"/v1/jobs/{job_id}")[0] == 204,
          "cancel: DELETE on the replica that does not hold the job")
    freed = wait_until(lambda: busy(holder) == 0, 10, 0.01)
    latency = time.monotonic() - deleted_at
    print(f"cancel: the holder's worker was free {latency * 1000:.0f} ms after the DELETE "
          f"on the other replica")
    # The heartbeat (100 ms) plus a draw batch; the first render of a mesh on a worker also
    # builds its geometry, which no cancellation interrupts (about a second for 1 M triangles).
    check(freed and latency < 5, "cancel: the holder stops the render within 5 s", latency)
    for daemon in (a, b):
        check(job_status(daemon, job_id).get("status") == "cancelled",
              "cancel: both replicas say cancelled")
    after = scrape(holder, "cancel after")
    check(metric(after, "halfway_renders_stopped_total") -
          metric(before[holder], "halfway_renders_stopped_total") == 1,
          "cancel: the holder stopped its render part-way (halfway_renders_stopped_total)")


def check_claim_after_kill(binary, redis, a, b):
    """Returns the replicas left running (the killed one replaced)."""
    scene = moderately_slow_scene(0.55)
    job_id = post_job(a, scene)[2].get("id", "")
    holder = holder_of((a, b))
    check(holder is not None, "claim: a replica renders the job")
    if holder is None:
        return a, b
    other = b if holder is a else a
    time.sleep(0.1)
    holder.process.kill()
    holder.process.wait()
    killed_at = time.monotonic()
    finished = wait_done(other, job_id, 30)
    took = time.monotonic() - killed_at
    print(f"claim: the job was finished by the other replica {took:.2f} s after the SIGKILL "
          f"(--claim-after-ms={CLAIM_AFTER_MS})")
    check(finished.get("status") == "done", "claim: the job of the killed replica is done",
          finished)
    check(took >= CLAIM_AFTER_MS / 1000 - 0.2, "claim: not claimed before --claim-after-ms", took)
    samples = scrape(other, "claim")
    check(metric(samples, "halfway_jobs_claimed_total") == 1,
          "claim: halfway_jobs_claimed_total counts the claim",
          metric(samples, "halfway_jobs_claimed_total"))
    status, _, image = other.request("GET", f"/v1/jobs/{job_id}/image")
    status_direct, _, direct = other.render(scene)
    check(status == 200 and status_direct == 200 and image == direct,
          "claim: the claimed job's image is a direct render's", (status, status_direct))
    name = "A2" if holder is a else "B2"
    replacement = replica(binary, redis, name, "--job-stream-max-length=6" if holder is a else
                          "--job-stream-max-bytes=600")
    wait_ready(replacement, "claim: the replacement")
    return (replacement, other) if holder is a else (other, replacement)


def check_max_deliveries(binary, redis):
    """Every render hangs and ends its process (--abort-on-hang): the job fails after
    --max-deliveries deliveries instead of looping. In database 1, apart from A and B."""
    poison = ["--inject-hang-every=1", "--abort-on-hang", "--render-timeout-ms=300"]
    first = replica(binary, redis, "P1", *poison, database=1)
    wait_ready(first, "deliveries")
    job_id = post_job(first, daemon_support.scene_with(64, 64))[2].get("id", "")
    check(len(job_id) == 32, "deliveries: the job is accepted", job_id)
    store = Resp(redis.port, 1)
    current = first
    starts = 1
    exits = []

    def failed():
        return store.command("HGET", f"halfway:job:{job_id}", "status") == b"failed"

    try:
        while starts <= MAX_DELIVERIES + 2:
            wait_until(lambda: current.process.poll() is not None or failed(), 15, 0.05)
            if failed() or current.process.poll() is None:
                break
            exits.append(current.process.returncode)
            starts += 1
            current = replica(binary, redis, f"P{starts}", *poison, database=1)
        ended = wait_until(lambda: store.command("HGET", f"halfway:job:{job_id}", "status") ==
                           b"failed", 10, 0.05)
        check(ended, "deliveries: the job ends failed")
        check(exits[:MAX_DELIVERIES] == [4] * MAX_DELIVERIES,
              "deliveries: each delivery ended its replica (exit status 4)", exits)
        alive = current.process.poll() is None
        check(alive, "deliveries: the replica that failed the job instead of rendering it lives")
        if alive:
            document = job_status(current, job_id)
            check(document.get("status") == "failed" and
                  document.get("error", {}).get("code") == "render_failed" and
                  "--max-deliveries" in document.get("error", {}).get("detail", ""),
                  "deliveries: failed with render_failed naming --max-deliveries", document)
            problem(*current.request("GET", f"/v1/jobs/{job_id}/image"), 500, "render_failed",
                    "deliveries: its image")
            samples = scrape(current, "deliveries")
            check(metric(samples, "halfway_jobs_deliveries_exhausted_total") == 1,
                  "deliveries: halfway_jobs_deliveries_exhausted_total")
        deliveries = int(store.command("HGET", f"halfway:job:{job_id}", "deliveries") or 0)
        check(deliveries == MAX_DELIVERIES + 1 and starts == MAX_DELIVERIES + 1,
              "deliveries: rendered --max-deliveries times, failed at the next",
              (deliveries, starts))
        check(store.command("XLEN", "halfway:jobs") == 0,
              "deliveries: the failed job left the stream")
    finally:
        store.close()
        current.stop(10)


def check_stream_bounds(a, b, redis):
    store = Resp(redis.port)
    scene = moderately_slow_scene(0.65)
    ids = []
    try:
        # B takes at most 600 bytes of scenes: one of these alone (a lone job always fits).
        first = post_job(b, scene)
        check(first[0] == 202, "bounds: the first job through B", first[0])
        ids.append(first[2].get("id"))
        refused = None
        for _ in range(3):
            status, headers, body = b.request("POST", "/v1/jobs", scene.encode(),
                                              {"Content-Type": "application/json"})
            if status != 202:
                refused = (status, headers, body)
                break
            ids.append(json.loads(body)["id"])
        check(refused is not None, "bounds: --job-stream-max-bytes refuses a job")
        if refused:
            document = problem(*refused, 503, "queue_full", "bounds: past --job-stream-max-bytes")
            check("--job-stream-max-bytes" in document.get("detail", ""),
                  "bounds: the detail names the flag", document.get("detail"))
            check(refused[1].get("retry-after") == "1", "bounds: Retry-After")
        # A takes at most 6 jobs in the stream (queued or running, over both replicas).
        refused = None
        for _ in range(8):
            status, headers, body = a.request("POST", "/v1/jobs", scene.encode(),
                                              {"Content-Type": "application/json"})
            if status != 202:
                refused = (status, headers, body)
                break
            ids.append(json.loads(body)["id"])
        check(refused is not None and len(ids) == 6,
              "bounds: --job-stream-max-length=6 refuses the 7th job", len(ids))
        if refused:
            document = problem(*refused, 503, "queue_full", "bounds: past --job-stream-max-length")
            check("--job-stream-max-length=6" in document.get("detail", ""),
                  "bounds: the detail names the flag", document.get("detail"))
            check(refused[1].get("retry-after") == "1", "bounds: Retry-After")
    finally:
        for job_id in ids:
            a.request("DELETE", f"/v1/jobs/{job_id}")
    check(wait_until(lambda: store.command("XLEN", "halfway:jobs") == 0, 10),
          "bounds: cancelled jobs leave the stream")
    check(int(store.command("GET", "halfway:jobs:bytes") or 0) == 0,
          "bounds: the stream's byte count is back to 0",
          store.command("GET", "halfway:jobs:bytes"))
    check(wait_until(lambda: busy(a) == 0 and busy(b) == 0, 10), "bounds: both workers free")
    store.close()


def check_redis_down(a, b, redis):
    # Acknowledged before the stop: one running, one waiting.
    scene = moderately_slow_scene(0.75)
    quick = daemon_support.scene_with(96, 64, 1, light_red=0.9)
    running = [post_job(a, scene)[2].get("id", "") for _ in range(2)]
    check(wait_until(lambda: busy(a) == 1 and busy(b) == 1, 20, 0.01),
          "down: both replicas render one job each")
    waiting = [post_job(a, quick)[2].get("id", "") for _ in range(3)]
    log_mark = len(a.stderr())
    redis.stop()
    stopped_at = time.monotonic()

    check(wait_until(lambda: a.request("GET", "/readyz")[0] == 503, 5, 0.05),
          "down: /readyz turns 503")
    status, headers, body = a.request("GET", "/readyz")
    document = problem(status, headers, body, 503, "not_ready", "down: /readyz")
    check("cannot be reached" in document.get("detail", "") and
          redis.url() in document.get("detail", ""),
          "down: /readyz says the job store cannot be reached", document.get("detail"))
    status, headers, body = a.request("POST", "/v1/jobs", quick.encode(),
                                      {"Content-Type": "application/json"})
    problem(status, headers, body, 503, "job_store_unavailable", "down: POST /v1/jobs")
    check(headers.get("retry-after") == "1", "down: POST carries Retry-After")
    problem(*b.request("GET", f"/v1/jobs/{running[0]}"), 503, "job_store_unavailable",
            "down: GET /v1/jobs/{id}")
    problem(*b.request("GET", f"/v1/jobs/{running[0]}/image"), 503, "job_store_unavailable",
            "down: GET /v1/jobs/{id}/image")
    problem(*b.request("DELETE", f"/v1/jobs/{running[0]}"), 503, "job_store_unavailable",
            "down: DELETE /v1/jobs/{id}")
    status, _, image = a.render(quick)
    check(status == 200 and image.startswith(daemon_support.PNG_SIGNATURE),
          "down: /v1/render still renders", status)
    time.sleep(max(0.0, 3 - (time.monotonic() - stopped_at)))
    down_for = time.monotonic() - stopped_at
    lines = [line for line in a.stderr()[log_mark:].splitlines() if "job store" in line]
    print(f"down: {len(lines)} job store log lines from A in {down_for:.1f} s down")
    check(1 <= len(lines) <= down_for + 3, "down: the reconnect logs at most about once a second",
          lines[-5:])

    redis.start()
    restarted_at = time.monotonic()
    back = wait_until(lambda: a.request("GET", "/readyz")[0] == 200 and
                      b.request("GET", "/readyz")[0] == 200, 10, 0.05)
    print(f"down: both replicas ready {time.monotonic() - restarted_at:.2f} s after the restart")
    check(back, "down: readiness comes back after the restart")
    for job_id in running + waiting:
        document = wait_done(a, job_id, 30)
        check(document.get("status") == "done",
              "down: a job acknowledged before the stop completes after it", document)


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    redis_binary = sys.argv[2] if len(sys.argv) > 2 else shutil.which("redis-server")
    if not redis_binary or not os.access(redis_binary, os.X_OK):
        print(f"FAIL: no redis-server at {redis_binary!r} (Debian package redis-server)")
        return 1
    started = time.monotonic()
    folder = tempfile.mkdtemp(prefix="halfway-redis-")
    redis = RedisServer(redis_binary, folder)
    daemons = []
    try:
        a = replica(binary, redis, "A", "--job-stream-max-length=6")
        b = replica(binary, redis, "B", "--job-stream-max-bytes=600")
        daemons += [a, b]
        wait_ready(a, "A")
        wait_ready(b, "B")
        check_cross_replica_reads(a, b)
        check_cancel_across(a, b)
        a, b = check_claim_after_kill(binary, redis, a, b)
        daemons += [a, b]
        check_stream_bounds(a, b, redis)
        check_max_deliveries(binary, redis)
        check_redis_down(a, b, redis)
    finally:
        for daemon in daemons:
            if daemon.process.poll() is None:
                daemon.stop(15)
        redis.stop()
        shutil.rmtree(folder, ignore_errors=True)
    print(f"check_redis_jobs: {daemon_support.passed} passed, {daemon_support.failed} failed in "
          f"{time.monotonic() - started:.1f} s")
    return 0 if daemon_support.failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
