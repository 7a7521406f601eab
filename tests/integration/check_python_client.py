#!/usr/bin/python3
"""clients/python (halfway_client) against a real daemon: halfwayd on an ephemeral port.

usage: check_python_client.py HALFWAYD

The API: render from a dict, a JSON text and a path (same bytes, same ETag), Server-Timing,
Halfway-Error and Halfway-Cache on the result, HalfwayError's status, code, pointer, detail and
errors from bad scenes and a bad deadline, validate (the ETag, nothing rendered), jobs (submit,
image before done is 409 not_ready, cancel, wait, image, removal), 503 queue_full retried after
Retry-After until it succeeds and raised with retries=0 (--workers=1 --queue-capacity=1 and
slow scenes); the CLI: one scene to a file, several into a folder with --concurrency, an
invalid scene exiting 1 with its code, pointer and detail; `pip install` of the package,
offline; `mypy --strict` on it; and a kept-alive connection that the daemon closed while idle
(--idle-timeout-ms=300) reopened. Reuses daemon_support.py's daemon and checks. Standard library
only.
"""

import http.client
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, busy_workers, check, wait_until  # noqa: E402

CLIENT_ROOT = os.path.join(daemon_support.ROOT, "clients", "python")
sys.path.insert(0, CLIENT_ROOT)
from halfway_client import Client, HalfwayError, PredictedError  # noqa: E402

BAD_ATTENUATION = {"objects": [{"mesh": {"sphere": {}}}],
                   "lights": [{"position": [1, 2, 3, 1], "attenuation": [0, 0, 0]}]}


def slow_scene(light_red):
    # About a second of one worker on llvmpipe: long enough to hold the queue full.
    return daemon_support.slow_scene(slices=1024, stacks=512, light_red=light_red)


def expect_error(call, status, code, what):
    """Runs call(); returns the HalfwayError it raised (checked for status and code) or None."""
    try:
        call()
    except HalfwayError as error:
        check(error.status == status and error.code == code, f"{what}: {status} {code}",
              f"got {error.status} {error.code}: {error.detail}")
        return error
    check(False, f"{what}: raises HalfwayError")
    return None


def check_render(client, default_scene, scratch):
    path = os.path.join(scratch, "default.json")
    with open(path, "w") as file:
        file.write(default_scene)
    from_path = client.render(path)
    from_text = client.render(default_scene)
    from_dict = client.render(json.loads(default_scene))
    check(from_path.startswith(daemon_support.PNG_SIGNATURE), "render: a PNG")
    check(from_path == from_text == from_dict and from_path.image == bytes(from_dict),
          "render: a path, a JSON text and a dict give the same bytes")
    check(from_path.etag and from_path.etag == from_text.etag == from_dict.etag,
          "render: the same ETag", (from_path.etag, from_dict.etag))
    check(from_path.media_type == "image/png", "render: media_type", from_path.media_type)
    check(set(from_path.server_timing) == {"queue", "render", "encode"} and
          from_path.server_timing["render"] > 0, "render: Server-Timing parsed on a render",
          from_path.server_timing)
    check(from_path.cache == "miss" and from_dict.cache == "hit" and
          set(from_dict.server_timing) == {"cache"}, "render: a repeat is a cache hit",
          (from_path.cache, from_dict.cache, from_dict.server_timing))
    predicted = from_path.halfway_error
    check(isinstance(predicted, PredictedError) and predicted.max >= predicted.rms > 0,
          "render: Halfway-Error parsed (max >= rms > 0 for the vertex-shaded sphere)",
          from_path.headers.get("halfway-error"))
    box = client.render({"objects": [{"mesh": {"box": {}}}], "image": {"width": 64, "height": 64}})
    check(box.headers.get("halfway-error") == "unknown" and box.halfway_error is None,
          "render: Halfway-Error unknown is None", box.headers.get("halfway-error"))
    tiff = client.render(default_scene, format="tiff")
    check(tiff.media_type == "image/tiff" and tiff[:2] in (b"II", b"MM"),
          "render: format='tiff' asks for and gets a TIFF", tiff.media_type)
    jpeg = client.render(default_scene, format="jpeg")
    check(jpeg.media_type == "image/jpeg" and jpeg[:3] == b"\xff\xd8\xff",
          "render: format='jpeg' asks for and gets a JPEG", jpeg.media_type)
    webp = client.render(default_scene, format="webp")
    check(webp.media_type == "image/webp" and webp[8:12] == b"WEBP",
          "render: format='webp' asks for and gets a WebP", webp.media_type)

    error = expect_error(lambda: client.render(BAD_ATTENUATION), 400, "invalid_value",
                         "render: zero attenuation")
    if error:
        check(error.pointer == "/lights/0/attenuation", "HalfwayError: pointer", error.pointer)
        check("attenuation" in error.detail and error.errors and
              error.errors[0]["pointer"] == "/lights/0/attenuation", "HalfwayError: detail, errors",
              (error.detail, error.errors))
        check("/lights/0/attenuation" in str(error), "HalfwayError: str names the pointer")
    two_faults = {"objects": [{"mesh": {"sphere": {"slicez": 3}}}], "camera": {"fovy": "wide"}}
    try:
        client.render(two_faults)
        error = None
    except HalfwayError as raised:
        error = raised
    check(error is not None and error.status == 400 and error.errors and
          (error.code, error.pointer) == (error.errors[0]["code"], error.errors[0]["pointer"]),
          "HalfwayError: code and pointer are the first of errors", error and error.errors)
    pointers = sorted(fault.get("pointer") for fault in (error.errors if error else []))
    check(pointers == ["/camera/fovy", "/objects/0/mesh/sphere/slicez"],
          "HalfwayError: errors lists every fault with its pointer", pointers)
    error = expect_error(lambda: client.render(default_scene, deadline_ms=0), 400,
                         "invalid_value", "render: deadline_ms=0")
    check(error is not None and error.pointer is None,
          "HalfwayError: a bad deadline has no pointer", error and error.pointer)
    expect_error(lambda: client.render("{\"objects\": [}"), 400, "invalid_json",
                 "render: not JSON")
    return from_path


