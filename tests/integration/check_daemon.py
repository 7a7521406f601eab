#!/usr/bin/python3
"""The daemon as its clients see it: halfwayd on an ephemeral port, over plain HTTP.

usage: check_daemon.py HALFWAYD HALFWAY

Starts build/server/halfwayd --port 0 (several times, with different limits), reads the
"listening on http://ADDR:PORT" line and checks every endpoint and status of the daemon slice
(docs/daemon.md): /healthz, /readyz, /v1/info, /v1/scene.schema.json, POST /v1/render with
Accept negotiation (JPEG and WebP decoded by Pillow, python3-pil), ETag and If-None-Match, Server-Timing, the problem documents of 400, 404,
405, 406, 413, 415 and 431, Expect: 100-continue, keep-alive, queue_full with Retry-After,
SIGTERM with a job in flight, concurrent clients each getting the bytes `halfway render`
writes for the same scene, /metrics (parsed line by line, counters moved by exactly what the
test did, histograms cumulative), /v1/default-scene.json, and --static (the web front-end,
path traversal and symlinks refused). Standard library, and the Prometheus client library's
strict exposition parser (Debian's python3-prometheus-client).
"""

import http.client
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

from prometheus_client.parser import text_string_to_metric_families

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
DEFAULT_SCENE_PATH = os.path.join(ROOT, "protocol", "default_scene.json")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

passed = 0
failed = 0


def check(condition, what, extra=""):
    global passed, failed
    if condition:
        passed += 1
    else:
        failed += 1
        print(f"FAIL: {what}" + (f" ({extra})" if extra else ""), flush=True)
    return condition


class Daemon:
    """One halfwayd process; its stderr (the request log) goes to a temporary file."""

    def __init__(self, binary, *args, env_extra=None, result_cache=False):
        self.log = tempfile.TemporaryFile()
        self.binary = binary
        env = dict(os.environ)
        env.update(env_extra or {})
        # Without the result cache unless asked: most checks count renders of repeated scenes.
        cache = [] if result_cache else ["--result-cache-bytes=0"]
        self.started = time.time()
        self.process = subprocess.Popen([binary, "--port", "0", *cache, *args],
                                        stdout=subprocess.PIPE, stderr=self.log, env=env)
        line = [None]

        def read_first_line():
            line[0] = self.process.stdout.readline().decode()

        reader = threading.Thread(target=read_first_line, daemon=True)
        reader.start()
        reader.join(60)
        match = re.fullmatch(r"listening on http://(127\.0\.0\.1):(\d+)\n", line[0] or "")
        if not match:
            self.process.kill()
            raise RuntimeError(f"halfwayd did not announce itself: {line[0]!r}\n" + self.stderr())
        self.host = match.group(1)
        self.port = int(match.group(2))

    def connection(self, timeout=120):
        return http.client.HTTPConnection(self.host, self.port, timeout=timeout)

    def request(self, method, path, body=None, headers=None, timeout=120):
        connection = self.connection(timeout)
        try:
            connection.request(method, path, body=body, headers=headers or {})
            response = connection.getresponse()
            data = response.read()
            return response.status, {k.lower(): v for k, v in response.getheaders()}, data
        finally:
            connection.close()

    def render(self, scene_text, headers=None, timeout=120):
        all_headers = {"Content-Type": "application/json"}
        all_headers.update(headers or {})
        return self.request("POST", "/v1/render", scene_text.encode(), all_headers, timeout)

    def version(self):
        return json.loads(self.request("GET", "/v1/info")[2])["version"]

    def stderr(self):
        self.log.seek(0)
        return self.log.read().decode(errors="replace")

    def stop(self, timeout=60):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return None


def problem(status, headers, body, expected_status, expected_code, what):
    """Checks a problem document; returns it (or {})."""
    check(status == expected_status, f"{what}: status {expected_status}", f"got {status}")
    check(headers.get("content-type") == "application/problem+json",
          f"{what}: application/problem+json", headers.get("content-type"))
    try:
        document = json.loads(body)
    except ValueError:
        check(False, f"{what}: JSON body", body[:200])
        return {}
    check(document.get("code") == expected_code, f"{what}: code {expected_code}",
          document.get("code"))
    check(document.get("status") == expected_status, f"{what}: document status",
          document.get("status"))
    for member in ("type", "title", "detail"):
        check(member in document, f"{what}: problem member {member}")
    return document


def offline_render(halfway, scene_text, directory, name):
    path = os.path.join(directory, name + ".json")
    output = os.path.join(directory, name + ".png")
    with open(path, "w") as file:
        file.write(scene_text)
    subprocess.run([halfway, "render", path, "-o", output], check=True, timeout=120)
    with open(output, "rb") as file:
        return file.read()


def scene_with(width, height, samples=1, light_red=1.0):
    return json.dumps({
        "image": {"width": width, "height": height, "samples": samples},
        "lights": [{"position": [1, 2, 3, 1], "ambient": [0.2, 0.2, 0.2, 1],
                    "diffuse": [light_red, 0.5, 0.5, 1], "specular": [1, 1, 1, 1]}],
        "materials": {"gold": {"ambient": [0.2, 0.2, 0.2, 1], "diffuse": [1, 0.8, 0, 1],
                               "specular": [1, 1, 1, 1], "shininess": 100}},
        "objects": [{"mesh": {"sphere": {"slices": 48, "stacks": 24}}, "material": "gold"}],
    })


def raw_exchange(daemon, data, read_until_close=True, timeout=30):
    """Sends raw bytes and returns everything read until the server closes (or timeout)."""
    with socket.create_connection((daemon.host, daemon.port), timeout=timeout) as sock:
        sock.sendall(data)
        chunks = []
        try:
            while True:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                chunks.append(chunk)
                if not read_until_close:
                    break
        except (socket.timeout, ConnectionResetError):
            pass
        return b"".join(chunks)


JOB_ID = re.compile(r"[0-9a-f]{32}")


def post_job(daemon, scene_text, headers=None):
    """POST /v1/jobs; returns (status, headers, parsed JSON body or {})."""
    all_headers = {"Content-Type": "application/json"}
    all_headers.update(headers or {})
    status, answer_headers, body = daemon.request("POST", "/v1/jobs", scene_text.encode(),
                                                  all_headers)
    try:
        document = json.loads(body)
    except ValueError:
        document = {}
    return status, answer_headers, document


def wait_for_job(daemon, job_id, timeout=60):
    """Polls GET /v1/jobs/{id} until the job has ended; returns its last status document."""
    deadline = time.monotonic() + timeout
    document = {}
    while time.monotonic() < deadline:
        status, _, body = daemon.request("GET", f"/v1/jobs/{job_id}")
        if status != 200:
            return {"http_status": status}
        document = json.loads(body)
        if document.get("status") not in ("queued", "running"):
            return document
        time.sleep(0.02)
    return document


def check_job_failed(document, code, what):
    """A job status document of a failed job whose error has `code`."""
    check(document.get("status") == "failed" and document.get("error", {}).get("code") == code,
          what, document)


