#!/usr/bin/python3
"""Meshes uploaded once and named by reference (issue 15), as a client sees them.

usage: check_meshes.py HALFWAYD

- POST /v1/meshes (application/json, the scene's explicit mesh): 201 with Location and the
  facts (id sha256:..., vertices, faces, triangles, bounds, bytes); the same mesh spelt
  otherwise: 200 and the same id. GET and HEAD report the facts; a malformed or unknown id is
  404; DELETE is 204, then 404.
- A scene with {"mesh": {"ref": id}} renders byte for byte as the same scene inline, with the
  same ETag, through /v1/render and /v1/jobs; an unknown or deleted id is 400 unknown_mesh at
  /objects/0/mesh/ref, and /errors/unknown_mesh explains it.
- A bad body gets the scene parser's faults with pointers into the body; another Content-Type
  is 415 naming the one taken.
- A store of a few KB (--mesh-store-bytes): the least recently used mesh is evicted
  (halfway_mesh_store_evictions_total) and a scene naming it is unknown_mesh; a mesh past the
  whole budget is 413; the gauges and counters follow.
- With a shared job store (its own redis-server on a free loopback port): a mesh uploaded to
  replica A is halfway:mesh:<id> in Redis with its TTL, renders by reference on replica B as
  inline on A (and as a job), B keeps it; a DELETE on B removes the shared copy, and a replica
  that never held it then answers unknown_mesh.

Reuses daemon_support.py's helpers. Standard library only.
"""

import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_support  # noqa: E402
from daemon_support import Daemon, check, metric, problem, scrape  # noqa: E402

JSON = {"Content-Type": "application/json"}


def grid_mesh(n, lift=0.0, spelling=repr):
    """An n x n grid of quads in the xy-plane, bulged in z so that its shading varies."""
    positions = []
    for j in range(n + 1):
        for i in range(n + 1):
            x, y = i / n - 0.5, j / n - 0.5
            positions += [x, y, lift + 0.3 * (0.25 - x * x - y * y)]
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces.append([a, a + 1, a + n + 2, a + n + 1])
    numbers = ", ".join(spelling(p) for p in positions)
    return '{"positions": [' + numbers + '], "faces": ' + json.dumps(faces) + "}"


def scene_with(mesh_json):
    return ('{"image": {"width": 96, "height": 96}, "camera": {"eye": [0, -0.4, 1.6]},'
            ' "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, 0.9, 0.8, 1]}],'
            ' "objects": [{"mesh": ' + mesh_json + ', "material": {"diffuse": [0.2, 0.6, 0.9, 1],'
            ' "specular": [0.5, 0.5, 0.5, 1], "shininess": 20}}]}')


def ref(mesh_id):
    return json.dumps({"ref": mesh_id})


def upload(daemon, body, headers=None):
    status, got, data = daemon.request("POST", "/v1/meshes", body.encode(), headers or JSON)
    try:
        document = json.loads(data)
    except ValueError:
        document = {}
    return status, got, document