def jobs_done(daemon):
    """halfway_jobs_total{status="done"}: every render a worker finished. Read alone, so that
    this test does not depend on the rest of the exposition (check_daemon checks that)."""
    _, _, body = daemon.request("GET", "/metrics")
    found = re.search(r'^halfway_jobs_total\{status="done"\} (\S+)$', body.decode(), re.M)
    return float(found.group(1)) if found else None


def check_validate(daemon, client, default_scene, rendered):
    check(client.validate(default_scene) == rendered.etag,
          "validate: a valid scene's ETag is its image's")
    before = jobs_done(daemon)
    unseen = daemon_support.scene_with(96, 96, light_red=0.25)
    etag = client.validate(unseen)
    after = jobs_done(daemon)
    check(before is not None and before >= 1 and after == before, "validate: renders nothing",
          (before, after))
    check(client.render(unseen).etag == etag, "validate: the ETag the render then has")
    error = expect_error(lambda: client.validate(BAD_ATTENUATION), 400, "invalid_value",
                         "validate: zero attenuation")
    check(error is not None and error.pointer == "/lights/0/attenuation",
          "validate: the pointer", error and error.pointer)


def check_jobs(client, default_scene, rendered):
    slow = client.submit(slow_scene(0.3))
    check(len(slow.id) == 32, "submit: a job id", slow.id)
    error = expect_error(slow.image, 409, "not_ready", "jobs: the image before the job is done")
    check(error is not None and error.retry_after == 1, "jobs: not_ready has Retry-After 1",
          error and error.retry_after)
    slow.cancel()
    check(slow.status()["status"] == "cancelled", "jobs: cancel makes it cancelled")
    expect_error(slow.image, 404, "not_found", "jobs: a cancelled job's image")

    job = client.submit(default_scene)
    ended = job.wait(60)
    check(ended["status"] == "done" and ended["id"] == job.id, "jobs: wait until done", ended)
    image = job.image()
    check(image == rendered and image.etag == rendered.etag,
          "jobs: the image is /v1/render's bytes and ETag")
    check({"queue", "render", "encode"} <= set(image.server_timing),
          "jobs: the image's Server-Timing", image.server_timing)
    again = client.job(job.id)
    check(again.status()["status"] == "done", "jobs: Client.job(id) finds it")
    job.cancel()  # an ended job is removed
    expect_error(job.status, 404, "not_found", "jobs: an ended job's DELETE removes it")
    started = time.monotonic()
    waiting = client.submit(slow_scene(0.35))
    try:
        waiting.wait(timeout=0.1)
        check(False, "jobs: wait(timeout) raises TimeoutError")
    except TimeoutError:
        check(time.monotonic() - started < 5, "jobs: wait(timeout) raises TimeoutError in time")
    waiting.cancel()


