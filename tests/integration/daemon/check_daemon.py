#!/usr/bin/python3
"""The daemon as its clients see it: halfwayd on an ephemeral port, over plain HTTP.

usage: check_daemon.py HALFWAYD HALFWAY [AREA...]

Starts build/server/halfwayd --port 0 (several times, with different limits), reads the
"listening on http://ADDR:PORT" line and checks every endpoint and status of the daemon slice
(docs/daemon.md). The checks live by area, one module each in this folder:

  api      /healthz, /readyz, /v1/info, the scene schema, POST /v1/render with Accept
           negotiation, ETag and If-None-Match, Server-Timing, the problem documents, keep-alive,
           Expect: 100-continue, concurrent clients against `halfway render` bytes, start-up
           failures, --help and the request log
  metrics  /metrics parsed line by line, counters moved by exactly what the test did,
           histograms cumulative, the process_* figures
  routes   /v1/openapi.json against the route table, --static (path traversal and symlinks
           refused) and CORS
  render   JPEG and WebP (decoded by Pillow, python3-pil), the Halfway-Error header, the result
           cache, single flight and the geometry caches
  jobs     /v1/jobs and the job store's retention
  limits   the body limit, queue_full with Retry-After, SIGTERM with a job in flight, deadlines,
           disconnects, the canary and worker restarts

Every area by default, in one order, the checks that need no flag of their own sharing one
daemon (one start: under the sanitizers a start costs seconds); naming AREAs runs only those.
Standard library, and the Prometheus client library's strict exposition parser (Debian's
python3-prometheus-client).
"""

import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import api  # noqa: E402
import daemon_support as support  # noqa: E402
import jobs  # noqa: E402
import limits  # noqa: E402
import metrics  # noqa: E402
import render  # noqa: E402
import routes  # noqa: E402
from daemon_support import DEFAULT_SCENE_PATH, Daemon, check  # noqa: E402

AREAS = ("api", "metrics", "routes", "render", "jobs", "limits")
SHARED_DAEMON_AREAS = {"api", "metrics", "routes", "render"}


def check_on_shared_daemon(daemon, halfway, default_scene, scratch, areas):
    """The checks that need no flag of their own, against one daemon, in this order: the metrics
    check counts what the requests before it did, and the log check reads all of them."""
    if "api" in areas:
        api.check_basics(daemon, halfway, default_scene, scratch)
    if "metrics" in areas:
        if "api" not in areas:
            # The metrics check counts the default scene's program as cached, as api's renders
            # leave it.
            daemon.render(default_scene)
        metrics.check_metrics(daemon, default_scene)
    if "routes" in areas:
        routes.check_openapi(daemon, default_scene)
    if "api" in areas:
        api.check_defaults_and_start_up(daemon, default_scene)
    if "render" in areas:
        render.check_lossy_formats(daemon, default_scene)
        render.check_shading_error_header(daemon, default_scene)


def check_on_own_daemons(binary, halfway, default_scene, scratch, areas):
    """The checks that start the daemons they need, each with its own flags."""
    if "limits" in areas:
        limits.check_body_limit_and_workers(binary, halfway, default_scene, scratch)
    if "routes" in areas:
        routes.check_static(binary, default_scene, scratch)
        routes.check_cors(binary, default_scene)
    if "jobs" in areas:
        jobs.check_jobs(binary, halfway, default_scene, scratch)
        jobs.check_retention(binary, halfway, scratch)
    if "limits" in areas:
        limits.check_deadlines_and_disconnect(binary, halfway, default_scene, scratch)
        limits.check_canary_and_restart(binary, halfway, default_scene, scratch)
    if "render" in areas:
        render.check_result_cache(binary, halfway, default_scene, scratch)
        render.check_single_flight(binary, halfway, scratch)
        render.check_geometry_caches(binary, halfway, scratch)


def main():
    if len(sys.argv) < 3 or not set(sys.argv[3:]) <= set(AREAS):
        print(__doc__)
        return 2
    binary, halfway = sys.argv[1], sys.argv[2]
    areas = set(sys.argv[3:]) or set(AREAS)
    with open(DEFAULT_SCENE_PATH) as file:
        default_scene = file.read()
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        if areas & SHARED_DAEMON_AREAS:
            daemon = Daemon(binary, "--workers=1")
            try:
                check_on_shared_daemon(daemon, halfway, default_scene, scratch, areas)
            finally:
                check(daemon.stop() == 0, "daemon exits 0 on SIGTERM")
                if support.failed:
                    print("--- halfwayd stderr ---\n" + daemon.stderr()[-4000:])
        check_on_own_daemons(binary, halfway, default_scene, scratch, areas)
    if "limits" in areas:
        limits.check_queue_full_and_drain(binary)
    print(f"daemon: {support.passed} passed, {support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
