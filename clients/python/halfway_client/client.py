"""The client: one keep-alive HTTP connection to halfwayd, its answers as Python values."""

from __future__ import annotations

import http.client
import json
import os
import threading
import time
import urllib.parse
from typing import Any, Dict, List, Mapping, NamedTuple, Optional, Union

# A scene as the caller has it: a dict, a JSON text (str or bytes) or the path of a JSON file.
Scene = Union[Mapping[str, Any], str, bytes, "os.PathLike[str]"]

# Short names for the output formats; anything with a "/" is taken as a media type as it is.
_MEDIA_TYPES = {
    "png": "image/png",
    "exr": "image/x-exr",
    "tiff": "image/tiff",
    "jpeg": "image/jpeg",
    "jpg": "image/jpeg",
    "webp": "image/webp",
}

_DEADLINE_HEADER = "Halfway-Deadline-Ms"
_JOB_ENDED = ("done", "failed", "cancelled")


def media_type_for(format: str) -> str:
    """The media type the daemon is asked for (its Accept header) for a format name."""
    if "/" in format:
        return format
    try:
        return _MEDIA_TYPES[format.lower()]
    except KeyError:
        raise ValueError(
            f"unknown format {format!r}: one of {', '.join(sorted(_MEDIA_TYPES))} or a media type"
        ) from None


class PredictedError(NamedTuple):
    """The Halfway-Error header: the shading error predicted for the frame, in 8-bit levels."""

    max: float
    rms: float


def parse_server_timing(text: Optional[str]) -> Dict[str, float]:
    """`queue;dur=0.2, render;dur=3.1` -> {"queue": 0.2, "render": 3.1} (milliseconds).
    A metric without a duration is kept as 0.0; malformed durations are left out."""
    timings: Dict[str, float] = {}
    for entry in (text or "").split(","):
        name, *parameters = [part.strip() for part in entry.split(";")]
        if not name:
            continue
        duration = 0.0
        for parameter in parameters:
            key, _, value = parameter.partition("=")
            if key.strip().lower() == "dur":
                try:
                    duration = float(value.strip().strip('"'))
                except ValueError:
                    break
        else:
            timings[name] = duration
    return timings


def parse_halfway_error(text: Optional[str]) -> Optional[PredictedError]:
    """`max=0.81, rms=0.2` -> PredictedError(0.81, 0.2); `unknown` (no predictor for an object
    of the scene), an absent or a malformed header -> None."""
    if not text:
        return None
    members: Dict[str, float] = {}
    for entry in text.split(","):
        key, separator, value = entry.strip().partition("=")
        if not separator:
            continue
        try:
            members[key.strip()] = float(value)
        except ValueError:
            return None
    if "max" not in members or "rms" not in members:
        return None
    return PredictedError(members["max"], members["rms"])


class RenderResult(bytes):
    """The image bytes, with what the daemon said about them.

    media_type: the Content-Type; etag: the strong ETag (same scene, format and renderer, same
    bytes); server_timing: the Server-Timing metrics in ms (queue/render/encode when rendered,
    cache on a result-cache hit, flight when it joined an identical render); halfway_error: the
    predicted shading error, None when the daemon says `unknown`; cache: Halfway-Cache (`miss`,
    `hit`, `joined`; /v1/render only); tessellation: Halfway-Tessellation for "auto" meshes;
    request_id: X-Request-Id; headers: every header, names in lower case."""

    media_type: str
    etag: Optional[str]
    server_timing: Dict[str, float]
    halfway_error: Optional[PredictedError]
    cache: Optional[str]
    tessellation: Optional[str]
    request_id: Optional[str]
    headers: Dict[str, str]

    def __new__(cls, body: bytes, headers: Mapping[str, str]) -> "RenderResult":
        result = super().__new__(cls, body)
        result.headers = dict(headers)
        result.media_type = headers.get("content-type", "")
        result.etag = headers.get("etag")
        result.server_timing = parse_server_timing(headers.get("server-timing"))
        result.halfway_error = parse_halfway_error(headers.get("halfway-error"))
        result.cache = headers.get("halfway-cache")
        result.tessellation = headers.get("halfway-tessellation")
        result.request_id = headers.get("x-request-id")
        return result

    @property
    def image(self) -> bytes:
        """The bytes as a plain bytes object."""
        return bytes(self)


