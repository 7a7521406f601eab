#!/usr/bin/python3
"""Three halfwayd replicas behind nginx running docker/nginx.conf, on loopback, as
docs/scaling.md describes them.

usage: check_scale_out.py HALFWAYD [REDIS_SERVER]

(a) Synchronous renders through nginx while one replica is killed with SIGKILL and restarted:
- with the committed retry policy (`proxy_next_upstream error timeout http_503 non_idempotent`
  on /v1/render) no request fails: each one in flight on the killed replica is sent to another
  (nginx's log shows the two upstreams) and answers 200; every image is byte-identical to the
  one a single replica rendered for the same scene before the load began; the restarted
  replica serves again once nginx's fail_timeout has passed.
- a client's X-Request-Id, or nginx's own when it sent none, reaches the replica: the same id
  in the answer, nginx's log and the replica's log.
- the control, the same file with that one line replaced by nginx's default policy
  (`proxy_next_upstream error timeout`, which /v1/jobs has): some requests fail (so the kill did
  hit work in flight), and every failure is a request nginx had sent to the killed replica
  before the kill (what was in flight there) and nothing else.

(b) Asynchronous jobs: redis-server (check_redis_jobs.RedisServer: append-only, appendfsync
always) and three replicas sharing it (--job-store, their own --instance,
--claim-after-ms=1000) behind the same nginx.conf:
- 300 jobs of 40 scenes posted through nginx by four clients are all acknowledged (202);
- one replica is SIGKILLed once its /readyz shows it rendering, and Redis is stopped (SIGTERM)
  with jobs still queued: /readyz of the live replicas is 503 naming the job store, POST
  /v1/jobs through nginx is 503 job_store_unavailable with Retry-After, and a synchronous
  /v1/render through nginx still answers the reference bytes;
- Redis restarted: readiness comes back, every acknowledged job ends done with an image
  byte-identical to a single replica's /v1/render of its scene, and the live replicas claimed
  the killed one's job (halfway_jobs_claimed_total >= 1).
"""

import http.client
import json
import os
import re
import shutil
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402 - the one check() and its counts
from daemon_support import check, wait_until  # noqa: E402
from check_redis_jobs import RedisServer, Resp  # noqa: E402
from scale_out_support import NGINX_CONF, Nginx, Replica  # noqa: E402

RENDER_RETRY = "proxy_next_upstream error timeout http_503 non_idempotent;"
SCENES = 8
CLIENTS = 6

def scene(index):
    """Tens of ms of llvmpipe each: long enough for a kill to find renders in flight."""
    return json.dumps({
        "image": {"width": 256, "height": 256, "samples": 2},
        "lights": [{"position": [1, 2, 3, 1], "ambient": [0.2, 0.2, 0.2, 1],
                    "diffuse": [0.3 + 0.08 * index, 0.5, 0.5, 1], "specular": [1, 1, 1, 1]}],
        "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1],
                               "specular": [1, 1, 1, 1], "shininess": 100}},
        "objects": [{"mesh": {"sphere": {"slices": 128, "stacks": 64}}, "material": "gold"}],
    }).encode()


def post(port, path, body, connection=None, timeout=60):
    """POST through a kept-alive connection (made anew after a failure); (status, body, conn)."""
    try:
        connection = connection or http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
        connection.request("POST", path, body=body, headers={"Content-Type": "application/json"})
        response = connection.getresponse()
        data = response.read()
        if response.getheader("Connection", "").lower() == "close":
            connection.close()
            connection = None
        return response.status, data, connection
    except (OSError, http.client.HTTPException) as error:
        if connection:
            connection.close()
        return None, str(error).encode(), None


def busy(replica):
    """The replica's busy workers by its /readyz (0 while it is not ready or not there)."""
    status, body, _ = get(replica.port, "/readyz")
    return json.loads(body)["report"]["busy_workers"] if status == 200 else 0


def get(port, path):
    status, _, data = request(port, "GET", path, timeout=10)
    return status, data, None


