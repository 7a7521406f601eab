"""What the integration scripts share: halfwayd on an ephemeral port (Daemon), the one check()
with its counts, problem documents, raw exchanges, jobs, scenes, and /metrics scraped and parsed
line by line and by the Prometheus client library's strict exposition parser (Debian's
python3-prometheus-client). Standard library otherwise; decoded_size uses Pillow (python3-pil).
"""

import http.client
import json
import os
import re
import signal
import socket
import subprocess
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
