#!/usr/bin/python3
"""What the shared job store costs Redis per job: round trips (commands) and bytes.

usage: bench/redis_job_cost.py [--halfwayd build/server/halfwayd] [--jobs 200] [--idle 5]
                               [--width 256 --height 256]

Starts redis-server on a free loopback port and one replica (--job-store), then
1. idles for --idle seconds and reads Redis's counters: what an idle replica costs (its
   consumer's blocking read every 100 ms, the once-a-second gauges);
2. posts --jobs jobs (a sphere of --width x --height, each with its own light so no two are the
   same), polls each one's status until done (counting the polls), fetches each image once;
3. reads INFO commandstats and INFO stats again (CONFIG RESETSTAT before each phase) and prints
   per job: calls by command, total calls, bytes into and out of Redis, with the idle rate over
   the same time subtracted.
Standard library only; reuses tests/integration/check_redis_jobs.py's RESP client.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import daemon_support  # noqa: E402
from check_redis_jobs import RedisServer, Resp, replica  # noqa: E402


def counters(client):
    stats = {}
    for line in client.command("INFO", "commandstats").decode().splitlines():
        if line.startswith("cmdstat_"):
            name, rest = line[len("cmdstat_"):].split(":", 1)
            fields = dict(item.split("=") for item in rest.split(","))
            stats[name] = int(fields["calls"])
    info = {}
    for line in client.command("INFO", "stats").decode().splitlines():
        if ":" in line:
            key, value = line.split(":", 1)
            info[key] = value
    return stats, int(info["total_net_input_bytes"]), int(info["total_net_output_bytes"])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--halfwayd", default=os.path.join(ROOT, "build", "server", "halfwayd"))
    parser.add_argument("--redis-server", default=shutil.which("redis-server"))
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--width", type=int, default=256)
    parser.add_argument("--height", type=int, default=256)
    parser.add_argument("--idle", type=float, default=5.0)
    args = parser.parse_args()

    folder = tempfile.mkdtemp(prefix="halfway-redis-cost-")
    redis = RedisServer(args.redis_server, folder)
    daemon = replica(args.halfwayd, redis, "cost", "--workers=2")
    client = Resp(redis.port)
    try:
        daemon_support.wait_until(lambda: daemon.request("GET", "/readyz")[0] == 200, 10)
        client.command("CONFIG", "RESETSTAT")
        time.sleep(args.idle)
        idle_calls, idle_in, idle_out = counters(client)
        # The two INFO calls and the RESETSTAT are this script's own.
        idle_calls.pop("info", None)
        idle_calls.pop("config|resetstat", None)

        client.command("CONFIG", "RESETSTAT")
        started = time.monotonic()
        ids = []
        image_bytes = 0
        polls = 0
        for i in range(args.jobs):
            scene = daemon_support.scene_with(args.width, args.height, 1,
                                            light_red=0.2 + 0.6 * i / max(1, args.jobs))
            status, _, document = daemon_support.post_job(daemon, scene)
            if status != 202:
                raise RuntimeError(f"POST {status}: {document}")
            ids.append(document["id"])
        for job_id in ids:
            while True:
                polls += 1
                status, _, body = daemon.request("GET", f"/v1/jobs/{job_id}")
                if json.loads(body)["status"] not in ("queued", "running"):
                    break
                time.sleep(0.01)
            status, _, image = daemon.request("GET", f"/v1/jobs/{job_id}/image")
            if status != 200:
                raise RuntimeError(f"image {status}")
            image_bytes += len(image)
        elapsed = time.monotonic() - started
        calls, bytes_in, bytes_out = counters(client)
        calls.pop("info", None)
        calls.pop("config|resetstat", None)
    finally:
        client.close()
        daemon.stop(30)
        redis.stop()
        shutil.rmtree(folder, ignore_errors=True)

    scale = elapsed / args.idle
    jobs = args.jobs
    print(f"{jobs} jobs of {args.width}x{args.height} in {elapsed:.1f} s; {polls} status polls "
          f"({polls / jobs:.1f} a job); mean image {image_bytes / jobs:.0f} bytes")
    print(f"idle replica: {sum(idle_calls.values()) / args.idle:.1f} calls/s, "
          f"{idle_in / args.idle:.0f} B/s in, {idle_out / args.idle:.0f} B/s out "
          f"({', '.join(f'{k} {v / args.idle:.1f}/s' for k, v in sorted(idle_calls.items()))})")
    print("per job, the idle rate over the same time subtracted:")
    total = 0.0
    for name in sorted(calls):
        per_job = (calls[name] - idle_calls.get(name, 0) * scale) / jobs
        total += per_job
        print(f"  {name:12} {per_job:6.2f}")
    print(f"  {'total':12} {total:6.2f} commands (scripts count once; a pipeline of n counts n)")
    print(f"  bytes into Redis  {(bytes_in - idle_in * scale) / jobs:8.0f}")
    print(f"  bytes out of Redis {(bytes_out - idle_out * scale) / jobs:8.0f}")


if __name__ == "__main__":
    sys.exit(main())