def request(port, method, path, body=None, timeout=30):
    """One request on its own connection: (status, {lowercase header: value}, body), or
    (None, {}, the error) when there is no answer."""
    try:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
        headers = {"Content-Type": "application/json"} if body is not None else {}
        connection.request(method, path, body=body, headers=headers)
        response = connection.getresponse()
        data = response.read()
        connection.close()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, data
    except (OSError, http.client.HTTPException) as error:
        return None, {}, str(error).encode()


def sync_load_with_a_kill(nginx, victim, restart_after=0.5, least=5.0, most=25.0):
    """CLIENTS threads render through nginx; the victim is SIGKILLed once it is busy and
    restarted restart_after seconds later; the load goes on for at least `least` seconds and
    until nginx has sent the restarted victim a request it answered (at most `most`). Returns
    (answers [(scene, status, body)], kill time, restart time), times as nginx's $msec."""
    answers = []
    lock = threading.Lock()
    stop = threading.Event()

    def client(number):
        connection = None
        index = number
        while not stop.is_set():
            status, body, connection = post(nginx.port, "/v1/render", scene(index % SCENES),
                                            connection)
            with lock:
                answers.append((index % SCENES, status, body))
            index += CLIENTS
        if connection:
            connection.close()

    threads = [threading.Thread(target=client, args=(n,)) for n in range(CLIENTS)]
    for thread in threads:
        thread.start()
    started = time.monotonic()
    # SIGKILL while the victim renders: nginx has requests in flight on it.
    while busy(victim) == 0 and time.monotonic() - started < 10:
        time.sleep(0.005)
    victim.kill()
    killed_at = time.time()
    time.sleep(restart_after)
    victim.start()
    restarted_at = time.time()
    while time.monotonic() - started < most:
        if time.monotonic() - started >= least and any(
                e["upstream"] == victim.address and e["status"] == "200" and
                float(e["time"]) > restarted_at for e in nginx.log_entries()):
            break
        time.sleep(0.2)
    stop.set()
    for thread in threads:
        thread.join(120)
    return answers, killed_at, restarted_at


def check_request_ids(nginx, replicas):
    """The client's X-Request-Id reaches the replica (which echoes it); without one, nginx's
    own id does, so nginx's log and the replica's name the request alike."""
    for sent in ("scale-out-7", None):
        connection = http.client.HTTPConnection("127.0.0.1", nginx.port, timeout=60)
        headers = {"Content-Type": "application/json"}
        if sent:
            headers["X-Request-Id"] = sent
        connection.request("POST", "/v1/render", body=scene(0), headers=headers)
        response = connection.getresponse()
        response.read()
        connection.close()
        echoed = response.getheader("X-Request-Id", "")
        time.sleep(0.1)
        logged = [e["id"] for e in nginx.log_entries()]
        replica_logs = "".join(r.stderr() for r in replicas)
        check(response.status == 200 and (echoed == sent if sent else
                                           re.fullmatch(r"[0-9a-f]{32}", echoed)) and
              echoed in logged and f"id={echoed}" in replica_logs,
              f"request id {'from the client' if sent else 'made by nginx'}: forwarded, echoed, "
              "and the same in nginx's log and the replica's", (response.status, echoed))


def check_images(answers, references, what):
    wrong = [(index, status) for index, status, body in answers
             if status == 200 and body != references[index]]
    check(not wrong, f"{what}: every image is byte-identical to a single replica's render of "
          "its scene", wrong[:5])