def wait_until(predicate, timeout=30, interval=0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def slow_scene(slices=1024, stacks=1000, light_red=1.0):
    """About 2 s on llvmpipe on 2 cores: 2 M triangles at 2048 x 2048 with 4 samples."""
    scene = json.loads(scene_with(2048, 2048, 4, light_red))
    scene["objects"][0]["mesh"]["sphere"] = {"slices": slices, "stacks": stacks}
    return json.dumps(scene)


def in_background(function, *args):
    """Runs function(*args) on a thread; returns (thread, result list of one)."""
    result = [None]

    def run():
        try:
            result[0] = function(*args)
        except Exception as error:  # noqa: BLE001 - reported by whoever reads the result
            result[0] = (None, {}, str(error).encode())

    thread = threading.Thread(target=run)
    thread.start()
    return thread, result


def busy_workers(daemon):
    status, _, body = daemon.request("GET", "/readyz")
    if status == 200:
        return json.loads(body)["report"]["busy_workers"]
    return None


def check_concurrent(daemon, halfway, scratch, count, what):
    """Concurrent clients, each with its own scene, each gets its own image."""
    scenes = [scene_with(96 + 16 * i, 80, 1, 0.2 + 0.15 * i) for i in range(count)]
    expected_images = [offline_render(halfway, s, scratch, f"c{i}") for i, s in enumerate(scenes)]
    results = [None] * len(scenes)

    def client(i):
        try:
            results[i] = daemon.render(scenes[i])
        except Exception as error:  # noqa: BLE001 - reported as a failure below
            results[i] = (None, {}, str(error).encode())

    threads = [threading.Thread(target=client, args=(i,)) for i in range(len(scenes))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    for i, result in enumerate(results):
        check(result is not None and result[0] == 200 and result[2] == expected_images[i],
              f"{what}: concurrent client {i} gets its own image", result and result[0])


METRIC_LINE = re.compile(r'([a-zA-Z_:][a-zA-Z0-9_:]*)(\{[a-zA-Z_]\w*="(?:[^"\\\n]|\\.)*"'
                         r'(?:,[a-zA-Z_]\w*="(?:[^"\\\n]|\\.)*")*\})? (\S+)')


def scrape(daemon, what):
    """GET /metrics, parsed: {(name, ((label, value), ...)): float}; every line checked, and
    the whole read by the Prometheus client library's strict parser."""
    status, headers, body = daemon.request("GET", "/metrics")
    check_strict_exposition(body, what)
    check(status == 200, f"{what}: /metrics 200", status)
    check(headers.get("content-type") == "text/plain; version=0.0.4; charset=utf-8",
          f"{what}: /metrics Content-Type", headers.get("content-type"))
    samples = {}
    typed = set()
    bad = []
    for line in body.decode().split("\n"):
        if line.startswith("# TYPE "):
            typed.add(line.split()[2])
        if not line or line.startswith("#"):
            continue
        match = METRIC_LINE.fullmatch(line)
        if not match:
            bad.append(line)
            continue
        try:
            value = float(match.group(3))
        except ValueError:
            bad.append(line)
            continue
        labels = tuple(sorted(re.findall(r'(\w+)="((?:[^"\\]|\\.)*)"', match.group(2) or "")))
        samples[(match.group(1), labels)] = value
        family = re.sub(r"_(bucket|sum|count)$", "", match.group(1))
        if match.group(1) not in typed and family not in typed:
            bad.append("no # TYPE before: " + line)
    check(not bad, f"{what}: every /metrics line is name{{labels}} value", bad[:3])
    return samples


def metric(samples, name, **labels):
    return samples.get((name, tuple(sorted(labels.items()))), 0.0)


HISTOGRAMS = ("halfway_queue_wait_seconds", "halfway_render_seconds", "halfway_encode_seconds",
              "halfway_http_request_duration_seconds")


def check_histograms(samples, what):
    """Each series of each histogram (one per route for the request duration): buckets up to
    +Inf, cumulative, +Inf equal to _count, and a _sum."""
    for name in HISTOGRAMS:
        series = {}
        for (sample, labels), value in samples.items():
            if sample == name + "_bucket":
                rest = tuple(item for item in labels if item[0] != "le")
                series.setdefault(rest, []).append((float(dict(labels)["le"]), value))
        check(bool(series), f"{what}: {name} has buckets")
        for labels, buckets in series.items():
            buckets.sort(key=lambda item: item[0])
            where = f"{what}: {name}{dict(labels) or ''}"
            check(len(buckets) >= 5 and buckets[-1][0] == float("inf"),
                  f"{where} has buckets up to +Inf", buckets[-1:])
            counts = [value for _, value in buckets]
            check(counts == sorted(counts), f"{where} buckets are cumulative", counts)
            check(buckets[-1][1] == samples.get((name + "_count", labels)),
                  f"{where} +Inf == _count")
            check((name + "_sum", labels) in samples, f"{where} _sum")
        check(all(bound < 60 for buckets in series.values() for bound, _ in buckets[:-1]),
              f"{what}: {name} buckets are in seconds")


def check_strict_exposition(body, what):
    """The exposition read by the Prometheus client library's parser, which refuses what
    Prometheus would; and the naming guide's conventions the parser does not check."""
    try:
        families = {family.name: family
                    for family in text_string_to_metric_families(body.decode())}
    except ValueError as error:
        check(False, f"{what}: the Prometheus parser reads the exposition", error)
        return
    for family in families.values():
        if family.type == "counter":
            # The parser strips _total from a counter family's name.
            check(all(sample.name == family.name + "_total" or sample.name.endswith("_created")
                      for sample in family.samples), f"{what}: counter {family.name} ends in _total")
        if family.type == "histogram":
            check(family.name.endswith("_seconds") or family.name.endswith("_bytes"),
                  f"{what}: histogram {family.name} has a base unit")
        check(not family.name.endswith("_ms"), f"{what}: {family.name} is not in ms")
    for name, kind in (("process_cpu_seconds", "counter"), ("process_resident_memory_bytes", "gauge"),
                       ("process_virtual_memory_bytes", "gauge"), ("process_open_fds", "gauge"),
                       ("process_max_fds", "gauge"), ("process_start_time_seconds", "gauge"),
                       ("process_threads", "gauge"), ("halfway_build_info", "gauge"),
                       ("halfway_http_request_duration_seconds", "histogram")):
        check(name in families and families[name].type == kind, f"{what}: {name} is a {kind}",
              families.get(name) and families[name].type)


def proc_status(pid):
    """/proc/PID/status as {field: first word of the value}."""
    with open(f"/proc/{pid}/status") as status:
        return dict((line.split(":", 1)[0], line.split(":", 1)[1].split()[0])
                    for line in status if line.split(":", 1)[1].split())


def check_process_metrics(daemon, samples, scraped_between):
    """The process_* metrics against what /proc says about the daemon (read right after the
    scrape, so a little slack for what moved between)."""
    pid = daemon.process.pid
    status = proc_status(pid)
    rss = int(status["VmRSS"]) * 1024
    check(abs(metric(samples, "process_resident_memory_bytes") - rss) <= max(rss * 0.2, 4 << 20),
          "metrics: process_resident_memory_bytes is the daemon's RSS",
          (metric(samples, "process_resident_memory_bytes"), rss))
    virtual = int(status["VmSize"]) * 1024
    check(abs(metric(samples, "process_virtual_memory_bytes") - virtual) <= max(virtual * 0.1,
                                                                                 64 << 20),
          "metrics: process_virtual_memory_bytes is the daemon's VmSize",
          (metric(samples, "process_virtual_memory_bytes"), virtual))
    check(metric(samples, "process_threads") == int(status["Threads"]),
          "metrics: process_threads is the daemon's thread count",
          (metric(samples, "process_threads"), status["Threads"]))
    fds = len(os.listdir(f"/proc/{pid}/fd"))
    check(abs(metric(samples, "process_open_fds") - fds) <= 2,
          "metrics: process_open_fds is the daemon's descriptor count",
          (metric(samples, "process_open_fds"), fds))
    # glibc's heap figures: present unless a sanitizer replaced malloc (tests/integration/
    # CMakeLists.txt says which), the bytes in use within those malloc holds, both within the
    # address space and the heap in use at least what the daemon's caches hold right now.
    heap_names = ("halfway_heap_in_use_bytes", "halfway_heap_held_bytes")
    if os.environ.get("HALFWAY_TEST_ALLOCATOR", "glibc") == "glibc":
        in_use, held = (metric(samples, name) for name in heap_names)
        cached = sum(metric(samples, name) for name in (
            "halfway_result_cache_bytes", "halfway_geometry_cache_bytes",
            "halfway_mesh_cache_bytes", "halfway_mesh_store_bytes"))
        check(all(name in {key[0] for key in samples} for name in heap_names) and
              max(cached, 1) <= in_use <= held <= virtual,
              "metrics: the heap in use is within what malloc holds and holds the caches",
              (in_use, held, cached, virtual))
    else:
        check(not any(name in {key[0] for key in samples} for name in heap_names),
              "metrics: no glibc heap figures where a sanitizer replaced malloc",
              [key for key in samples if key[0] in heap_names])
    with open(f"/proc/{pid}/limits") as limits:
        soft = next(line.split()[3] for line in limits if line.startswith("Max open files"))
    check(metric(samples, "process_max_fds") == (float("inf") if soft == "unlimited"
                                                  else float(soft)),
          "metrics: process_max_fds is the soft RLIMIT_NOFILE", (metric(samples, "process_max_fds"),
                                                                 soft))
    started = metric(samples, "process_start_time_seconds")
    check(daemon.started - 2 <= started <= scraped_between[0] + 1,
          "metrics: process_start_time_seconds is when the daemon started",
          (started, daemon.started))
    cpu = metric(samples, "process_cpu_seconds_total")
    check(0 < cpu <= (scraped_between[1] - daemon.started) * os.cpu_count() + 1,
          "metrics: process_cpu_seconds_total is positive and possible", cpu)
    build = [(dict(labels), value) for (name, labels), value in samples.items()
             if name == "halfway_build_info"]
    check(len(build) == 1 and build[0][1] == 1 and build[0][0].get("version") == daemon.version()
          and build[0][0].get("renderer_version", "").startswith("halfway-") and
          build[0][0].get("compiler"),
          "metrics: one halfway_build_info{version,renderer_version,compiler} 1, the version "
          "/v1/info's", build)


def check_metrics(daemon, default_scene):
    """What a few requests do to /metrics: exactly those counts, and nothing per raw path."""
    before = scrape(daemon, "metrics before")
    check_process_metrics(daemon, before, (time.time(), time.time()))
    renders = 3
    for i in range(renders):
        check(daemon.render(default_scene)[0] == 200, f"metrics: render {i} 200")
    check(daemon.render('{"objects": [], "colour": 1}')[0] == 400, "metrics: invalid scene 400")
    check(daemon.request("GET", "/no/such/metric/path")[0] == 404, "metrics: unknown path 404")
    after = scrape(daemon, "metrics after")

    def moved(name, **labels):
        return metric(after, name, **labels) - metric(before, name, **labels)

    requests = "halfway_http_requests_total"
    check(moved(requests, route="/v1/render", code="200") == renders, "metrics: render 200 count",
          moved(requests, route="/v1/render", code="200"))
    check(moved(requests, route="/v1/render", code="400") == 1, "metrics: render 400 count")
    check(moved(requests, route="other", code="404") == 1, "metrics: 404 counted as other")
    check(moved(requests, route="/metrics", code="200") == 1, "metrics: the first scrape counted")
    check(not any("/no/such" in value for (_, labels) in after for _, value in labels),
          "metrics: no raw path among the labels")
    check(moved("halfway_jobs_total", status="done") == renders, "metrics: jobs done",
          moved("halfway_jobs_total", status="done"))
    check(moved("halfway_jobs_total", status="failed") == 0, "metrics: no job failed")
    check(moved("halfway_jobs_total", status="rejected") == 0, "metrics: no job rejected")
    for name in ("halfway_queue_wait_seconds", "halfway_render_seconds", "halfway_encode_seconds"):
        check(moved(name + "_count") == renders, f"metrics: {name}_count moved by {renders}",
              moved(name + "_count"))
    check(0 < moved("halfway_render_seconds_sum") < 60, "metrics: render time adds up, in s",
          moved("halfway_render_seconds_sum"))
    # The renders and the invalid scene; the 404; the first scrape: each under its route.
    duration = "halfway_http_request_duration_seconds_count"
    for route, count in (("/v1/render", renders + 1), ("other", 1), ("/metrics", 1)):
        check(moved(duration, route=route) == count, f"metrics: {duration}{{route={route}}}",
              moved(duration, route=route))
    check(moved("halfway_cache_hits_total", cache="program") +
          moved("halfway_cache_misses_total", cache="program") == renders,
          "metrics: one program cache lookup per render")
    check(moved("halfway_cache_hits_total", cache="program") == renders,
          "metrics: the default scene's program was cached already")
    check_histograms(after, "metrics")
    for status in ("cancelled", "deadline_exceeded"):
        check(moved("halfway_jobs_total", status=status) == 0, f"metrics: no job {status}")
    for gauge in ("halfway_queue_depth", "halfway_busy_workers", "halfway_result_store_bytes",
                  "halfway_stored_jobs", "halfway_worker_restarts_total"):
        check((gauge, ()) in after and after[(gauge, ())] == 0, f"metrics: gauge {gauge} is 0")
    check(metric(after, "halfway_ready_workers") == 1, "metrics: 1 ready worker")
    check(metric(after, "halfway_canary_renders_total", result="pass") >= 1 and
          metric(after, "halfway_canary_renders_total", result="fail") == 0,
          "metrics: the start-up canary passed")
    status, headers, body = daemon.request("POST", "/metrics", b"")
    problem(status, headers, body, 405, "method_not_allowed", "POST /metrics")
    check(headers.get("allow") == "GET, HEAD", "/metrics 405 Allow: GET, HEAD")


def check_openapi(daemon, default_scene):
    """/v1/openapi.json is OpenAPI 3.1 and true to the routes: every documented path answers
    every documented method with a documented status, any other method is 405 with exactly the
    documented methods in Allow, and every route the daemon serves is documented."""
    status, headers, body = daemon.request("GET", "/v1/openapi.json")
    check(status == 200 and headers.get("content-type") == "application/json",
          "/v1/openapi.json 200 JSON", status)
    document = json.loads(body)
    check(document.get("openapi") == "3.1.0", "openapi: version 3.1.0", document.get("openapi"))
    paths = document.get("paths", {})
    # The daemon's own route table is the one list of routes.
    routes = json.loads(subprocess.run([daemon.binary, "--routes"], check=True,
                                       capture_output=True).stdout)
    served = set(routes)
    check(set(paths) == served and len(served) >= 11,
          "openapi: documents exactly the served routes", sorted(set(paths) ^ served))
    for path, methods in routes.items():
        check({m.lower() for m in methods} == set(paths.get(path, {})),
              f"openapi: {path} documents exactly the methods the route table serves",
              (sorted(methods), sorted(paths.get(path, {}))))
    # A real job for the templated paths, done before they are probed.
    job_id = post_job(daemon, default_scene)[2].get("id", "0" * 32)
    wait_for_job(daemon, job_id)
    for path, operations in paths.items():
        concrete = path.replace("{id}", job_id).replace("{code}", "unknown_field")
        methods = {method.upper() for method in operations}
        status, headers, _ = daemon.request("PATCH", concrete)
        allow = {m.strip() for m in headers.get("allow", "").split(",") if m.strip()}
        check(status == 405 and allow == methods, f"openapi: {path} Allow is {sorted(methods)}",
              f"{status} {sorted(allow)}")
        for method in sorted(operations, key=lambda m: m == "delete"):
            operation = operations[method]
            if method == "post":
                status = daemon.request("POST", concrete, default_scene.encode(),
                                        {"Content-Type": "application/json"})[0]
            else:
                status = daemon.request(method.upper(), concrete)[0]
            check(str(status) in operation.get("responses", {}),
                  f"openapi: {method.upper()} {path} answers a documented status", status)
        for operation in operations.values():
            for code in operation.get("responses", {}):
                check(re.fullmatch(r"[1-5]\d\d", code) is not None,
                      f"openapi: {path} response key {code} is a status code")


def check_basics(daemon, halfway, default_scene, scratch):
    # Health, readiness, info, schema.
    status, headers, body = daemon.request("GET", "/healthz")
    check(status == 200, "/healthz 200", status)
    status, headers, body = daemon.request("GET", "/readyz")
    check(status == 200, "/readyz 200", f"{status} {body[:200]}")
    status, headers, body = daemon.request("GET", "/v1/info")
    check(status == 200 and headers.get("content-type") == "application/json", "/v1/info 200 JSON")
    info = json.loads(body)
    for field in ("version", "gl_renderer", "gl_version", "device", "workers", "queue_capacity",
                  "limits", "media_types"):
        check(field in info, f"/v1/info has {field}")
    check(info.get("workers") == 1, "/v1/info workers", info.get("workers"))
    check(info.get("queue_capacity") == 64, "/v1/info queue_capacity", info.get("queue_capacity"))
    check(info.get("limits", {}).get("max_width") == 8192, "/v1/info limits.max_width")
    check(info.get("limits", {}).get("max_body_bytes") == 33554432, "/v1/info max_body_bytes")
    check("image/png" in info.get("media_types", []), "/v1/info media_types has image/png")
    check(bool(info.get("gl_renderer")), "/v1/info gl_renderer not empty")
    status, headers, body = daemon.request("GET", "/v1/scene.schema.json")
    check(status == 200, "/v1/scene.schema.json 200", status)
    with open(os.path.join(ROOT, "protocol", "scene.schema.json"), "rb") as file:
        check(body == file.read(), "/v1/scene.schema.json is protocol/scene.schema.json")
    status, headers, body = daemon.request("HEAD", "/v1/info")
    check(status == 200 and body == b"" and int(headers.get("content-length", "0")) > 0,
          "HEAD /v1/info: headers, Content-Length, no body")

    # The default scene, as the CLI renders it.
    status, headers, image = daemon.render(default_scene, {"X-Request-Id": "check-daemon-1"})
    check(status == 200, "POST /v1/render 200", f"{status} {image[:300]}")
    check(headers.get("content-type") == "image/png", "render Content-Type image/png",
          headers.get("content-type"))
    check(image.startswith(PNG_SIGNATURE), "render body is a PNG")
    check(headers.get("content-length") == str(len(image)), "render Content-Length")
    check(headers.get("x-request-id") == "check-daemon-1", "X-Request-Id echoed",
          headers.get("x-request-id"))
    timing = headers.get("server-timing", "")
    check(re.fullmatch(r"queue;dur=[0-9.]+, render;dur=[0-9.]+, encode;dur=[0-9.]+", timing)
          is not None, "Server-Timing queue, render, encode", timing)
    etag = headers.get("etag", "")
    check(re.fullmatch(r'"sha256:[0-9a-f]{64};png;[^"]+"', etag) is not None, "strong ETag",
          etag)
    expected = offline_render(halfway, default_scene, scratch, "default")
    check(image == expected, "daemon PNG == halfway render PNG of the default scene")

    status, headers, body = daemon.request("GET", "/healthz")
    check(re.fullmatch(r"[0-9a-f]{8}-\d+", headers.get("x-request-id", "")) is not None,
          "X-Request-Id generated when absent", headers.get("x-request-id"))

    # If-None-Match: 304 without a body; the same scene spelled differently has the same tag.
    status, headers, body = daemon.render(default_scene, {"If-None-Match": etag})
    check(status == 304 and body == b"", "If-None-Match -> 304", status)
    check(headers.get("etag") == etag, "304 carries the ETag")
    respelled = json.dumps(json.loads(default_scene), indent=4, sort_keys=True)
    status, headers, body = daemon.render(respelled, {"If-None-Match": f'"other", W/{etag}'})
    check(status == 304, "If-None-Match list with W/ and a respelled scene -> 304", status)
    status, headers, body = daemon.render(default_scene, {"If-None-Match": '"other"'})
    check(status == 200, "If-None-Match another tag -> 200", status)

    # Accept negotiation.
    status, headers, body = daemon.render(default_scene, {"Accept": "image/tiff"})
    check(status == 200 and headers.get("content-type") == "image/tiff", "Accept image/tiff",
          f"{status} {headers.get('content-type')}")
    check(headers.get("etag", "").endswith(';tiff;' + etag.split(';')[2]), "tiff ETag differs")
    status, headers, body = daemon.render(default_scene, {"Accept": "image/x-exr"})
    check(status == 200 and headers.get("content-type") == "image/x-exr", "Accept image/x-exr")
    check(body[:4] == b"\x76\x2f\x31\x01", "EXR magic number")
    status, headers, body = daemon.render(default_scene, {"Accept": "image/gif, */*;q=0.1"})
    check(status == 200 and headers.get("content-type") == "image/png", "*/* fallback is PNG")
    status, headers, body = daemon.render(default_scene, {"Accept": "image/gif"})
    document = problem(status, headers, body, 406, "not_acceptable", "Accept image/gif")
    check("image/jpeg" in document.get("detail", "") and "image/webp" in document.get("detail", ""),
          "406 lists JPEG and WebP", document.get("detail"))
    status, headers, body = daemon.render(default_scene, {"Accept": "image/png;q=0"})
    problem(status, headers, body, 406, "not_acceptable", "Accept image/png;q=0")

    # Invalid scenes: 400 with code and pointer, and the daemon goes on.
    bad = '{"objects": [{"mesh": {"sphere": {"radius": -2}}}]}'
    document = problem(*daemon.render(bad), 400, "invalid_value", "invalid radius")
    check(document.get("pointer") == "/objects/0/mesh/sphere/radius", "invalid radius pointer",
          document.get("pointer"))
    document = problem(*daemon.render('{"objects": [], "colour": 1}'), 400, "unknown_field",
                       "unknown field")
    check(document.get("pointer") == "/colour", "unknown field pointer", document.get("pointer"))
    check("did you mean" not in document.get("detail", ""),
          "unknown field: no suggestion for a name near no field", document.get("detail"))
    document = problem(*daemon.render('{"objects": [], "lihgts": []}'), 400, "unknown_field",
                       "misspelt field")
    check('did you mean "lights"?' in document.get("detail", ""),
          "unknown field: detail suggests the nearest field", document.get("detail"))
    # The problem's type resolves on the daemon: its code's page.
    status, headers, body = daemon.request("GET", document.get("type", "/errors/?"))
    check(status == 200 and headers.get("content-type") == "text/html; charset=utf-8"
          and b"<code>unknown_field</code>" in body and b"HTTP status: <strong>400" in body,
          "problem type /errors/unknown_field: 200 HTML page", (status, body[:120]))
    status, headers, body = daemon.request("GET", "/errors/too_large",
                                           headers={"Accept": "text/markdown"})
    check(status == 200 and headers.get("content-type") == "text/markdown; charset=utf-8"
          and body.startswith(b"# Too large"), "/errors/too_large as Markdown", (status, body[:60]))
    problem(*daemon.request("GET", "/errors/no_such_code"), 404, "not_found", "unknown code page")
    problem(*daemon.render('{"objects": ['), 400, "invalid_json", "truncated JSON")
    problem(*daemon.render(scene_with(9000, 16)), 413, "too_large", "width over max_width")

    # Wrong content type, wrong method, unknown path.
    status, headers, body = daemon.request("POST", "/v1/render", default_scene.encode(),
                                           {"Content-Type": "text/plain"})
    problem(status, headers, body, 415, "unsupported_media_type", "text/plain body")
    status, headers, body = daemon.request("POST", "/v1/render", default_scene.encode())
    problem(status, headers, body, 415, "unsupported_media_type", "no Content-Type")
    status, headers, body = daemon.request("GET", "/v1/render")
    problem(status, headers, body, 405, "method_not_allowed", "GET /v1/render")
    check(headers.get("allow") == "POST", "405 Allow: POST", headers.get("allow"))
    status, headers, body = daemon.request("DELETE", "/healthz")
    problem(status, headers, body, 405, "method_not_allowed", "DELETE /healthz")
    check(headers.get("allow") == "GET, HEAD", "405 Allow: GET, HEAD", headers.get("allow"))
    status, headers, body = daemon.request("GET", "/no/such/thing")
    problem(status, headers, body, 404, "not_found", "unknown path")

    # Keep-alive: two requests, one connection.
    connection = daemon.connection()
    connection.request("GET", "/healthz")
    first = connection.getresponse()
    first.read()
    first_socket = connection.sock
    connection.request("POST", "/v1/render", default_scene.encode(),
                       {"Content-Type": "application/json"})
    second = connection.getresponse()
    second_body = second.read()
    check(first.status == 200 and second.status == 200 and second_body == expected,
          "keep-alive: both answered", f"{first.status} {second.status}")
    check(first_socket is not None and connection.sock is first_socket,
          "keep-alive: the same connection served both")
    connection.close()

    # Expect: 100-continue is answered before the body is sent.
    body = default_scene.encode()
    with socket.create_connection((daemon.host, daemon.port), timeout=30) as sock:
        sock.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                     b"Expect: 100-continue\r\nConnection: close\r\n"
                     b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n")
        interim = sock.recv(4096)
        check(interim.startswith(b"HTTP/1.1 100 Continue\r\n"), "Expect: 100-continue -> 100",
              interim[:60])
        sock.sendall(body)
        answer = b""
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            answer += chunk
        check(answer.startswith(b"HTTP/1.1 200 OK\r\n") and answer.endswith(expected),
              "after 100 Continue the image comes", answer[:40])

    # Oversize headers: 431 as a problem document.
    answer = raw_exchange(daemon, b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 20000 +
                          b"\r\n\r\n")
    check(answer.startswith(b"HTTP/1.1 431 "), "oversize headers -> 431", answer[:40])
    check(b'"code":"too_large"' in answer, "431 problem document code too_large")

    check_concurrent(daemon, halfway, scratch, 6, "1 worker")
    check_metrics(daemon, default_scene)
    check_openapi(daemon, default_scene)

    # The embedded default scene; no static folder, so "/" is 404.
    status, headers, body = daemon.request("GET", "/v1/default-scene.json")
    check(status == 200 and headers.get("content-type") == "application/json",
          "/v1/default-scene.json 200 JSON", status)
    check(body.decode() == default_scene, "/v1/default-scene.json is protocol/default_scene.json")
    problem(*daemon.request("GET", "/"), 404, "not_found", "GET / without --static")

    # Start-up failures end promptly with their exit status, and --help works.
    taken = subprocess.run([daemon.process.args[0], "--port", str(daemon.port)],
                           capture_output=True, timeout=60)
    check(taken.returncode == 2 and taken.stdout == b"", "a port in use: exit 2, nothing on stdout",
          taken.returncode)
    usage = subprocess.run([daemon.process.args[0], "--help"], capture_output=True, timeout=30)
    check(usage.returncode == 0 and b"--max-width" in usage.stdout, "--help lists the limits")
    wrong = subprocess.run([daemon.process.args[0], "--no-such-flag=1"], capture_output=True,
                           timeout=30)
    check(wrong.returncode == 2, "an unknown flag: exit 2", wrong.returncode)

    # Every request was logged with method, path, status, ms and id.
    log = daemon.stderr()
    # The text format: an RFC 3339 UTC timestamp with milliseconds, then the words.
    check(re.search(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z "
                    r"POST /v1/render 200 [0-9.]+ ms id=check-daemon-1$", log, re.M) is not None,
          "request log line")


def decoded_size(body, what):
    """(width, height, mode) of an image as Pillow (python3-pil, an independent decoder) reads it."""
    import io
    from PIL import Image
    try:
        with Image.open(io.BytesIO(body)) as picture:
            picture.load()
            return picture.width, picture.height, picture.mode
    except Exception as error:  # noqa: BLE001 - any decoder failure is this check's failure
        check(False, f"{what}: decodes", repr(error))
        return None


def check_lossy_formats(daemon, default_scene):
    """Accept: image/jpeg and image/webp, output.quality and its ETag (docs/protocol.md 1, 8)."""
    scene = json.loads(default_scene)
    width, height = scene["image"]["width"], scene["image"]["height"]
    tags = {}
    for media_type, magic, name in (("image/jpeg", lambda b: b[:3] == b"\xff\xd8\xff", "jpeg"),
                                    ("image/webp", lambda b: b[:4] == b"RIFF" and
                                     b[8:12] == b"WEBP", "webp")):
        status, headers, body = daemon.render(default_scene, {"Accept": media_type})
        check(status == 200 and headers.get("content-type") == media_type and magic(body),
              f"Accept {media_type}: its type and magic", f"{status} {headers.get('content-type')}")
        check(decoded_size(body, media_type) == (width, height, "RGB"),
              f"{media_type}: decodes to the scene's size, RGB for an opaque scene")
        tags[name] = headers.get("etag", "")
        check(f";{name}-q" in tags[name], f"{media_type}: the ETag names the quality", tags[name])
        lower = dict(scene, output={"quality": 20})
        status, headers, small = daemon.render(json.dumps(lower), {"Accept": media_type})
        check(status == 200 and len(small) < len(body), f"{media_type}: quality 20 is smaller",
              f"{len(small)} vs {len(body)}")
        tags[name + "20"] = headers.get("etag", "")
    png_tag = daemon.render(default_scene)[1].get("etag", "")
    check(len({png_tag, *tags.values()}) == 1 + len(tags),
          "ETags differ between formats and qualities", [png_tag, *tags.values()])
    explicit = dict(scene, output={"quality": 90})
    check(daemon.render(json.dumps(explicit), {"Accept": "image/jpeg"})[1].get("etag") ==
          tags["jpeg"], "JPEG: quality 90 written out is the default's ETag")
    check(daemon.render(json.dumps(dict(scene, output={"quality": 5})))[1].get("etag") == png_tag,
          "PNG: the ETag ignores output.quality")
    translucent = dict(scene, image=dict(scene["image"], background=[0.2, 0.3, 0.4, 0.5]))
    status, headers, body = daemon.render(json.dumps(translucent), {"Accept": "image/webp"})
    check(status == 200 and decoded_size(body, "translucent webp") == (width, height, "RGBA"),
          "WebP keeps alpha where PNG has it")
    status, headers, body = daemon.render(json.dumps(translucent), {"Accept": "image/jpeg"})
    check(status == 200 and decoded_size(body, "translucent jpeg") == (width, height, "RGB"),
          "JPEG of a translucent scene: composited, no alpha")
    for bad, code in ((0, "invalid_value"), (101, "invalid_value"), ("high", "wrong_type")):
        document = problem(*daemon.render(json.dumps(dict(scene, output={"quality": bad})),
                                          {"Accept": "image/jpeg"}),
                           400, code, f"output.quality {bad!r}")
        check(document.get("pointer") == "/output/quality", f"output.quality {bad!r}: pointer",
              document.get("pointer"))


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


def check_jobs(binary, halfway, default_scene, scratch):
    """POST /v1/jobs, GET its status and image, 409 before, DELETE, 404 after, 405s."""
    daemon = Daemon(binary, "--workers=1")
    try:
        expected = offline_render(halfway, default_scene, scratch, "job-default")
        render_etag = daemon.render(default_scene)[1].get("etag")
        status, headers, document = post_job(daemon, default_scene)
        check(status == 202, "jobs: POST /v1/jobs 202", status)
        job_id = document.get("id", "")
        check(JOB_ID.fullmatch(job_id) is not None, "jobs: id is 32 hex digits", job_id)
        check(headers.get("location") == f"/v1/jobs/{job_id}", "jobs: Location is the job",
              headers.get("location"))
        check(document.get("status") == "queued", "jobs: 202 body says queued", document)
        finished = wait_for_job(daemon, job_id)
        check(finished.get("status") == "done", "jobs: the job ends done", finished)
        for field in ("queue_ms", "render_ms", "encode_ms"):
            check(isinstance(finished.get(field), (int, float)) and finished[field] >= 0,
                  f"jobs: status has {field}", finished.get(field))
        check(finished.get("media_type") == "image/png" and
              finished.get("image") == f"/v1/jobs/{job_id}/image", "jobs: media type and link",
              finished)
        check("error" not in finished, "jobs: no error on a done job")
        status, headers, body = daemon.request("GET", f"/v1/jobs/{job_id}/image")
        check(status == 200 and body == expected, "jobs: the image is what halfway render writes",
              status)
        check(headers.get("content-type") == "image/png" and
              headers.get("content-length") == str(len(expected)), "jobs: image headers")
        check(headers.get("etag") == render_etag, "jobs: the ETag of /v1/render for the scene",
              f"{headers.get('etag')} {render_etag}")
        check(re.fullmatch(r"queue;dur=[\d.]+, render;dur=[\d.]+, encode;dur=[\d.]+",
                           headers.get("server-timing", "")) is not None,
              "jobs: image carries Server-Timing", headers.get("server-timing"))
        status, headers, body = daemon.request("GET", f"/v1/jobs/{job_id}/image",
                                               headers={"If-None-Match": render_etag})
        check(status == 304 and body == b"", "jobs: If-None-Match on the image is 304", status)
        status, headers, body = daemon.request("HEAD", f"/v1/jobs/{job_id}/image")
        check(status == 200 and body == b"" and headers.get("content-length") == str(len(expected)),
              "jobs: HEAD image", status)
        problem(*daemon.request("GET", f"/v1/jobs/{job_id}/image",
                                headers={"Accept": "image/tiff"}),
                406, "not_acceptable", "jobs: an Accept that refuses the job's PNG")
        status, headers, body = daemon.request("HEAD", f"/v1/jobs/{job_id}")
        check(status == 200 and body == b"", "jobs: HEAD status", status)

        # "auto" tessellation: the choice comes back in Halfway-Tessellation (and only then).
        check("halfway-tessellation" not in headers, "jobs: no Halfway-Tessellation without auto")
        auto_scene = json.loads(default_scene)
        auto_scene["objects"][0]["mesh"]["sphere"].update(slices="auto", stacks="auto")
        auto_scene["shading"] = "fragment"
        status, headers, body = daemon.render(json.dumps(auto_scene))
        check(status == 200 and re.fullmatch(r"objects/0=\d+x\d+;predicted=[\d.e+-]+;max_error=1",
                                             headers.get("halfway-tessellation", "")) is not None,
              "auto: Halfway-Tessellation says what was chosen", headers.get("halfway-tessellation"))
        auto_id = post_job(daemon, json.dumps(auto_scene))[2].get("id", "")
        auto_status = wait_for_job(daemon, auto_id)
        check(auto_status.get("tessellation") == headers.get("halfway-tessellation"),
              "auto: the job's status carries the same choice", auto_status)

        # The format comes from the POST's Accept.
        status, _, document = post_job(daemon, default_scene, {"Accept": "image/x-exr"})
        exr = wait_for_job(daemon, document.get("id", ""))
        check(exr.get("media_type") == "image/x-exr", "jobs: Accept at POST picks EXR", exr)
        status, headers, body = daemon.request("GET", f"/v1/jobs/{document.get('id')}/image")
        check(status == 200 and headers.get("content-type") == "image/x-exr" and
              body[:4] == b"\x76\x2f\x31\x01", "jobs: the EXR image", status)
        status, _, document = post_job(daemon, default_scene, {"Accept": "image/webp"})
        webp = wait_for_job(daemon, document.get("id", ""))
        check(webp.get("media_type") == "image/webp", "jobs: Accept at POST picks WebP", webp)
        status, headers, body = daemon.request("GET", f"/v1/jobs/{document.get('id')}/image")
        check(status == 200 and headers.get("content-type") == "image/webp" and
              body[8:12] == b"WEBP" and decoded_size(body, "job webp") is not None,
              "jobs: the WebP image", status)
        check(headers.get("etag") == daemon.render(default_scene, {"Accept": "image/webp"})[1]
              .get("etag"), "jobs: the WebP's ETag is /v1/render's")
        problem(*daemon.request("GET", f"/v1/jobs/{document.get('id')}/image",
                                headers={"Accept": "image/png"}),
                406, "not_acceptable", "jobs: Accept image/png on a WebP job")

        # 409 while the job waits; DELETE of a queued job: cancelled, never rendered, 404 image.
        before = scrape(daemon, "jobs before cancel")
        slow_id = post_job(daemon, slow_scene())[2].get("id", "")
        queued_id = post_job(daemon, default_scene)[2].get("id", "")
        status, headers, body = daemon.request("GET", f"/v1/jobs/{queued_id}/image")
        problem(status, headers, body, 409, "not_ready", "jobs: image before done")
        check(headers.get("retry-after", "").isdigit(), "jobs: 409 carries Retry-After")
        check(json.loads(daemon.request("GET", f"/v1/jobs/{queued_id}")[2])["status"] == "queued",
              "jobs: status queued behind a slow job")
        check(wait_until(lambda: json.loads(daemon.request("GET", f"/v1/jobs/{slow_id}")[2])
                         ["status"] == "running", 10), "jobs: the slow job is running")
        status, headers, body = daemon.request("DELETE", f"/v1/jobs/{queued_id}")
        check(status == 204 and body == b"", "jobs: DELETE a queued job 204", status)
        check(json.loads(daemon.request("GET", f"/v1/jobs/{queued_id}")[2])["status"] ==
              "cancelled", "jobs: a deleted queued job says cancelled")
        problem(*daemon.request("GET", f"/v1/jobs/{queued_id}/image"), 404, "not_found",
                "jobs: a cancelled job has no image")
        # DELETE of the running job: its result is discarded when it comes.
        check(daemon.request("DELETE", f"/v1/jobs/{slow_id}")[0] == 204,
              "jobs: DELETE a running job 204")
        check(wait_until(lambda: busy_workers(daemon) == 0, 30), "jobs: the worker is free again")
        check(json.loads(daemon.request("GET", f"/v1/jobs/{slow_id}")[2])["status"] ==
              "cancelled", "jobs: a deleted running job stays cancelled after its render ends")
        after = scrape(daemon, "jobs after cancel")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(moved("halfway_jobs_cancelled_total", reason="delete") == 2,
              "jobs: metrics count both DELETEs", moved("halfway_jobs_cancelled_total",
                                                        reason="delete"))
        check(moved("halfway_render_seconds_count") == 0 and
              moved("halfway_jobs_total", status="done") == 0,
              "jobs: neither cancelled job counts as rendered",
              moved("halfway_render_seconds_count"))
        check(moved("halfway_queue_wait_seconds_count") == 1,
              "jobs: only the running job was taken by the worker")

        # Ended jobs: DELETE removes them; unknown ids are 404.
        check(daemon.request("DELETE", f"/v1/jobs/{job_id}")[0] == 204, "jobs: DELETE a done job")
        problem(*daemon.request("GET", f"/v1/jobs/{job_id}"), 404, "not_found",
                "jobs: a deleted job is gone")
        problem(*daemon.request("DELETE", f"/v1/jobs/{job_id}"), 404, "not_found",
                "jobs: DELETE twice")
        for path in ("/v1/jobs/" + "0" * 32, "/v1/jobs/" + "0" * 32 + "/image", "/v1/jobs/x/y",
                     "/v1/jobs/"):
            problem(*daemon.request("GET", path), 404, "not_found", f"jobs: GET {path}")
        for method, path, allow in (("GET", "/v1/jobs", "POST"),
                                    ("PUT", f"/v1/jobs/{queued_id}", "GET, HEAD, DELETE"),
                                    ("POST", f"/v1/jobs/{queued_id}/image", "GET, HEAD")):
            status, headers, body = daemon.request(method, path, b"")
            problem(status, headers, body, 405, "method_not_allowed", f"jobs: {method} {path}")
            check(headers.get("allow") == allow, f"jobs: {method} {path} Allow: {allow}",
                  headers.get("allow"))

        # Bad requests create no job.
        stored = metric(scrape(daemon, "jobs stored"), "halfway_stored_jobs")
        status, headers, body = daemon.request(
            "POST", "/v1/jobs", b'{"objects": [{"mesh": {"sphere": {"radius": -1}}}]}',
            {"Content-Type": "application/json"})
        document = problem(status, headers, body, 400, "invalid_value", "jobs: invalid scene")
        check(document.get("pointer") == "/objects/0/mesh/sphere/radius", "jobs: 400 pointer",
              document.get("pointer"))
        problem(*daemon.request("POST", "/v1/jobs", default_scene.encode(),
                                {"Content-Type": "text/plain"}),
                415, "unsupported_media_type", "jobs: 415")
        problem(*daemon.request("POST", "/v1/jobs", default_scene.encode(),
                                {"Content-Type": "application/json", "Accept": "image/gif"}),
                406, "not_acceptable", "jobs: 406")
        check(metric(scrape(daemon, "jobs stored after"), "halfway_stored_jobs") == stored,
              "jobs: refused requests store nothing")

        # A job past its deadline fails with deadline_exceeded; its image is 504.
        late_id = post_job(daemon, slow_scene(), {"Halfway-Deadline-Ms": "300"})[2].get("id", "")
        check_job_failed(wait_for_job(daemon, late_id), "deadline_exceeded",
                         "jobs: a job past its deadline failed with deadline_exceeded")
        problem(*daemon.request("GET", f"/v1/jobs/{late_id}/image"), 504, "deadline_exceeded",
                "jobs: the image of a job past its deadline")
    finally:
        check(daemon.stop() == 0, "jobs daemon exits 0 on SIGTERM")
        if failed:
            print("--- halfwayd stderr (jobs) ---\n" + daemon.stderr()[-3000:])


def check_retention(binary, halfway, scratch):
    """Results go after result_retention_s, and past result_retention_bytes by LRU."""
    daemon = Daemon(binary, "--workers=1", "--result-retention-s=2")
    try:
        scene = scene_with(64, 64)
        job_id = post_job(daemon, scene)[2].get("id", "")
        check(wait_for_job(daemon, job_id).get("status") == "done", "retention: job done")
        ended = time.monotonic()
        check(daemon.request("GET", f"/v1/jobs/{job_id}/image")[0] == 200,
              "retention: the image is there at first")
        # Reading it does not keep it: still 404 two seconds after it ended.
        while time.monotonic() < ended + 1.5:
            daemon.request("GET", f"/v1/jobs/{job_id}")
            time.sleep(0.1)
        check(wait_until(lambda: daemon.request("GET", f"/v1/jobs/{job_id}")[0] == 404, 3),
              "retention: 404 after result_retention_s")
        check(metric(scrape(daemon, "retention time"), "halfway_result_store_bytes") == 0,
              "retention: the store is empty again")
    finally:
        daemon.stop()

    scenes = [scene_with(48 + 8 * i, 40, 1, 0.3 + 0.2 * i) for i in range(3)]
    sizes = [len(offline_render(halfway, s, scratch, f"r{i}")) for i, s in enumerate(scenes)]
    overhead = 512  # job_store::record_overhead_bytes
    budget = sizes[0] + sizes[2] + 2 * overhead + min(sizes) // 2
    daemon = Daemon(binary, "--workers=1", f"--result-retention-bytes={budget}")
    try:
        ids = []
        for scene in scenes[:2]:
            ids.append(post_job(daemon, scene)[2].get("id", ""))
            wait_for_job(daemon, ids[-1])
        check(daemon.request("GET", f"/v1/jobs/{ids[0]}/image")[0] == 200,
              "retention: read the first result")
        ids.append(post_job(daemon, scenes[2])[2].get("id", ""))
        check(wait_for_job(daemon, ids[2]).get("status") == "done", "retention: third job done")
        statuses = [daemon.request("GET", f"/v1/jobs/{i}/image")[0] for i in ids]
        check(statuses == [200, 404, 200],
              "retention: over the byte budget the least recently read result went", statuses)
        store = metric(scrape(daemon, "retention bytes"), "halfway_result_store_bytes")
        check(store == sizes[0] + sizes[2] + 2 * overhead,
              "retention: result_store_bytes is the images kept plus their overhead",
              f"{store} vs {sizes}")
        # An image larger than the whole budget fails with too_large rather than vanishing.
        big = post_job(daemon, scene_with(512, 512, 1))[2].get("id", "")
        document = wait_for_job(daemon, big)
        if len(offline_render(halfway, scene_with(512, 512, 1), scratch, "big")) > budget:
            check_job_failed(document, "too_large",
                             "retention: an image past the whole budget fails with too_large")
            problem(*daemon.request("GET", f"/v1/jobs/{big}/image"), 413, "too_large",
                    "retention: its image is 413")
        else:
            check(False, "retention: the big scene must be larger than the budget")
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
        if failed:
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


def check_result_cache(binary, halfway, default_scene, scratch):
    """An identical /v1/render is answered from the result cache: the same bytes and ETag."""
    expected = offline_render(halfway, default_scene, scratch, "cache")
    daemon = Daemon(binary, "--workers=1", result_cache=True)
    try:
        before = scrape(daemon, "cache before")
        first = daemon.render(default_scene)
        second = daemon.render(json.dumps(json.loads(default_scene), indent=3))  # respelled
        check(first[0] == 200 and first[2] == expected and first[1].get("halfway-cache") == "miss",
              "cache: the first render is a miss", first[1].get("halfway-cache"))
        check(second[0] == 200 and second[2] == expected and
              second[1].get("halfway-cache") == "hit",
              "cache: a respelled repeat is a hit with the same bytes",
              second[1].get("halfway-cache"))
        check(second[1].get("etag") == first[1].get("etag"), "cache: the same ETag")
        check(re.fullmatch(r"cache;dur=[\d.]+", second[1].get("server-timing", "")) is not None,
              "cache: Server-Timing says cache", second[1].get("server-timing"))
        tiff = daemon.render(default_scene, {"Accept": "image/tiff"})
        check(tiff[1].get("halfway-cache") == "miss", "cache: another format is another entry")
        after = scrape(daemon, "cache after")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(moved("halfway_cache_hits_total", cache="result") == 1 and
              moved("halfway_cache_misses_total", cache="result") == 2,
              "cache: /metrics counts 1 hit and 2 misses")
        check(moved("halfway_jobs_total", status="done") == 2, "cache: a hit is no job")
        check(metric(after, "halfway_result_cache_bytes") >= len(expected) + len(tiff[2]) + 512,
              "cache: result_cache_bytes counts both", metric(after, "halfway_result_cache_bytes"))
    finally:
        check(daemon.stop() == 0, "cache daemon exits 0")
    # A budget smaller than the image keeps nothing.
    daemon = Daemon(binary, "--workers=1", "--result-cache-bytes=1000", result_cache=True)
    try:
        daemon.render(default_scene)
        check(daemon.render(default_scene)[1].get("halfway-cache") == "miss",
              "cache: an image past the budget is not kept")
        check(metric(scrape(daemon, "small cache"), "halfway_result_cache_bytes") == 0,
              "cache: nothing charged")
    finally:
        daemon.stop()


def check_single_flight(binary, halfway, scratch):
    """Identical scenes in flight at once are rendered once; every client gets the image."""
    daemon = Daemon(binary, "--workers=1")

    def scene(red):
        return slow_scene(512, 500, red)

    try:
        first = scene(0.9)
        expected = offline_render(halfway, first, scratch, "flight")
        before = scrape(daemon, "flight before")
        leader, leader_result = in_background(daemon.render, first)
        check(wait_until(lambda: busy_workers(daemon) == 1, 10), "flight: the leader renders")
        followers = [in_background(daemon.render, first) for _ in range(3)]
        leader.join(60)
        for thread, _ in followers:
            thread.join(60)
        status, headers, image = leader_result[0]
        check(status == 200 and image == expected and headers.get("halfway-cache") == "miss",
              "flight: the leader gets its image, a miss", (status, headers.get("halfway-cache")))
        for i, (_, result) in enumerate(followers):
            status, headers, image = result[0]
            check(status == 200 and image == expected, f"flight: follower {i} gets the bytes",
                  status)
            check(headers.get("halfway-cache") == "joined" and
                  re.fullmatch(r"flight;dur=[\d.]+", headers.get("server-timing", "")) is not None,
                  f"flight: follower {i} says it joined",
                  (headers.get("halfway-cache"), headers.get("server-timing")))
            check(headers.get("etag") == leader_result[0][1].get("etag"),
                  f"flight: follower {i} has the leader's ETag")
        after = scrape(daemon, "flight after")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(moved("halfway_jobs_total", status="done") == 1, "flight: four clients, one job",
              moved("halfway_jobs_total", status="done"))
        check(moved("halfway_cache_hits_total", cache="flight") == 3 and
              moved("halfway_cache_misses_total", cache="flight") == 1,
              "flight: /metrics counts 3 joins and 1 lead")

        # A leader that goes away does not take its followers with it: the job is cancelled
        # and a follower renders for itself.
        second = scene(0.7)
        expected = offline_render(halfway, second, scratch, "flight-2")
        body = second.encode()
        with socket.create_connection((daemon.host, daemon.port), timeout=10) as sock:
            sock.sendall(b"POST /v1/render HTTP/1.1\r\nHost: x\r\n"
                         b"Content-Type: application/json\r\n" +
                         f"Content-Length: {len(body)}\r\n\r\n".encode() + body)
            check(wait_until(lambda: busy_workers(daemon) == 1, 10),
                  "flight: the leader that will leave renders")
            follower, follower_result = in_background(daemon.render, second)
            check(wait_until(lambda: metric(scrape(daemon, "joined"), "halfway_cache_hits_total",
                                            cache="flight") == 4, 10), "flight: a follower joined")
        follower.join(60)
        status, headers, image = follower_result[0]
        check(status == 200 and image == expected and headers.get("halfway-cache") == "miss",
              "flight: the follower of a leader that left renders for itself: the image, a miss",
              (status, headers.get("halfway-cache")))
        samples = scrape(daemon, "flight left")
        check(metric(samples, "halfway_jobs_cancelled_total", reason="disconnect") == 1,
              "flight: the leader's job counted cancelled")

        # A deadline is the leader's own.
        third = scene(0.5)
        leader, leader_result = in_background(daemon.render, third, {"Halfway-Deadline-Ms": "300"})
        check(wait_until(lambda: busy_workers(daemon) == 1, 10), "flight: the hasty leader runs")
        status, headers, image = daemon.render(third)
        leader.join(60)
        problem(*leader_result[0], 504, "deadline_exceeded", "flight: the hasty leader")
        check(status == 200 and image.startswith(PNG_SIGNATURE),
              "flight: its follower with the default deadline gets the image", status)
    finally:
        check(daemon.stop() == 0, "flight daemon exits 0")
        if failed:
            print("--- halfwayd stderr (flight) ---\n" + daemon.stderr()[-3000:])


def grid_scene(n, light_x, lift=0.0):
    """An explicit n x n grid mesh (2 (n - 1)^2 triangles); n = 60 is about 90 KB of JSON,
    past the mesh cache's 64 KiB threshold."""
    positions = [v for i in range(n) for j in range(n)
                 for v in (j / (n - 1) - 0.5, i / (n - 1) - 0.5, lift + 0.05 * ((i * j) % 7) / 7)]
    triangles = [v for i in range(n - 1) for j in range(n - 1)
                 for a in (i * n + j,) for v in (a, a + 1, a + n + 1, a, a + n + 1, a + n)]
    return json.dumps({
        "image": {"width": 128, "height": 128},
        "camera": {"eye": [0, -1, 1.5]},
        "lights": [{"position": [light_x, 2, 3, 1], "specular": [1, 1, 1]}],
        "objects": [{"mesh": {"positions": positions, "triangles": triangles},
                     "material": {"diffuse": [0.7, 0.6, 0.5], "specular": [0.5, 0.5, 0.5],
                                  "shininess": 30}},
                    {"mesh": {"sphere": {"slices": 40}},
                     "transform": [{"scale": [0.2, 0.2, 0.2]}]}],
    })


def check_geometry_caches(binary, halfway, scratch):
    """A light-only change reuses the parsed mesh and the uploaded geometry: the same pixels."""
    first, second = grid_scene(60, 1.0), grid_scene(60, -1.5)
    check(len(first) > 65536, "geometry: the grid's text is past the mesh cache threshold")
    expected = offline_render(halfway, second, scratch, "geometry")
    daemon = Daemon(binary, "--workers=1")
    try:
        check(daemon.render(first)[0] == 200, "geometry: the first render")
        before = scrape(daemon, "geometry before")
        status, _, image = daemon.render(second)
        after = scrape(daemon, "geometry after")

        def moved(name, **labels):
            return metric(after, name, **labels) - metric(before, name, **labels)

        check(status == 200 and image == expected,
              "geometry: the light-only change has the bytes of a render without caches", status)
        check(moved("halfway_cache_hits_total", cache="mesh") == 1 and
              moved("halfway_cache_misses_total", cache="mesh") == 0,
              "geometry: the mesh came parsed from the mesh cache")
        check(moved("halfway_cache_hits_total", cache="geometry") == 2 and
              moved("halfway_cache_misses_total", cache="geometry") == 0,
              "geometry: both objects drawn from uploaded geometry",
              moved("halfway_cache_hits_total", cache="geometry"))
        check(metric(after, "halfway_mesh_cache_bytes") > len(first),
              "geometry: mesh_cache_bytes holds the mesh's text and arrays",
              metric(after, "halfway_mesh_cache_bytes"))
        check(metric(after, "halfway_geometry_cache_bytes") > 59 * 59 * 2 * 12,
              "geometry: geometry_cache_bytes holds the buffers",
              metric(after, "halfway_geometry_cache_bytes"))
        # Another mesh (lifted): misses both, and still its own image.
        lifted = grid_scene(60, -1.5, 0.1)
        status, _, image = daemon.render(lifted)
        check(status == 200 and image == offline_render(halfway, lifted, scratch, "lifted"),
              "geometry: another mesh renders its own image")
        samples = scrape(daemon, "geometry lifted")
        check(metric(samples, "halfway_cache_misses_total", cache="mesh") == 2,
              "geometry: another mesh is a mesh-cache miss")
    finally:
        check(daemon.stop() == 0, "geometry daemon exits 0")
    daemon = Daemon(binary, "--workers=1", "--mesh-cache-bytes=0", "--geometry-cache-bytes=0")
    try:
        daemon.render(first)
        status, _, image = daemon.render(second)
        samples = scrape(daemon, "geometry off")
        check(status == 200 and image == expected, "geometry off: the same bytes")
        check(metric(samples, "halfway_cache_hits_total", cache="mesh") == 0 and
              metric(samples, "halfway_cache_hits_total", cache="geometry") == 0 and
              metric(samples, "halfway_mesh_cache_bytes") == 0 and
              metric(samples, "halfway_geometry_cache_bytes") == 0,
              "geometry off: no hits, nothing kept")
    finally:
        daemon.stop()


HALFWAY_ERROR = re.compile(r"max=(\d+(?:\.\d+)?(?:e[+-]?\d+)?), rms=(\d+(?:\.\d+)?(?:e[+-]?\d+)?)")


def check_shading_error_header(daemon, default_scene):
    """Halfway-Error on every image answer: a prediction for primitives (rendered, cached, and a
    job's image alike), "unknown" for an explicit mesh."""
    status, headers, _ = daemon.render(default_scene)
    value = headers.get("halfway-error", "")
    match = HALFWAY_ERROR.fullmatch(value)
    check(status == 200 and match is not None, "Halfway-Error: max=..., rms=... on a render",
          value)
    if match:
        check(float(match.group(2)) <= float(match.group(1)),
              "Halfway-Error: rms <= max", value)
    status, headers, _ = daemon.render(default_scene)
    check(headers.get("halfway-error") == value,
          f"Halfway-Error: the same on a second answer ({headers.get('halfway-cache')})",
          headers.get("halfway-error"))
    mesh = json.loads(default_scene)
    mesh["objects"][0]["mesh"] = {"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1, 2]}
    status, headers, body = daemon.render(json.dumps(mesh))
    check(status == 200 and headers.get("halfway-error") == "unknown",
          "Halfway-Error: unknown for an explicit mesh", f"{status} {headers.get('halfway-error')} {body[:200]}")
    _, _, created = post_job(daemon, default_scene)
    job_id = created.get("id", "0" * 32)
    wait_for_job(daemon, job_id)
    status, headers, _ = daemon.request("GET", f"/v1/jobs/{job_id}/image")
    check(status == 200 and headers.get("halfway-error") == value,
          "Halfway-Error: on a job's image too", f"{status} {headers.get('halfway-error')}")


CORS_EXPOSED = {"server-timing", "etag", "halfway-error", "halfway-cache", "location",
                "retry-after"}


def check_cors(binary, default_scene):
    """--cors-origin: off by default; a listed origin gets Allow-Origin and Expose-Headers, one
    not listed gets neither; * allows any; OPTIONS is the preflight, from the route table."""
    json_post = {"Content-Type": "application/json"}
    allowed, other = "http://editor.example:8000", "https://elsewhere.example"
    daemon = Daemon(binary, "--workers=1")
    try:
        status, headers, _ = daemon.render(default_scene, {"Origin": allowed})
        check(status == 200 and not any(h.startswith("access-control-") for h in headers)
              and "vary" not in headers,
              "CORS off by default: no Access-Control-* and no Vary", headers)
        status, headers, _ = daemon.request("OPTIONS", "/v1/render", headers={
            "Origin": allowed, "Access-Control-Request-Method": "POST"})
        check(status == 405, "CORS off by default: OPTIONS is 405", status)
    finally:
        daemon.stop()
    bad = subprocess.run([binary, "--cors-origin", "http://a.example/path"], capture_output=True,
                         timeout=30)
    check(bad.returncode == 2 and b"cors-origin" in bad.stderr,
          "--cors-origin with a path: exit 2 naming the flag", bad.stderr[-200:])
    daemon = Daemon(binary, "--workers=1", "--cors-origin", allowed,
                    "--cors-origin=http://second.example")
    try:
        status, headers, _ = daemon.render(default_scene, {"Origin": allowed})
        exposed = {h.strip().lower() for h in
                   headers.get("access-control-expose-headers", "").split(",")}
        check(status == 200 and headers.get("access-control-allow-origin") == allowed,
              "CORS: a listed origin is echoed in Access-Control-Allow-Origin", headers)
        check(CORS_EXPOSED <= exposed, "CORS: Expose-Headers has the headers a page reads",
              sorted(CORS_EXPOSED - exposed))
        check("Origin" in headers.get("vary", ""), "CORS: Vary: Origin", headers.get("vary"))
        status, headers, _ = daemon.request("GET", "/healthz",
                                            headers={"Origin": "http://second.example"})
        check(headers.get("access-control-allow-origin") == "http://second.example",
              "CORS: the second --cors-origin is allowed too", headers)
        status, headers, _ = daemon.render(default_scene, {"Origin": other})
        check(status == 200 and "access-control-allow-origin" not in headers
              and "Origin" in headers.get("vary", ""),
              "CORS: an origin not listed gets no Allow-Origin (but Vary: Origin)", headers)
        # A problem document is readable cross-origin too (the page shows its errors[]).
        status, headers, _ = daemon.request("POST", "/v1/render", b"{",
                                            dict(json_post, Origin=allowed))
        check(status == 400 and headers.get("access-control-allow-origin") == allowed,
              "CORS: a 400 problem answer carries Allow-Origin", f"{status} {headers}")
        status, headers, body = daemon.request("OPTIONS", "/v1/render", headers={
            "Origin": allowed, "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "content-type, halfway-deadline-ms"})
        methods = {m.strip() for m in headers.get("access-control-allow-methods", "").split(",")}
        requested = {h.strip().lower() for h in
                     headers.get("access-control-allow-headers", "").split(",")}
        check(status == 204 and body == b"", "CORS preflight: 204, no body", status)
        check(methods == {"POST"}, "CORS preflight: Allow-Methods is the route's", methods)
        check({"content-type", "halfway-deadline-ms", "if-none-match"} <= requested,
              "CORS preflight: Allow-Headers has what the page sends", requested)
        check(headers.get("access-control-max-age", "").isdigit(), "CORS preflight: Max-Age",
              headers.get("access-control-max-age"))
        check(headers.get("access-control-allow-origin") == allowed,
              "CORS preflight: Allow-Origin", headers)
        status, headers, _ = daemon.request("OPTIONS", "/v1/jobs/0123/image", headers={
            "Origin": allowed, "Access-Control-Request-Method": "GET"})
        allow = {m.strip() for m in headers.get("allow", "").split(",")}
        check(status == 204 and allow == {"GET", "HEAD", "OPTIONS"},
              "CORS preflight: Allow of a templated route from the route table", headers)
        status, headers, _ = daemon.request("OPTIONS", "/v1/render", headers={
            "Origin": other, "Access-Control-Request-Method": "POST"})
        check("access-control-allow-origin" not in headers,
              "CORS preflight from an origin not listed: no Allow-Origin", headers)
        status, _, _ = daemon.request("OPTIONS", "/no/such/route", headers={"Origin": allowed})
        check(status == 404, "CORS preflight of no route: 404", status)
    finally:
        daemon.stop()
    daemon = Daemon(binary, "--workers=1", "--cors-origin=*")
    try:
        status, headers, _ = daemon.request("GET", "/v1/info", headers={"Origin": other})
        check(headers.get("access-control-allow-origin") == "*",
              "CORS with *: any origin, Allow-Origin *", headers)
    finally:
        daemon.stop()


def check_static(binary, default_scene, scratch):
    web = os.path.join(ROOT, "clients", "web")
    with open(os.path.join(web, "index.html"), "rb") as file:
        index = file.read()
    with open(os.path.join(ROOT, "CMakeLists.txt"), "rb") as file:
        secret = file.read()
    daemon = Daemon(binary, "--static", web, "--workers=1")
    try:
        status, headers, body = daemon.request("GET", "/")
        check(status == 200 and headers.get("content-type") == "text/html; charset=utf-8",
              "--static: GET / 200 text/html", f"{status} {headers.get('content-type')}")
        check(b"halfway" in body and body == index, "--static: / is clients/web/index.html")
        check(daemon.request("GET", "/index.html")[2] == index, "--static: /index.html")
        status, headers, body = daemon.request("HEAD", "/")
        check(status == 200 and body == b"" and headers.get("content-length") == str(len(index)),
              "--static: HEAD /")
        for path in ("/../CMakeLists.txt", "/%2e%2e/CMakeLists.txt", "/..%2fCMakeLists.txt",
                     "//etc/passwd", "/%2E%2E/%2E%2E/etc/passwd", "/.%2e/CMakeLists.txt",
                     "/..\\CMakeLists.txt", "/%5c..%5cCMakeLists.txt", "/index.html%00",
                     "/%00", "/./index.html", "/%2fetc%2fpasswd", "/%zz", "/nope.html"):
            status, headers, body = daemon.request("GET", path)
            check(status in (400, 404) and secret not in body and b"root:" not in body,
                  f"--static: {path} refused", f"{status} {body[:80]}")
        status, headers, body = daemon.request("GET", "/v1/default-scene.json")
        check(status == 200 and json.loads(body) == json.loads(default_scene),
              "--static: /v1/default-scene.json parses and is the embedded scene")
        check(daemon.request("GET", "/healthz")[0] == 200, "--static: the API is still there")
    finally:
        check(daemon.stop() == 0, "daemon with --static exits 0 on SIGTERM")

    # Symlinks: one inside the folder is served, one that leaves it is not.
    folder = os.path.join(scratch, "web")
    os.mkdir(folder)
    with open(os.path.join(folder, "inside.json"), "w") as file:
        file.write("{}")
    os.symlink("inside.json", os.path.join(folder, "link-in.json"))
    os.symlink(os.path.join(ROOT, "CMakeLists.txt"), os.path.join(folder, "link-out.txt"))
    os.symlink(ROOT, os.path.join(folder, "up"))
    daemon = Daemon(binary, "--static=" + folder, "--workers=1")
    try:
        status, headers, body = daemon.request("GET", "/link-in.json")
        check(status == 200 and body == b"{}" and headers.get("content-type") == "application/json",
              "--static: a symlink inside the folder is served", status)
        for path in ("/link-out.txt", "/up/CMakeLists.txt", "/"):
            status, headers, body = daemon.request("GET", path)
            check(status == 404 and secret not in body, f"--static: {path} is 404", status)
    finally:
        daemon.stop()
    missing = subprocess.run([binary, "--static", os.path.join(scratch, "none")],
                             capture_output=True, timeout=30)
    check(missing.returncode == 2, "--static with no such folder: exit 2", missing.returncode)


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    binary, halfway = sys.argv[1], sys.argv[2]
    with open(DEFAULT_SCENE_PATH) as file:
        default_scene = file.read()
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        daemon = Daemon(binary, "--workers=1")
        try:
            check_basics(daemon, halfway, default_scene, scratch)
            check_lossy_formats(daemon, default_scene)
            check_shading_error_header(daemon, default_scene)
        finally:
            check(daemon.stop() == 0, "daemon exits 0 on SIGTERM")
            if failed:
                print("--- halfwayd stderr ---\n" + daemon.stderr()[-4000:])
        check_body_limit_and_workers(binary, halfway, default_scene, scratch)
        check_static(binary, default_scene, scratch)
        check_cors(binary, default_scene)
        check_jobs(binary, halfway, default_scene, scratch)
        check_retention(binary, halfway, scratch)
        check_deadlines_and_disconnect(binary, halfway, default_scene, scratch)
        check_canary_and_restart(binary, halfway, default_scene, scratch)
        check_result_cache(binary, halfway, default_scene, scratch)
        check_single_flight(binary, halfway, scratch)
        check_geometry_caches(binary, halfway, scratch)
    check_queue_full_and_drain(binary)
    print(f"daemon: {passed} passed, {failed} failed ({time.monotonic() - started:.1f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
