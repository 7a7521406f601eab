#!/usr/bin/python3
"""SIGTERM as an operator sends it: queued /v1/jobs jobs that no worker has taken are cancelled
(their status says so) instead of rendered for nobody, the running job finishes within the
drain, and the daemon exits 0.

usage: check_shutdown.py HALFWAYD
"""

import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, busy_workers, check, post_job, slow_scene, wait_until  # noqa: E402


def main():
    started = time.monotonic()
    daemon = Daemon(sys.argv[1], "--workers=1")
    running = post_job(daemon, slow_scene(1024, 1000, 0.9))[2]["id"]
    check(wait_until(lambda: busy_workers(daemon) == 1, 20), "shutdown: the first job runs")
    queued = [post_job(daemon, slow_scene(1024, 1000, red))[2]["id"] for red in (0.8, 0.7, 0.6)]
    # Connections opened (and used once) before the signal: the listener closes at SIGTERM,
    # open connections are still answered, each answer then ending its connection.
    probes = []
    for _ in queued + [running]:
        connection = daemon.connection(60)
        connection.request("GET", "/healthz")
        connection.getresponse().read()
        probes.append(connection)
    daemon.process.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    for job_id, connection in zip(queued, probes):
        connection.request("GET", f"/v1/jobs/{job_id}")
        response = connection.getresponse()
        status = json.loads(response.read()).get("status")
        check(response.status == 200 and status == "cancelled",
              f"shutdown: queued job {job_id[:8]} is cancelled", (response.status, status))
    code = daemon.process.wait(120)
    check(code == 0, "shutdown: the daemon exits 0 after the drain", code)
    log = daemon.stderr()
    check("cancelled 3 queued job(s)" in log, "shutdown: the log says how many were cancelled")
    check("drained, exiting" in log, "shutdown: the drain ended before the exit")
    print(f"shutdown: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    if daemon_support.failed:
        print(log[-3000:])
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
