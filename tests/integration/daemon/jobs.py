"""/v1/jobs: asynchronous jobs posted, polled, fetched, cancelled and deleted, and the job
store's retention by time and by bytes.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import json
import re
import time

import daemon_support as support
from daemon_support import (Daemon, JOB_ID, busy_workers, check, check_job_failed, decoded_size,
                            metric, offline_render, post_job, problem, scene_with, scrape,
                            slow_scene, wait_for_job, wait_until)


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
        if support.failed:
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
