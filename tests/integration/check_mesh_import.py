#!/usr/bin/python3
"""Model bodies of POST /v1/meshes, as a client sees them (docs/import.md, "As a mesh upload").

usage: check_mesh_import.py HALFWAYD

- OBJ, STL, PLY and GLB bodies made here (tests/integration/cli/model_files.py) each get 201 with an id and
  Location; GET reports the triangles and the bounds the file has (the GLB's node transforms
  applied); the same model again is 200 with the same id; a scene that names the id renders
  the model (pixels other than the background), with the default importer found next to the
  daemon in the build tree.
- A malformed model is 422 bad_model with the importer's reason; a hostile one (a PLY header
  declaring three billion vertices) is a bounded 422 bad_model, and /healthz answers while and
  after it is imported; /metrics counts each import by outcome.
- Each bound, with a daemon of its own: --import-timeout-ms against a stand-in importer that
  sleeps (killed; /healthz answers meanwhile), --import-memory-mib against a 300 x 300 grid,
  --import-max-output-bytes, --import-concurrency=1 (two slow uploads take twice as long as
  one), a crashing stand-in (signal 11), --max-body-bytes (413 before the importer runs), the
  real importer on a PLY its reader never finishes (killed at --import-timeout-ms), and
  --importer naming no program (halfwayd refuses to start).
Reuses daemon_support.py's helpers. Standard library only.
"""

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parent / "cli"))
sys.path.insert(0, str(Path(__file__).resolve().parent / "examples"))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check, metric, problem, scrape  # noqa: E402
from check_examples import read_png  # noqa: E402
from model_files import CUBE_OBJ, HOUSE_PLY, TETRAHEDRON_STL, quad_glb  # noqa: E402

BILLIONS_PLY = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3000000000\n"
                b"property float x\nproperty float y\nproperty float z\nend_header\n"
                + b"\0" * 64)
# A PLY header cut off in a property line: Debian's Assimp 5.2 reads it for ever (found by
# fuzz_model_import on 2026-12-18; the worker alone was still busy after 60 s), so only the
# importer's time bound ends it.
ENDLESS_PLY = (b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
               b"property float z\nelement face 2\npropert")


def upload(daemon, body, content_type, timeout=120):
    if isinstance(body, str):
        body = body.encode()
    return daemon.request("POST", "/v1/meshes", body, {"Content-Type": content_type}, timeout)


def grid_obj(n):
    lines = [f"v {i} {j} 0\n" for i in range(n) for j in range(n)]
    lines += [f"f {a} {a + 1} {a + n + 1} {a + n}\n"
              for a in (i * n + j + 1 for i in range(n - 1) for j in range(n - 1))]
    return "".join(lines)


def stand_in(folder, name, body):
    path = Path(folder) / name
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


def healthy(daemon):
    try:
        return daemon.request("GET", "/healthz", timeout=5)[0] == 200
    except OSError:
        return False


def scene_naming(mesh_id):
    return json.dumps({
        "image": {"width": 64, "height": 64, "background": [0, 0, 0, 1]},
        "camera": {"eye": [3, 2.5, 4], "at": [0, 0, 0], "up": [0, 1, 0], "fovy": 45},
        "lights": [{"position": [1, 2, 3, 0], "diffuse": [1, 1, 1, 1]}],
        "objects": [{"mesh": {"ref": mesh_id}}],
    })