class HalfwayError(Exception):
    """An error answer. From a problem document (application/problem+json, docs/protocol.md
    section 5): status, code, pointer (a JSON Pointer into the scene, None when the fault has
    no place), detail, errors (every fault found, each a dict with code, pointer, detail),
    title and type. An answer that is not a problem document (a proxy's page) keeps its status,
    code None and the start of its body as detail. retry_after: the Retry-After seconds, if any.
    """

    def __init__(self, status: int, code: Optional[str], detail: str,
                 pointer: Optional[str] = None, errors: Optional[List[Dict[str, Any]]] = None,
                 title: Optional[str] = None, type: Optional[str] = None,
                 retry_after: Optional[float] = None,
                 headers: Optional[Mapping[str, str]] = None) -> None:
        self.status = status
        self.code = code
        self.detail = detail
        self.pointer = pointer
        self.errors: List[Dict[str, Any]] = list(errors or [])
        self.title = title
        self.type = type
        self.retry_after = retry_after
        self.headers: Dict[str, str] = dict(headers or {})
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f" at {self.pointer}" if self.pointer is not None else ""
        return f"{self.status} {self.code or 'error'}{where}: {self.detail}"

    @classmethod
    def from_answer(cls, status: int, headers: Mapping[str, str], body: bytes) -> "HalfwayError":
        retry_after = _retry_after(headers)
        document: Any = None
        if "json" in headers.get("content-type", ""):
            try:
                document = json.loads(body)
            except ValueError:
                document = None
        if not isinstance(document, dict):
            text = body[:500].decode("utf-8", errors="replace").strip()
            return cls(status, None, text or http.client.responses.get(status, "error"),
                       retry_after=retry_after, headers=headers)
        errors = document.get("errors")
        # The answer's own status: the document's repeats it (RFC 9457), and is only advisory.
        return cls(status, document.get("code"),
                   str(document.get("detail", "")), pointer=document.get("pointer"),
                   errors=errors if isinstance(errors, list) else None,
                   title=document.get("title"), type=document.get("type"),
                   retry_after=retry_after, headers=headers)


def _retry_after(headers: Mapping[str, str]) -> Optional[float]:
    # Only the delay-seconds form: halfwayd never sends an HTTP date.
    try:
        return max(0.0, float(headers.get("retry-after", "")))
    except ValueError:
        return None


def scene_body(scene: Scene) -> bytes:
    """The request body for a scene given as a dict, a JSON text or a path."""
    if isinstance(scene, Mapping):
        return json.dumps(scene).encode()
    if isinstance(scene, bytes):
        return scene
    if isinstance(scene, str) and scene.lstrip().startswith(("{", "[")):
        return scene.encode()
    with open(scene, "rb") as file:
        return file.read()


class _Answer(NamedTuple):
    status: int
    headers: Dict[str, str]
    body: bytes


class Client:
    """halfwayd at `url` (http:// or https://, with an optional path prefix for a proxy).

    One keep-alive connection, opened on first use and reopened when the daemon closes it; a
    lock makes the calls of several threads take turns on it, so give each thread its own
    Client for concurrency. `503` answers (a full queue, a shutdown, an unreachable job store)
    are retried up to `retries` times, each after the answer's Retry-After (at most
    `max_retry_wait` seconds; 1 s without one); then the HalfwayError is raised. `timeout` is
    the socket timeout in seconds. `retried` counts the 503 retries this client has made."""

    def __init__(self, url: str = "http://127.0.0.1:8080", *, timeout: float = 120.0,
                 retries: int = 3, max_retry_wait: float = 10.0) -> None:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"not an http:// or https:// URL: {url!r}")
        if retries < 0:
            raise ValueError("retries must be >= 0")
        self.url = url
        self.timeout = timeout
        self.retries = retries
        self.max_retry_wait = max_retry_wait
        self.retried = 0
        self._https = parts.scheme == "https"
        self._host = parts.hostname
        self._port = parts.port
        self._prefix = parts.path.rstrip("/")
        self._connection: Optional[http.client.HTTPConnection] = None
        self._lock = threading.Lock()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exception: object) -> None:
        self.close()

    def close(self) -> None:
        with self._lock:
            self._drop_connection()

    # --- the API -------------------------------------------------------------------------

    def render(self, scene: Scene, format: str = "png",
               deadline_ms: Optional[int] = None) -> RenderResult:
        """POST /v1/render: the image, or HalfwayError (an invalid scene is 400 with the
        pointer of the fault; a deadline passed 504 deadline_exceeded)."""
        answer = self._send("POST", "/v1/render", scene_body(scene),
                            self._scene_headers(format, deadline_ms), retry_503=True)
        if answer.status != 200:
            raise HalfwayError.from_answer(*answer)
        return RenderResult(answer.body, answer.headers)

    def validate(self, scene: Scene, format: str = "png") -> str:
        """Checks a scene without rendering it; returns the ETag its image would have.

        halfwayd has no validation route: this is POST /v1/render with `If-None-Match: *`,
        which the daemon answers after parsing, validating and pricing the scene, with 304 and
        the ETag and without rendering (docs/protocol.md section 1). An invalid or too costly
        scene raises its HalfwayError as render would."""
        headers = self._scene_headers(format, None)
        headers["If-None-Match"] = "*"
        answer = self._send("POST", "/v1/render", scene_body(scene), headers, retry_503=True)
        if answer.status in (200, 304):
            return answer.headers.get("etag", "")
        raise HalfwayError.from_answer(*answer)

    def submit(self, scene: Scene, format: str = "png",
               deadline_ms: Optional[int] = None) -> "Job":
        """POST /v1/jobs: the job, queued (202). A full queue is retried like render's."""
        answer = self._send("POST", "/v1/jobs", scene_body(scene),
                            self._scene_headers(format, deadline_ms), retry_503=True)
        if answer.status != 202:
            raise HalfwayError.from_answer(*answer)
        document = json.loads(answer.body)
        return Job(self, str(document["id"]), media_type_for(format))

    def job(self, job_id: str, format: str = "png") -> "Job":
        """A job by its id (for instance one another process submitted)."""
        return Job(self, job_id, media_type_for(format))

    def info(self) -> Dict[str, Any]:
        """GET /v1/info: version, GL strings, workers, limits, media types..."""
        return self._json("GET", "/v1/info")

    def ready(self) -> bool:
        """GET /readyz: whether the daemon takes work now."""
        return self._send("GET", "/readyz").status == 200

    # --- plumbing ------------------------------------------------------------------------

    def _scene_headers(self, format: str, deadline_ms: Optional[int]) -> Dict[str, str]:
        headers = {"Content-Type": "application/json", "Accept": media_type_for(format)}
        if deadline_ms is not None:
            headers[_DEADLINE_HEADER] = str(int(deadline_ms))
        return headers

    def _json(self, method: str, path: str) -> Dict[str, Any]:
        answer = self._send(method, path)
        if answer.status != 200:
            raise HalfwayError.from_answer(*answer)
        document: Dict[str, Any] = json.loads(answer.body)
        return document

    def _send(self, method: str, path: str, body: Optional[bytes] = None,
              headers: Optional[Dict[str, str]] = None, retry_503: bool = False) -> _Answer:
        attempt = 0
        while True:
            answer = self._exchange(method, path, body, headers or {})
            if answer.status != 503 or not retry_503 or attempt >= self.retries:
                return answer
            wait = _retry_after(answer.headers)
            time.sleep(min(self.max_retry_wait, 1.0 if wait is None else wait))
            attempt += 1
            self.retried += 1

    def _exchange(self, method: str, path: str, body: Optional[bytes],
                  headers: Dict[str, str]) -> _Answer:
        with self._lock:
            # A kept-alive connection the daemon closed while it was idle fails on first use:
            # then, once, the request goes again on a new connection.
            for attempt in (0, 1):
                reused = self._connection is not None
                connection = self._connection or self._open()
                try:
                    connection.request(method, self._prefix + path, body=body, headers=headers)
                    response = connection.getresponse()
                    data = response.read()
                except (http.client.RemoteDisconnected, BrokenPipeError,
                        ConnectionResetError) as error:
                    self._drop_connection()
                    if reused and attempt == 0:
                        continue
                    raise error
                except BaseException:
                    self._drop_connection()
                    raise
                answer_headers = {name.lower(): value for name, value in response.getheaders()}
                if response.will_close:
                    self._drop_connection()
                return _Answer(response.status, answer_headers, data)
        raise AssertionError("unreachable")

    def _open(self) -> http.client.HTTPConnection:
        if self._https:
            self._connection = http.client.HTTPSConnection(self._host, self._port,
                                                           timeout=self.timeout)
        else:
            self._connection = http.client.HTTPConnection(self._host, self._port,
                                                          timeout=self.timeout)
        return self._connection

    def _drop_connection(self) -> None:
        if self._connection is not None:
            self._connection.close()
            self._connection = None


