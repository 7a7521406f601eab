"""/metrics on the shared daemon: parsed line by line, counters moved by exactly what the
test did, histograms cumulative, the process_* figures against /proc.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import os
import time

from daemon_support import check, check_histograms, metric, problem, scrape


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
    # glibc's heap figures: present unless a sanitizer replaced malloc (this folder's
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