def check_formats(binary):
    daemon = Daemon(binary)
    try:
        models = [
            ("obj", CUBE_OBJ.replace("mtllib cube.mtl\n", ""), "model/obj", 12,
             ([-1, -1, -1], [1, 1, 1])),
            ("stl", TETRAHEDRON_STL, "model/stl", 4, ([0, 0, 0], [1, 1, 1])),
            ("ply", HOUSE_PLY, "application/ply", 3, ([0, 0, 0], [1, 1.5, 0])),
            # The quad's corners 0..1, scaled by 2 under a parent moved by +1 in x.
            ("glb", quad_glb(), "model/gltf-binary", 2, ([1, 0, 0], [3, 2, 0])),
        ]
        for name, body, content_type, triangles, (low, high) in models:
            status, headers, data = upload(daemon, body, content_type)
            check(status == 201, f"{name}: 201", f"{status} {data[:300]!r}")
            if status != 201:
                continue
            facts = json.loads(data)
            mesh_id = facts.get("id", "")
            check(mesh_id.startswith("sha256:"), f"{name}: an id", facts)
            check(headers.get("location") == "/v1/meshes/" + mesh_id, f"{name}: Location",
                  headers.get("location"))
            check(facts.get("triangles") == triangles, f"{name}: {triangles} triangles", facts)
            bounds = facts.get("bounds", {})
            check(bounds.get("min") == low and bounds.get("max") == high,
                  f"{name}: the bounds the file has", bounds)
            status, _, data = daemon.request("GET", "/v1/meshes/" + mesh_id)
            check(status == 200 and json.loads(data).get("triangles") == triangles,
                  f"{name}: GET reports it", f"{status} {data[:200]!r}")
            status, _, again = upload(daemon, body, content_type)
            check(status == 200 and json.loads(again).get("id") == mesh_id,
                  f"{name}: the same model again is 200 with the same id",
                  f"{status} {again[:200]!r}")
            status, headers, image = daemon.render(scene_naming(mesh_id))
            check(status == 200 and headers.get("content-type") == "image/png",
                  f"{name}: a scene naming it renders", f"{status} {image[:300]!r}")
            if status == 200:
                width, height, pixels = read_png(image)
                lit = sum(1 for i in range(0, len(pixels), 4) if pixels[i:i + 3] != b"\0\0\0")
                check(lit > 20, f"{name}: the model is drawn", f"{lit} of {width * height}")

        status, headers, data = upload(daemon, b"these bytes are no STL at all", "model/stl")
        document = problem(status, headers, data, 422, "bad_model", "malformed STL")
        check("cannot be imported" in document.get("detail", ""), "malformed STL: the reason",
              document)
        status, headers, data = upload(daemon, "v 0 0 0\nv 1 0 0\nl 1 2\n", "model/obj")
        document = problem(status, headers, data, 422, "bad_model", "OBJ of lines only")
        check("no faces" in document.get("detail", ""), "lines only: the reason", document)

        started = time.monotonic()
        answers = []
        thread = threading.Thread(
            target=lambda: answers.append(upload(daemon, BILLIONS_PLY, "application/ply")))
        thread.start()
        check(healthy(daemon), "hostile PLY: /healthz answers meanwhile")
        thread.join(120)
        elapsed = time.monotonic() - started
        if answers:
            status, headers, data = answers[0]
            problem(status, headers, data, 422, "bad_model", "PLY declaring 3e9 vertices")
        check(bool(answers) and elapsed < 60, "hostile PLY: answered, bounded",
              f"{elapsed:.1f} s")
        check(healthy(daemon), "hostile PLY: /healthz answers after")
        check(daemon.process.poll() is None, "the daemon lives")
        samples = scrape(daemon, "imports")
        counted = {outcome: metric(samples, "halfway_model_imports_total", outcome=outcome)
                   for outcome in ("imported", "refused", "stopped", "not_started")}
        check(counted == {"imported": 8, "refused": 2, "stopped": 1, "not_started": 0},
              "halfway_model_imports_total by outcome", counted)
        check(metric(samples, "halfway_model_import_seconds_count") == 11,
              "halfway_model_import_seconds counts every import",
              metric(samples, "halfway_model_import_seconds_count"))
    finally:
        check(daemon.stop() == 0, "formats: daemon exits 0")
        if daemon_support.failed:
            print("--- halfwayd stderr (formats) ---\n" + daemon.stderr()[-3000:])