def check_sync_kill(binary, scratch):
    replicas = [Replica(binary, f"replica-{n}", ["--workers=1", "--result-cache-bytes=0"],
                        {"LP_NUM_THREADS": "1"}) for n in (1, 2, 3)]
    starters = [threading.Thread(target=r.start) for r in replicas]
    for thread in starters:
        thread.start()
    for thread in starters:
        thread.join()
    nginx = control = None
    try:
        for replica in replicas:
            if not check(replica.process and replica.process.poll() is None,
                         f"{replica.name} started"):
                return
        references = {}
        for index in range(SCENES):
            status, body, _ = post(replicas[0].port, "/v1/render", scene(index))
            check(status == 200, f"reference render {index} straight from replica-1", status)
            references[index] = body
        victim = replicas[1]
        ports = [r.port for r in replicas]

        # The committed policy: nothing fails.
        nginx = Nginx(ports, scratch, name="nginx-retry")
        check_request_ids(nginx, replicas)
        answers, killed_at, restarted_at = sync_load_with_a_kill(nginx, victim)
        failures = [(index, status, body[:200]) for index, status, body in answers
                    if status != 200]
        check(len(answers) >= 30, "retry on: the load ran", len(answers))
        check(not failures, "retry on: no request fails while a replica is killed and restarted",
              failures[:5])
        check_images(answers, references, "retry on")
        time.sleep(0.2)
        entries = [e for e in nginx.log_entries() if e["request"].startswith("POST /v1/render")]
        retried = [e for e in entries if e["upstream"].startswith(victim.address + ", ")]
        check(retried and all(e["status"] == "200" for e in retried),
              "retry on: requests nginx had sent to the killed replica were answered by another",
              (len(retried), [e["upstream_status"] for e in retried[:5]]))
        back = [e for e in entries if e["upstream"] == victim.address and e["status"] == "200"
                and float(e["time"]) > restarted_at]
        check(back, "retry on: the restarted replica serves again",
              (restarted_at, len(entries)))
        by_replica = {r.name: sum(1 for e in entries if e["upstream"].split(", ")[-1] ==
                                  r.address) for r in replicas}
        print(f"scale-out: retry on: {len(answers)} renders, 0 failed, {len(retried)} retried "
              f"off the killed replica, answered by {by_replica}")
        nginx.stop()
        nginx = None

        # The control: the same file with /v1/render under nginx's default policy (the one
        # /v1/jobs has): a request is retried only when it never reached a replica, so what
        # fails is exactly what was in flight on the killed one.
        with open(NGINX_CONF) as file:
            text = file.read()
        check(text.count(RENDER_RETRY) == 1, "nginx.conf: /v1/render's retry policy is there")
        control = Nginx(ports, scratch, text=text.replace(RENDER_RETRY, "proxy_next_upstream error timeout;"),
                        name="nginx-no-retry")
        time.sleep(1.0)  # the restarted victim settles
        answers, killed_at, _ = sync_load_with_a_kill(control, victim)
        failures = [a for a in answers if a[1] != 200]
        time.sleep(0.2)
        entries = [e for e in control.log_entries() if e["request"].startswith("POST /v1/render")]
        failed_entries = [e for e in entries if e["status"] != "200"]
        check(failures, "no retry once sent: the kill makes requests in flight on the replica fail",
              len(answers))
        # In flight: sent to the victim (its only upstream) and begun before the kill ($msec is
        # the end, $request_time its length; both in ms).
        in_flight = [e for e in failed_entries if e["upstream"] == victim.address and
                     float(e["time"]) - float(e["rt"]) <= killed_at + 0.002]
        check(len(failed_entries) == len(failures) and in_flight == failed_entries,
              "no retry once sent: every failed request was in flight on the killed replica at the kill",
              [(e["status"], e["upstream"], float(e["time"]) - float(e["rt"]) - killed_at)
               for e in failed_entries[:5]])
        check(all(status == 503 and json.loads(body).get("code") == "queue_full"
                  for _, status, body in failures),
              "no retry once sent: a failed request gets nginx's 503 queue_full problem document",
              [(s, b[:120]) for _, s, b in failures[:3]])
        check_images(answers, references, "no retry once sent")
        print(f"scale-out: no retry once sent: {len(answers)} renders, {len(failures)} failed, all in "
              f"flight on the killed replica")
    finally:
        for server in (nginx, control):
            if server:
                server.stop()
        for replica in replicas:
            replica.stop(30)
        if daemon_support.failed:
            for replica in replicas:
                print(f"--- {replica.name}\n{replica.stderr()[-1500:]}")


