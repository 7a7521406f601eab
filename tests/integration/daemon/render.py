"""Rendering and its caches: JPEG and WebP answers (decoded by Pillow), the Halfway-Error
header (both on the shared daemon); the result cache, single flight, and the geometry caches
behind a light-only change.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import json
import re
import socket

import daemon_support as support
from daemon_support import (Daemon, PNG_SIGNATURE, busy_workers, check, decoded_size,
                            in_background, metric, offline_render, post_job, problem, scrape,
                            slow_scene, wait_for_job, wait_until)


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
        if support.failed:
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
