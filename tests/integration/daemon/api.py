"""The API's basics on the shared daemon: /healthz, /readyz, /v1/info, the scene schema,
POST /v1/render with Accept negotiation, ETag and If-None-Match, Server-Timing, the problem
documents of 400, 404, 405, 406, 413, 415 and 431, keep-alive, Expect: 100-continue, concurrent
clients each getting the bytes `halfway render` writes; then /v1/default-scene.json, start-up
failures and --help, and the request log.

Part of check_daemon.py (CTest `daemon`), which runs every area in order.
"""

import json
import os
import re
import socket
import subprocess

from daemon_support import (PNG_SIGNATURE, ROOT, check, check_concurrent, offline_render, problem,
                            raw_exchange, scene_with)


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


def check_defaults_and_start_up(daemon, default_scene):
    """What the daemon serves with no flags, how start-up failures end, and the request log of
    everything check_basics asked before (the first render carried X-Request-Id check-daemon-1)."""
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