JOBS = 300
JOB_SCENES = 40
POSTERS = 4


def job_scene(index):
    """A few ms of llvmpipe each: 300 of them fit the test's time on two busy cores."""
    return json.dumps({
        "image": {"width": 160, "height": 120},
        "lights": [{"position": [1, 2, 3, 1], "ambient": [0.2, 0.2, 0.2, 1],
                    "diffuse": [0.2 + 0.015 * index, 0.5, 0.5, 1], "specular": [1, 1, 1, 1]}],
        "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1],
                               "specular": [1, 1, 1, 1], "shininess": 100}},
        "objects": [{"mesh": {"sphere": {"slices": 64, "stacks": 32}}, "material": "gold"}],
    }).encode()


def code_of(body):
    try:
        return json.loads(body).get("code")
    except ValueError:
        return None


def metric_sum(replicas, name):
    """An unlabelled counter summed over the replicas' /metrics."""
    total = 0.0
    for replica in replicas:
        status, _, body = request(replica.port, "GET", "/metrics")
        if status == 200:
            for line in body.decode().splitlines():
                if line.startswith(name + " "):
                    total += float(line.rsplit(" ", 1)[1])
    return total


def all_ready(replicas, status):
    return all(request(r.port, "GET", "/readyz")[0] == status for r in replicas)