def check_bounds(binary, scratch):
    sleeper = stand_in(scratch, "sleeps", "sleep 30")
    daemon = Daemon(binary, f"--importer={sleeper}", "--import-timeout-ms=700",
                    "--import-concurrency=1")
    try:
        started = time.monotonic()
        answers = []
        threads = [threading.Thread(target=lambda: answers.append(
            upload(daemon, CUBE_OBJ, "model/obj"))) for _ in range(2)]
        for thread in threads:
            thread.start()
        check(healthy(daemon), "timeout: /healthz answers while importers sleep")
        for thread in threads:
            thread.join(60)
        elapsed = time.monotonic() - started
        check(len(answers) == 2, "timeout: both answered")
        for status, headers, data in answers:
            document = problem(status, headers, data, 422, "bad_model", "sleeping importer")
            check("--import-timeout-ms=700" in document.get("detail", ""),
                  "timeout: detail names the bound", document)
        # One at a time: the second waits for the first to be killed.
        check(1.3 < elapsed < 20, "--import-concurrency=1: one after the other",
              f"{elapsed:.2f} s")
    finally:
        check(daemon.stop() == 0, "timeout: daemon exits 0")

    crasher = stand_in(scratch, "crashes", "kill -SEGV $$")
    daemon = Daemon(binary, f"--importer={crasher}")
    try:
        status, headers, data = upload(daemon, CUBE_OBJ, "model/obj")
        document = problem(status, headers, data, 422, "bad_model", "crashing importer")
        check("signal 11" in document.get("detail", ""), "crash: the signal", document)
        check(healthy(daemon), "crash: the daemon lives")
    finally:
        check(daemon.stop() == 0, "crash: daemon exits 0")

    daemon = Daemon(binary, "--import-memory-mib=64", "--import-max-output-bytes=2000",
                    "--max-body-bytes=4000000")
    try:
        status, headers, data = upload(daemon, grid_obj(300), "model/obj")
        document = problem(status, headers, data, 422, "bad_model", "memory bound")
        check("--import-memory-mib=64" in document.get("detail", ""),
              "memory: detail names the bound", document)
        status, headers, data = upload(daemon, grid_obj(20), "model/obj")
        document = problem(status, headers, data, 422, "bad_model", "output bound")
        check("--import-max-output-bytes=2000" in document.get("detail", ""),
              "output: detail names the bound", document)
        status, headers, data = upload(daemon, "v 0 0 0\n" * 600000, "model/obj")
        problem(status, headers, data, 413, "too_large", "body past --max-body-bytes")
        status, _, data = upload(daemon, CUBE_OBJ.replace("mtllib cube.mtl\n", ""), "model/obj")
        check(status == 201, "bounds: a small model still imports", f"{status} {data[:200]!r}")
    finally:
        check(daemon.stop() == 0, "memory: daemon exits 0")

    # The real importer on a file its reader never finishes: killed at the bound, the daemon
    # unharmed, the import counted as stopped.
    daemon = Daemon(binary, "--import-timeout-ms=1500")
    try:
        started = time.monotonic()
        status, headers, data = upload(daemon, ENDLESS_PLY, "application/ply")
        elapsed = time.monotonic() - started
        document = problem(status, headers, data, 422, "bad_model", "endless PLY")
        check("--import-timeout-ms=1500" in document.get("detail", "") and elapsed < 20,
              "endless PLY: killed at the time bound", f"{elapsed:.2f} s: {document}")
        check(healthy(daemon), "endless PLY: the daemon lives")
        check(metric(scrape(daemon, "endless"), "halfway_model_imports_total",
                     outcome="stopped") == 1, "endless PLY: counted as stopped")
    finally:
        check(daemon.stop() == 0, "endless PLY: daemon exits 0")

    refused = subprocess.run([binary, "--port", "0", "--importer=/nonexistent/importer"],
                             capture_output=True, text=True, timeout=60)
    check(refused.returncode == 2 and "--importer" in refused.stderr,
          "--importer naming no program: halfwayd does not start",
          f"{refused.returncode}: {refused.stderr}")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        check_formats(binary)
        check_bounds(binary, scratch)
    print(f"mesh_import: {daemon_support.passed} passed, {daemon_support.failed} failed "
          f"({time.monotonic() - started:.1f} s)")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
