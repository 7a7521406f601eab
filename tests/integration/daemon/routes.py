"""The route table from outside: /v1/openapi.json true to the routes the daemon serves (on the
shared daemon), --static (the web front-end, path traversal and symlinks refused) and CORS.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import json
import os
import re
import subprocess

from daemon_support import Daemon, ROOT, check, post_job, wait_for_job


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