def fill_queue(daemon, url, light):
    """One slow render on the only worker and one queued behind it: the queue is full until
    the first ends. Returns the threads rendering them."""
    results = []

    def render(scene):
        with Client(url, retries=0) as own:
            results.append(len(own.render(scene)))

    first = threading.Thread(target=render, args=(slow_scene(light),))
    first.start()
    check(wait_until(lambda: busy_workers(daemon) == 1, 30), "queue: the worker took a job")
    second = threading.Thread(target=render, args=(slow_scene(light + 0.01),))
    second.start()
    check(wait_until(lambda: daemon.request("GET", "/readyz")[0] == 503, 30),
          "queue: /readyz 503 once the queue is full")
    return [first, second], results


def check_retries(binary):
    # A short idle timeout: the daemon closes a kept-alive connection under the client's feet.
    daemon = Daemon(binary, "--workers=1", "--queue-capacity=1", "--idle-timeout-ms=300")
    url = f"http://{daemon.host}:{daemon.port}"
    try:
        with Client(url, retries=0) as kept:
            kept.render(daemon_support.scene_with(32, 32, light_red=0.9))
            time.sleep(1.0)
            try:
                image = kept.render(daemon_support.scene_with(32, 32, light_red=0.95))
                check(image.startswith(daemon_support.PNG_SIGNATURE),
                      "keep-alive: a connection the daemon closed while idle is reopened")
            except (OSError, http.client.HTTPException) as error:
                check(False, "keep-alive: a connection the daemon closed while idle is reopened",
                      repr(error))
        threads, results = fill_queue(daemon, url, 0.5)
        patient = Client(url, retries=20, max_retry_wait=1.0)
        image = patient.render(daemon_support.scene_with(64, 64, light_red=0.6))
        check(patient.retried >= 1, "retries: the client met 503 and retried",
              patient.retried)
        check(image.startswith(daemon_support.PNG_SIGNATURE),
              "retries: and got the image in the end")
        for thread in threads:
            thread.join(60)
        check(len(results) == 2, "retries: the slow renders ended with their images")

        threads, _ = fill_queue(daemon, url, 0.7)
        impatient = Client(url, retries=0)
        small = daemon_support.scene_with(64, 64, light_red=0.8)
        error = expect_error(lambda: impatient.render(small),
                             503, "queue_full", "retries=0: a full queue raises")
        check(error is not None and error.retry_after == 1 and impatient.retried == 0,
              "retries=0: Retry-After 1 on the error, no retry", error and error.retry_after)
        for thread in threads:
            thread.join(60)
    finally:
        check(daemon.stop() == 0, "retry daemon exits 0")
        if daemon_support.failed:
            print("--- halfwayd stderr ---\n" + daemon.stderr()[-3000:])


def cli(url, *arguments):
    environment = dict(os.environ, PYTHONPATH=CLIENT_ROOT)
    return subprocess.run([sys.executable, "-m", "halfway_client", "--url", url, *arguments],
                          env=environment, capture_output=True, text=True, timeout=120)