def wait_job(daemon, job_id, timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status, _, data = daemon.request("GET", f"/v1/jobs/{job_id}")
        document = json.loads(data)
        if document.get("status") not in ("queued", "running"):
            return document
        time.sleep(0.05)
    return {}


def check_upload_and_facts(daemon):
    mesh = grid_mesh(8)
    status, headers, facts = upload(daemon, mesh)
    check(status == 201, "upload: 201 Created", status)
    mesh_id = facts.get("id", "")
    check(mesh_id.startswith("sha256:") and len(mesh_id) == 71, "upload: id sha256:<64 hex>",
          mesh_id)
    check(headers.get("location") == f"/v1/meshes/{mesh_id}", "upload: Location",
          headers.get("location"))
    check(facts.get("vertices") == 81 and facts.get("faces") == 64 and
          facts.get("triangles") == 128, "upload: vertices 81, faces 64, triangles 128", facts)
    bounds = facts.get("bounds", {})
    check(bounds.get("min", [None])[:2] == [-0.5, -0.5] and bounds.get("max", [None])[:2] ==
          [0.5, 0.5], "upload: bounds of the positions", bounds)
    # 81 x 3 coordinates at 8 bytes, 256 indices and 64 face sizes at 4, the digest, 256.
    check(facts.get("bytes") == 81 * 24 + 256 * 4 + 64 * 4 + 64 + 256,
          "upload: bytes is what the store charges", facts.get("bytes"))

    # The same mesh, its numbers spelt otherwise (1.0 as 1.0e0, and so on): the same id, 200.
    respelt = grid_mesh(8, spelling=lambda p: f"{p:.17e}")
    check(respelt != mesh, "the respelt mesh is other text")
    status, headers, again = upload(daemon, respelt)
    check(status == 200 and again.get("id") == mesh_id,
          "upload of the same mesh again: 200 and the same id", (status, again.get("id")))
    check(headers.get("location") == f"/v1/meshes/{mesh_id}", "upload again: Location")

    status, headers, data = daemon.request("GET", f"/v1/meshes/{mesh_id}")
    check(status == 200 and json.loads(data) == facts, "GET /v1/meshes/{id}: the facts",
          (status, data[:200]))
    check(headers.get("content-type") == "application/json", "GET: application/json")
    status, head_headers, data = daemon.request("HEAD", f"/v1/meshes/{mesh_id}")
    check(status == 200 and data == b"" and
          head_headers.get("content-length") == headers.get("content-length"),
          "HEAD /v1/meshes/{id}: 200, no body, GET's length", (status, len(data)))

    unknown = "sha256:" + "0" * 64
    for path, what in ((f"/v1/meshes/{unknown}", "an unknown id"),
                       ("/v1/meshes/sha256:ABC", "a malformed id"),
                       ("/v1/meshes/" + "a" * 32, "a job-shaped id")):
        status, headers, data = daemon.request("GET", path)
        problem(status, headers, data, 404, "not_found", f"GET {what}")
    status, headers, data = daemon.request("PUT", f"/v1/meshes/{mesh_id}")
    check(status == 405 and headers.get("allow") == "GET, HEAD, DELETE",
          "PUT /v1/meshes/{id}: 405 with Allow", (status, headers.get("allow")))
    status, headers, data = daemon.request("GET", "/v1/meshes")
    check(status == 405 and headers.get("allow") == "POST", "GET /v1/meshes: 405, Allow POST",
          (status, headers.get("allow")))
    return mesh, mesh_id


def check_render_by_reference(daemon, mesh, mesh_id):
    inline = daemon.render(scene_with(mesh))
    by_ref = daemon.render(scene_with(ref(mesh_id)))
    check(inline[0] == 200 and by_ref[0] == 200, "render inline and by ref: 200",
          (inline[0], by_ref[0], by_ref[2][:300]))
    check(inline[2] == by_ref[2] and len(inline[2]) > 100,
          "render by ref: byte for byte the inline render")
    check(inline[1].get("etag") and inline[1].get("etag") == by_ref[1].get("etag"),
          "render by ref: the inline render's ETag", (inline[1].get("etag"), by_ref[1].get("etag")))
    # Rendered, not served from a cache: the daemon runs without the result cache.
    check(by_ref[1].get("halfway-cache") == "miss", "render by ref: rendered",
          by_ref[1].get("halfway-cache"))

    status, _, posted = daemon.request("POST", "/v1/jobs", scene_with(ref(mesh_id)).encode(), JSON)
    job_id = json.loads(posted).get("id", "")
    document = wait_job(daemon, job_id)
    check(status == 202 and document.get("status") == "done", "job by ref: done", document)
    status, headers, image = daemon.request("GET", f"/v1/jobs/{job_id}/image")
    check(status == 200 and image == inline[2] and headers.get("etag") == inline[1].get("etag"),
          "job by ref: the inline render's bytes and ETag", status)

    # An unknown id: 400 unknown_mesh at the reference, the client told to upload it again.
    unknown = "sha256:" + "e" * 64
    status, headers, data = daemon.render(scene_with(ref(unknown)))
    document = problem(status, headers, data, 400, "unknown_mesh", "render of an unknown ref")
    check(document.get("pointer") == "/objects/0/mesh/ref", "unknown ref: pointer",
          document.get("pointer"))
    check(unknown in document.get("detail", "") and "/v1/meshes" in document.get("detail", ""),
          "unknown ref: detail names the id and the upload", document.get("detail"))
    status, headers, data = daemon.request("POST", "/v1/jobs", scene_with(ref(unknown)).encode(),
                                           JSON)
    problem(status, headers, data, 400, "unknown_mesh", "job of an unknown ref")
    status, headers, data = daemon.request("GET", "/errors/unknown_mesh",
                                           headers={"Accept": "text/markdown"})
    check(status == 200 and b"/v1/meshes" in data, "/errors/unknown_mesh explains it", status)
    status, headers, data = daemon.render(scene_with('{"ref": "sha256:nothex"}'))
    document = problem(status, headers, data, 400, "invalid_value", "render of a malformed ref")
    check(document.get("pointer") == "/objects/0/mesh/ref", "malformed ref: pointer",
          document.get("pointer"))


def check_bad_bodies(daemon):
    status, headers, document = upload(
        daemon, '{"positions": [0, 0, 0, 1, 0, 0, 0, "one", 0], "triangles": [0, 1, 2]}')
    check(status == 400 and document.get("code") == "wrong_type" and
          document.get("pointer") == "/positions/7", "bad number: wrong_type at /positions/7",
          document)
    status, headers, document = upload(
        daemon, '{"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "triangles": [0, 1, 3]}')
    check(status == 400 and document.get("code") == "index_out_of_range" and
          document.get("pointer") == "/triangles/2", "bad index: at /triangles/2", document)
    status, headers, document = upload(daemon, '{"sphere": {}}')
    check(status == 400 and document.get("code") == "unknown_field" and
          document.get("pointer") == "/sphere", "a primitive is no upload: /sphere", document)
    status, headers, document = upload(daemon, '{"positions": [0, 0,')
    check(status == 400 and document.get("code") == "invalid_json", "truncated: invalid_json",
          document)
    for content_type in ("text/plain", "application/xml"):
        status, headers, data = daemon.request("POST", "/v1/meshes", b"v 0 0 0\n",
                                               {"Content-Type": content_type})
        document = problem(status, headers, data, 415, "unsupported_media_type",
                           f"upload as {content_type}")
        check("application/json" in document.get("detail", ""),
              f"415 for {content_type}: names the type taken", document.get("detail"))


def check_delete(daemon, mesh_id):
    status, _, data = daemon.request("DELETE", f"/v1/meshes/{mesh_id}")
    check(status == 204 and data == b"", "DELETE: 204", status)
    status, headers, data = daemon.request("DELETE", f"/v1/meshes/{mesh_id}")
    problem(status, headers, data, 404, "not_found", "DELETE again")
    status, headers, data = daemon.request("GET", f"/v1/meshes/{mesh_id}")
    problem(status, headers, data, 404, "not_found", "GET after DELETE")
    status, headers, data = daemon.render(scene_with(ref(mesh_id)))
    document = problem(status, headers, data, 400, "unknown_mesh", "render after DELETE")
    check(document.get("pointer") == "/objects/0/mesh/ref", "after DELETE: pointer",
          document.get("pointer"))


def check_metrics(daemon):
    samples = scrape(daemon, "mesh store metrics")
    check(metric(samples, "halfway_mesh_store_entries") == 0 and
          metric(samples, "halfway_mesh_store_bytes") == 0, "after DELETE: the store is empty",
          (metric(samples, "halfway_mesh_store_entries"), metric(samples, "halfway_mesh_store_bytes")))
    check(metric(samples, "halfway_mesh_store_hits_total") >= 4,
          "hits counted (GET, HEAD, two renders, a job)",
          metric(samples, "halfway_mesh_store_hits_total"))
    check(metric(samples, "halfway_mesh_store_misses_total") >= 3,
          "misses counted (unknown refs, GETs of unknown ids)",
          metric(samples, "halfway_mesh_store_misses_total"))


def check_small_store(binary, charge):
    """Room for one 8 x 8 grid and a half: a second one evicts the first."""
    daemon = Daemon(binary, f"--mesh-store-bytes={charge * 3 // 2}")
    try:
        first = upload(daemon, grid_mesh(8))[2].get("id")
        second_status, _, second = upload(daemon, grid_mesh(8, lift=0.25))
        check(second_status == 201 and second.get("id") != first,
              "small store: a second mesh is stored", (second_status, second))
        samples = scrape(daemon, "small store")
        check(metric(samples, "halfway_mesh_store_evictions_total") == 1 and
              metric(samples, "halfway_mesh_store_entries") == 1 and
              metric(samples, "halfway_mesh_store_bytes") == charge,
              "small store: the first evicted, one entry of its charge",
              {k[0]: v for k, v in samples.items() if k[0].startswith("halfway_mesh_store")})
        status, headers, data = daemon.render(scene_with(ref(first)))
        document = problem(status, headers, data, 400, "unknown_mesh", "ref to an evicted mesh")
        check(document.get("pointer") == "/objects/0/mesh/ref", "evicted: pointer")
        status = daemon.render(scene_with(ref(second.get("id"))))[0]
        check(status == 200, "small store: the kept mesh renders", status)
        status, headers, data = daemon.request("POST", "/v1/meshes", grid_mesh(12).encode(), JSON)
        document = problem(status, headers, data, 413, "too_large", "a mesh past the whole store")
        check("--mesh-store-bytes" in document.get("detail", ""), "413 names --mesh-store-bytes",
              document.get("detail"))
        status = daemon.render(scene_with(ref(second.get("id"))))[0]
        check(status == 200, "a refused upload evicts nothing", status)
    finally:
        daemon.stop()
    off = Daemon(binary, "--mesh-store-bytes=0")
    try:
        status, headers, data = off.request("POST", "/v1/meshes", grid_mesh(2).encode(), JSON)
        problem(status, headers, data, 413, "too_large", "--mesh-store-bytes=0: every upload")
    finally:
        off.stop()


def check_shared_through_redis(binary):
    """Two replicas sharing one redis-server: a mesh uploaded to A renders by reference on B
    (synchronously and as a job), the key is in Redis with its TTL, and a DELETE on B removes
    it there."""
    import shutil
    import tempfile
    import check_redis_jobs
    redis_binary = shutil.which("redis-server")
    if not check(redis_binary is not None, "redis-server installed (Debian redis-server)"):
        return
    folder = tempfile.mkdtemp(prefix="halfway-meshes-redis-")
    redis = check_redis_jobs.RedisServer(redis_binary, folder)
    replicas = []
    try:
        for name in ("A", "B"):
            replicas.append(Daemon(binary, "--workers=1", f"--job-store={redis.url()}",
                                   f"--instance={name}", "--shared-mesh-ttl-ms=600000"))
        a, b = replicas
        for daemon, name in ((a, "A"), (b, "B")):
            check_redis_jobs.wait_ready(daemon, name)
        mesh = grid_mesh(6, lift=0.1)
        status, _, facts = upload(a, mesh)
        mesh_id = facts.get("id", "")
        check(status == 201, "redis: upload to A", status)
        client = check_redis_jobs.Resp(redis.port)
        try:
            stored = client.command("GET", f"halfway:mesh:{mesh_id}")
            ttl = client.command("PTTL", f"halfway:mesh:{mesh_id}")
        finally:
            client.close()
        check(stored is not None and json.loads(stored).get("positions") is not None,
              "redis: halfway:mesh:<id> holds the mesh's JSON", stored and stored[:80])
        check(isinstance(ttl, int) and 0 < ttl <= 600000, "redis: the key has its TTL", ttl)

        inline = a.render(scene_with(mesh))
        on_b = b.render(scene_with(ref(mesh_id)))
        check(on_b[0] == 200 and on_b[2] == inline[2] and
              on_b[1].get("etag") == inline[1].get("etag"),
              "redis: a ref uploaded to A renders on B as inline on A", (on_b[0], on_b[2][:200]))
        status, _, data = b.request("GET", f"/v1/meshes/{mesh_id}")
        check(status == 200 and json.loads(data) == facts, "redis: B reports the facts", status)
        samples = scrape(b, "redis: B's metrics")
        check(metric(samples, "halfway_mesh_store_entries") == 1,
              "redis: B keeps the mesh read from Redis", metric(samples, "halfway_mesh_store_entries"))

        # A job naming it: whichever replica takes it resolves the reference.
        status, _, posted = b.request("POST", "/v1/jobs", scene_with(ref(mesh_id)).encode(), JSON)
        document = wait_job(a, json.loads(posted).get("id", ""))
        check(status == 202 and document.get("status") == "done", "redis: a job by ref is done",
              document)

        status, _, _ = b.request("DELETE", f"/v1/meshes/{mesh_id}")
        check(status == 204, "redis: DELETE on B", status)
        client = check_redis_jobs.Resp(redis.port)
        try:
            gone = client.command("EXISTS", f"halfway:mesh:{mesh_id}")
        finally:
            client.close()
        check(gone == 0, "redis: DELETE removed the shared copy", gone)
        # A third replica, which never held it: unknown_mesh.
        c = Daemon(binary, "--workers=1", f"--job-store={redis.url()}", "--instance=C")
        replicas.append(c)
        check_redis_jobs.wait_ready(c, "C")
        status, headers, data = c.render(scene_with(ref(mesh_id)))
        problem(status, headers, data, 400, "unknown_mesh", "redis: after DELETE, on C")
    finally:
        for daemon in replicas:
            daemon.stop(15)
        redis.stop()
        shutil.rmtree(folder, ignore_errors=True)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    binary = sys.argv[1]
    started = time.monotonic()
    daemon = Daemon(binary)
    try:
        mesh, mesh_id = check_upload_and_facts(daemon)
        charge = json.loads(daemon.request("GET", f"/v1/meshes/{mesh_id}")[2])["bytes"]
        check_render_by_reference(daemon, mesh, mesh_id)
        check_bad_bodies(daemon)
        check_delete(daemon, mesh_id)
        check_metrics(daemon)
    finally:
        code = daemon.stop()
    check(code == 0, "daemon exits 0 on SIGTERM", code)
    check_small_store(binary, charge)
    check_shared_through_redis(binary)
    print(f"check_meshes: {daemon_support.passed} passed, {daemon_support.failed} failed in "
          f"{time.monotonic() - started:.1f} s")
    return 1 if daemon_support.failed else 0


if __name__ == "__main__":
    sys.exit(main())