def check_async_jobs(binary, redis_binary, scratch):
    """Part (b): 300 jobs through nginx to three replicas sharing Redis; one replica SIGKILLed
    while it renders, then Redis stopped and restarted with jobs still queued."""
    folder = os.path.join(scratch, "redis")
    os.makedirs(folder)
    redis = RedisServer(redis_binary, folder)  # append-only, appendfsync always
    replicas = [Replica(binary, f"jobs-replica-{n}", [
        "--workers=1", "--result-cache-bytes=0", f"--job-store={redis.url()}",
        f"--instance=jobs-replica-{n}", "--claim-after-ms=1000"], {"LP_NUM_THREADS": "1"})
        for n in (1, 2, 3)]
    nginx = store = None
    try:
        starters = [threading.Thread(target=r.start) for r in replicas]
        for thread in starters:
            thread.start()
        for thread in starters:
            thread.join()
        if not check(all(r.process and r.process.poll() is None for r in replicas) and
                     wait_until(lambda: all_ready(replicas, 200), 20),
                     "jobs: three replicas started and connected to Redis"):
            return
        # What every job's image must equal: a single replica's synchronous render.
        references = {}
        for index in range(JOB_SCENES):
            status, _, body = request(replicas[0].port, "POST", "/v1/render", job_scene(index))
            references[index] = body if status == 200 else None
        check(all(references.values()), "jobs: the reference renders straight from one replica")
        nginx = Nginx([r.port for r in replicas], scratch, name="nginx-jobs")
        victim, live = replicas[1], [replicas[0], replicas[2]]

        acknowledged = {}  # job id -> scene index
        refused = []
        lock = threading.Lock()

        def poster(number):
            for job in range(number, JOBS, POSTERS):
                status, _, body = request(nginx.port, "POST", "/v1/jobs",
                                          job_scene(job % JOB_SCENES))
                with lock:
                    if status == 202:
                        acknowledged[json.loads(body)["id"]] = job % JOB_SCENES
                    else:
                        refused.append((status, body[:160]))

        posted_at = time.monotonic()
        threads = [threading.Thread(target=poster, args=(n,)) for n in range(POSTERS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(120)
        posting_s = time.monotonic() - posted_at
        check(len(acknowledged) == JOBS and not refused,
              f"jobs: all {JOBS} posted through nginx are acknowledged (202)",
              (len(acknowledged), refused[:5]))

        # SIGKILL while the victim renders: its job is in its pending list, for another to claim.
        check(wait_until(lambda: busy(victim) > 0, 20, 0.005), "jobs: the victim renders a job")
        victim.kill()
        store = Resp(redis.port)
        queued = store.command("XLEN", "halfway:jobs")
        store.close()
        store = None
        check(queued > 1, "jobs: Redis stops with jobs still queued", queued)

        # Redis stopped: the documented behaviour, through nginx.
        redis.stop()
        check(wait_until(lambda: all_ready(live, 503), 10),
              "jobs: /readyz of every live replica is 503 while Redis is down")
        status, _, body = request(live[0].port, "GET", "/readyz")
        detail = json.loads(body).get("detail", "") if status == 503 else ""
        check("job store" in detail and redis.url() in detail,
              "jobs: /readyz names the job store", body[:200])
        status, headers, body = request(nginx.port, "POST", "/v1/jobs", job_scene(0))
        check(status == 503 and code_of(body) == "job_store_unavailable" and
              headers.get("retry-after") == "1",
              "jobs: POST /v1/jobs through nginx is 503 job_store_unavailable with Retry-After",
              (status, headers.get("retry-after"), body[:200]))
        renders = [request(nginx.port, "POST", "/v1/render", job_scene(i)) for i in range(6)]
        check(all(r[0] == 200 and r[2] == references[i] for i, r in enumerate(renders)),
              "jobs: synchronous renders through nginx answer the reference bytes while Redis "
              "is down", [r[0] for r in renders])
        redis.start()
        check(wait_until(lambda: all_ready(live, 200), 20),
              "jobs: readiness is back once Redis is")

        # Every acknowledged job ends done, with its scene's reference image.
        pending = set(acknowledged)
        outcomes = {}
        deadline = time.monotonic() + 60
        while pending and time.monotonic() < deadline:
            for job_id in list(pending):
                status, _, body = request(nginx.port, "GET", f"/v1/jobs/{job_id}")
                state = json.loads(body).get("status") if status == 200 else status
                if state not in ("queued", "running"):
                    outcomes[job_id] = state
                    pending.discard(job_id)
            time.sleep(0.2)
        not_done = [(job_id[:8], outcomes.get(job_id, "still pending"))
                    for job_id in acknowledged if outcomes.get(job_id) != "done"]
        check(not not_done, "jobs: every acknowledged job completes (none lost to the kill or to "
              "the Redis restart)", (len(not_done), not_done[:5]))
        wrong = []
        for job_id, index in acknowledged.items():
            if outcomes.get(job_id) == "done":
                status, _, image = request(nginx.port, "GET", f"/v1/jobs/{job_id}/image")
                if status != 200 or image != references[index]:
                    wrong.append((job_id[:8], status))
        check(not wrong, "jobs: each image is byte-identical to a single replica's render of its "
              "scene", (len(wrong), wrong[:5]))
        claimed = metric_sum(live, "halfway_jobs_claimed_total")
        check(claimed >= 1, "jobs: the killed replica's job was claimed by a live one", claimed)
        print(f"scale-out: jobs: {len(acknowledged)} acknowledged in {posting_s:.1f} s, {queued} "
              f"still queued when Redis stopped, "
              f"{sum(1 for o in outcomes.values() if o == 'done')} done, {int(claimed)} claimed")
    finally:
        if store:
            store.close()
        if nginx:
            nginx.stop()
        for replica in replicas:
            replica.stop(30)
        redis.stop()
        if daemon_support.failed:
            for replica in replicas:
                print(f"--- {replica.name}\n{replica.stderr()[-1500:]}")


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    redis_binary = sys.argv[2] if len(sys.argv) > 2 else shutil.which("redis-server")
    if not redis_binary or not os.access(redis_binary, os.X_OK):
        print(f"FAIL: no redis-server at {redis_binary!r} (Debian package redis-server)")
        return 1
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        check_sync_kill(sys.argv[1], scratch)
        part_a = time.monotonic() - started
        check_async_jobs(sys.argv[1], redis_binary, scratch)
    print(f"scale-out: part (a) {part_a:.1f} s, part (b) {time.monotonic() - started - part_a:.1f} s")
    print(f"scale-out: {daemon_support.passed} passed, {daemon_support.failed} failed ({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