class Job:
    """An asynchronous render (POST /v1/jobs), known by its id."""

    def __init__(self, client: Client, job_id: str, media_type: str = "image/png") -> None:
        self.client = client
        self.id = job_id
        self.media_type = media_type

    def __repr__(self) -> str:
        return f"Job({self.id!r})"

    @property
    def href(self) -> str:
        return f"/v1/jobs/{self.id}"

    def status(self) -> Dict[str, Any]:
        """GET /v1/jobs/{id}: id, status (queued, running, done, failed, cancelled), timings,
        error (a problem document) when failed. An unknown or expired id raises 404."""
        return self.client._json("GET", self.href)

    def wait(self, timeout: Optional[float] = None, interval: float = 0.05) -> Dict[str, Any]:
        """Polls the status until the job has ended (done, failed or cancelled) and returns
        it; TimeoutError after `timeout` seconds (None: no bound). The poll interval doubles
        from `interval` up to 1 s."""
        started = time.monotonic()
        while True:
            document = self.status()
            if document.get("status") in _JOB_ENDED:
                return document
            if timeout is not None and time.monotonic() - started >= timeout:
                raise TimeoutError(f"job {self.id} still {document.get('status')} "
                                   f"after {timeout} s")
            time.sleep(interval)
            interval = min(1.0, interval * 2)

    def image(self) -> RenderResult:
        """GET /v1/jobs/{id}/image: the image once done. Before that HalfwayError 409
        not_ready; a failed job raises its own error (500, 504, 413), a cancelled one 404."""
        answer = self.client._send("GET", self.href + "/image", headers={"Accept": self.media_type})
        if answer.status != 200:
            raise HalfwayError.from_answer(*answer)
        return RenderResult(answer.body, answer.headers)

    def cancel(self) -> None:
        """DELETE /v1/jobs/{id}: a queued or running job is cancelled (its record stays, status
        cancelled); an ended one is removed. An unknown id raises 404."""
        answer = self.client._send("DELETE", self.href)
        if answer.status != 204:
            raise HalfwayError.from_answer(*answer)