def check_cli(url, client, default_scene, scratch):
    scenes = []
    for n in range(3):
        path = os.path.join(scratch, f"cli-{n}.json")
        with open(path, "w") as file:
            file.write(daemon_support.scene_with(80, 80, light_red=0.1 * (n + 1)))
        scenes.append(path)
    one = os.path.join(scratch, "one.png")
    done = cli(url, "render", scenes[0], "-o", one)
    check(done.returncode == 0 and os.path.isfile(one), "cli: render one scene to a file",
          done.stderr)
    if os.path.isfile(one):
        with open(one, "rb") as file:
            check(file.read() == client.render(scenes[0]), "cli: the file holds the image")
    folder = os.path.join(scratch, "many")
    done = cli(url, "render", *scenes, "-o", folder, "--concurrency", "3")
    written = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
    check(done.returncode == 0 and written == ["cli-0.png", "cli-1.png", "cli-2.png"],
          "cli: several scenes into a folder with --concurrency", (written, done.stderr))
    for name, scene in zip(written, scenes):
        with open(os.path.join(folder, name), "rb") as file:
            check(file.read() == client.render(scene), f"cli: {name} is its scene's image")

    bad = os.path.join(scratch, "bad.json")
    with open(bad, "w") as file:
        json.dump(BAD_ATTENUATION, file)
    done = cli(url, "render", bad, "-o", os.path.join(scratch, "bad.png"))
    check(done.returncode == 1, "cli: an invalid scene exits 1", done.returncode)
    check("invalid_value" in done.stderr and "/lights/0/attenuation" in done.stderr and
          "attenuation" in done.stderr.split("/lights/0/attenuation", 1)[-1],
          "cli: it prints the code, the pointer and the detail", done.stderr)
    check(not os.path.exists(os.path.join(scratch, "bad.png")), "cli: and writes no image")
    done = cli(url, "validate", bad)
    check(done.returncode == 1 and "/lights/0/attenuation" in done.stderr,
          "cli: validate of an invalid scene exits 1 with the pointer", done.stderr)

    done = cli(url, "submit", scenes[1])
    job_id = done.stdout.strip()
    check(done.returncode == 0 and len(job_id) == 32, "cli: submit prints the job id",
          done.stdout + done.stderr)
    done = cli(url, "status", "--wait", "60", job_id)
    check(done.returncode == 0 and json.loads(done.stdout or "{}").get("status") == "done",
          "cli: status --wait ends done", done.stdout + done.stderr)
    fetched = os.path.join(scratch, "fetched.png")
    done = cli(url, "fetch", job_id, "-o", fetched)
    check(done.returncode == 0 and os.path.isfile(fetched), "cli: fetch writes the image",
          done.stderr)
    if os.path.isfile(fetched):
        with open(fetched, "rb") as file:
            check(file.read() == client.render(scenes[1]), "cli: the fetched job's image")
    done = cli(url, "info")
    check(done.returncode == 0 and "renderer_version" in json.loads(done.stdout or "{}"),
          "cli: info prints /v1/info", done.stderr)
    done = cli(url, "status", "0" * 32)
    check(done.returncode == 1 and "not_found" in done.stderr, "cli: an unknown job exits 1",
          done.stderr)


def check_pip_install(scratch):
    """The pyproject builds offline with Debian's setuptools (no build isolation, no index)."""
    source = os.path.join(scratch, "source")
    shutil.copytree(CLIENT_ROOT, source, ignore=shutil.ignore_patterns("__pycache__", "build",
                                                                      "*.egg-info"))
    target = os.path.join(scratch, "installed")
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-index",
                           "--no-build-isolation", "--no-deps", "--target", target, source],
                          capture_output=True, text=True, timeout=120)
    check(done.returncode == 0, "pip install ./clients/python works offline", done.stderr[-2000:])
    package = os.path.join(target, "halfway_client")
    check(os.path.isfile(os.path.join(package, "py.typed")), "pip install: py.typed is installed")
    done = subprocess.run([sys.executable, "-c", "import halfway_client, sys; "
                           "sys.stdout.write(halfway_client.__file__)"],
                          env=dict(os.environ, PYTHONPATH=target), capture_output=True, text=True)
    check(done.returncode == 0 and done.stdout.startswith(package),
          "pip install: the installed package imports", done.stdout + done.stderr)


def check_types(scratch):
    """The package's type hints hold (it ships py.typed, so its users' checkers read them)."""
    done = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--cache-dir",
                           os.path.join(scratch, "mypy"), os.path.join(CLIENT_ROOT,
                                                                        "halfway_client")],
                          capture_output=True, text=True, timeout=180)
    check(done.returncode == 0, "mypy --strict halfway_client", (done.stdout + done.stderr)[-2000:])


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    with open(daemon_support.DEFAULT_SCENE_PATH) as file:
        default_scene = file.read()
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        daemon = Daemon(binary, "--workers=1", result_cache=True)
        url = f"http://{daemon.host}:{daemon.port}"
        try:
            with Client(url) as client:
                rendered = check_render(client, default_scene, scratch)
                check_validate(daemon, client, default_scene, rendered)
                check_jobs(client, default_scene, rendered)
                check(client.info()["workers"] == 1, "info: /v1/info as a dict")
                check_cli(url, client, default_scene, scratch)
        finally:
            check(daemon.stop() == 0, "daemon exits 0 on SIGTERM")
            if daemon_support.failed:
                print("--- halfwayd stderr ---\n" + daemon.stderr()[-3000:])
        check_retries(binary)
        check_pip_install(scratch)
        check_types(scratch)
    print(f"python_client: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
