#!/usr/bin/python3
"""halfwayd's log on stderr (docs/daemon.md, "Logs"). With --log-format json every line is one
JSON object with time (RFC 3339, UTC, milliseconds), level and event, and a request's line
carries the client address, method, path, status, bytes, duration, cache result and request id,
true to what the client saw; HALFWAY_LOG_FORMAT=json does the same; the text format starts each
line with the same timestamp; a format that is neither is a usage error.

usage: check_logs.py HALFWAYD
"""

import datetime
import json
import os
import re
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import DEFAULT_SCENE_PATH, Daemon, check  # noqa: E402

RFC3339_MS_UTC = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z")


def parse_time(text):
    return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def json_lines(daemon, what):
    """Every stderr line as JSON (each one must be), with the common fields checked."""
    lines = []
    for number, line in enumerate(daemon.stderr().splitlines()):
        try:
            entry = json.loads(line)
        except ValueError:
            check(False, f"{what}: line {number} is JSON", line[:200])
            continue
        check(isinstance(entry, dict), f"{what}: line {number} is an object", line[:200])
        check(RFC3339_MS_UTC.fullmatch(str(entry.get("time"))) is not None,
              f"{what}: line {number} time is RFC 3339 UTC with ms", entry.get("time"))
        check(entry.get("level") in ("info", "warning", "error"),
              f"{what}: line {number} level", entry.get("level"))
        check(isinstance(entry.get("event"), str) and entry["event"] != "",
              f"{what}: line {number} event", entry.get("event"))
        lines.append(entry)
    return lines


def check_json_requests(binary, scene):
    started = time.time()
    daemon = Daemon(binary, "--log-format", "json", result_cache=True)
    try:
        port = daemon.port
        sent = []  # (request id, method, path, status, body bytes, cache) as the client saw them
        for number, (method, path, body) in enumerate((
                ("POST", "/v1/render", scene),           # rendered: a miss
                ("POST", "/v1/render", scene),           # the same scene: a hit
                ("POST", "/v1/render", b'{"objects": [], "colour": 1}'),  # 400
                ("GET", "/no/such/path", None),          # 404
                ("HEAD", "/healthz", None))):
            request_id = f"check-logs-{number}"
            headers = {"X-Request-Id": request_id}
            if body is not None:
                headers["Content-Type"] = "application/json"
            status, answer_headers, answer = daemon.request(method, path, body, headers)
            sent.append((request_id, method, path, status, len(answer),
                         answer_headers.get("halfway-cache")))
        ended = time.time()
        check([item[3] for item in sent] == [200, 200, 400, 404, 200],
              "json: the requests got 200, 200, 400, 404, 200", [item[3] for item in sent])
        check([item[5] for item in sent[:2]] == ["miss", "hit"],
              "json: the second render came from the result cache", [item[5] for item in sent])
        check(daemon.stop() == 0, "json: the daemon exits 0 on SIGTERM")
        lines = json_lines(daemon, "json")
        events = [entry["event"] for entry in lines]
        for event in ("workers_started", "instance", "draining", "drained"):
            check(event in events, f"json: a {event} line", events)
        requests = {entry.get("request_id"): entry for entry in lines
                    if entry["event"] == "request"}
        for request_id, method, path, status, size, cache in sent:
            entry = requests.get(request_id)
            check(entry is not None, f"json: a request line for {request_id}")
            if entry is None:
                continue
            what = f"json: {method} {path} {status}"
            check(entry.get("method") == method and entry.get("path") == path,
                  f"{what}: method and path", (entry.get("method"), entry.get("path")))
            check(entry.get("status") == status, f"{what}: status", entry.get("status"))
            check(entry.get("bytes") == size, f"{what}: bytes", (entry.get("bytes"), size))
            check(entry.get("cache") == cache, f"{what}: cache", (entry.get("cache"), cache))
            check(re.fullmatch(r"127\.0\.0\.1:\d+", str(entry.get("client"))) is not None and
                  entry["client"] != f"127.0.0.1:{port}", f"{what}: client is the peer's address",
                  entry.get("client"))
            check(isinstance(entry.get("duration_ms"), (int, float)) and
                  0 <= entry["duration_ms"] < (ended - started) * 1000,
                  f"{what}: duration_ms", entry.get("duration_ms"))
            check(entry.get("level") == "info", f"{what}: level info", entry.get("level"))
            check(started - 1 <= parse_time(entry["time"]) <= ended + 1,
                  f"{what}: time is when it was answered", entry["time"])
        check(requests.get("check-logs-3", {}).get("route") == "other",
              "json: a 404's route is other", requests.get("check-logs-3"))
        check(requests.get("check-logs-0", {}).get("route") == "/v1/render",
              "json: a render's route is /v1/render", requests.get("check-logs-0"))
    except Exception:
        print("--- halfwayd stderr (json) ---\n" + daemon.stderr()[-3000:])
        raise
    finally:
        daemon.stop()


def check_environment_and_text(binary):
    daemon = Daemon(binary, env_extra={"HALFWAY_LOG_FORMAT": "json"})
    try:
        daemon.request("GET", "/healthz")
        daemon.stop()
        lines = json_lines(daemon, "HALFWAY_LOG_FORMAT=json")
        check(any(entry["event"] == "request" and entry.get("path") == "/healthz"
                  for entry in lines), "HALFWAY_LOG_FORMAT=json: the request line is JSON")
    finally:
        daemon.stop()
    daemon = Daemon(binary)
    try:
        daemon.request("GET", "/healthz", headers={"X-Request-Id": "check-logs-text"})
        daemon.stop()
        lines = daemon.stderr().splitlines()
        check(bool(lines) and all(RFC3339_MS_UTC.match(line) and line[24:25] == " "
                                  for line in lines),
              "text: every line starts with an RFC 3339 timestamp", lines[:3])
        check(any(re.fullmatch(RFC3339_MS_UTC.pattern + r" GET /healthz 200 [0-9.]+ ms "
                               r"id=check-logs-text", line) for line in lines),
              "text: the request line after its timestamp", lines[-3:])
    finally:
        daemon.stop()
    refused = subprocess.run([binary, "--log-format", "xml", "--port", "0"],
                             capture_output=True, text=True, timeout=30)
    check(refused.returncode == 2 and "--log-format: must be text or json" in refused.stderr,
          "--log-format xml: exit 2 with the reason", (refused.returncode, refused.stderr))


def main():
    started = time.monotonic()
    with open(DEFAULT_SCENE_PATH, "rb") as scene_file:
        scene = scene_file.read()
    check_json_requests(sys.argv[1], scene)
    check_environment_and_text(sys.argv[1])
    print(f"logs: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
