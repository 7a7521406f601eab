"""python3 -m halfway_client: render, validate, submit, status, fetch, cancel, info.

Exit status: 0 when every scene or job succeeded, 1 when one failed (an invalid scene prints
its code, pointer and detail, and every further fault, on stderr), 2 for a usage error.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import sys
import threading
from typing import List, Optional, Sequence, Tuple

from .client import Client, HalfwayError, RenderResult, media_type_for

_EXTENSIONS = {"image/png": "png", "image/x-exr": "exr", "image/tiff": "tiff",
               "image/jpeg": "jpg", "image/webp": "webp"}


def _extension(format: str) -> str:
    return _EXTENSIONS.get(media_type_for(format), "img")


def _read_scene(path: str) -> bytes:
    if path == "-":
        return sys.stdin.buffer.read()
    with open(path, "rb") as file:
        return file.read()


def _describe_error(label: str, error: HalfwayError) -> str:
    lines = [f"{label}: {error.status} {error.code or 'error'}"
             f" at {error.pointer if error.pointer is not None else '(no pointer)'}:"
             f" {error.detail}"]
    for fault in error.errors[1:]:
        lines.append(f"  also {fault.get('code')} at {fault.get('pointer')}: {fault.get('detail')}")
    return "\n".join(lines)


def _describe_image(label: str, out: str, image: RenderResult) -> str:
    timing = ", ".join(f"{name} {ms:g} ms" for name, ms in image.server_timing.items())
    error = ("unknown" if image.halfway_error is None
             else f"max {image.halfway_error.max:g}, rms {image.halfway_error.rms:g}")
    cache = f", cache {image.cache}" if image.cache else ""
    return f"{label} -> {out} ({len(image)} bytes; {timing}{cache}; predicted error {error})"


def _output_paths(scenes: Sequence[str], out: Optional[str], format: str) -> List[str]:
    extension = _extension(format)
    if len(scenes) == 1 and out is not None and not os.path.isdir(out):
        return [out]
    folder = out or "."
    os.makedirs(folder, exist_ok=True)
    names: List[str] = []
    for scene in scenes:
        stem = "stdin" if scene == "-" else os.path.splitext(os.path.basename(scene))[0]
        name, n = stem, 1
        while name in names:  # two scenes of the same name from different folders
            n += 1
            name = f"{stem}-{n}"
        names.append(name)
    return [os.path.join(folder, f"{name}.{extension}") for name in names]


def _client(arguments: argparse.Namespace) -> Client:
    return Client(arguments.url, timeout=arguments.timeout, retries=arguments.retries)


def _render(arguments: argparse.Namespace) -> int:
    if len(arguments.scenes) > 1 and arguments.out and os.path.isfile(arguments.out):
        print(f"-o {arguments.out}: several scenes need a folder", file=sys.stderr)
        return 2
    outputs = _output_paths(arguments.scenes, arguments.out, arguments.format)
    pending = queue.SimpleQueue()  # type: queue.SimpleQueue[Tuple[str, str]]
    for job in zip(arguments.scenes, outputs):
        pending.put(job)
    lock = threading.Lock()
    failures = 0

    def report(line: str, ok: bool) -> None:
        nonlocal failures
        with lock:  # whole lines, in the order the images come
            print(line, file=sys.stdout if ok else sys.stderr, flush=True)
            failures += not ok

    def render_pending() -> None:
        # Each thread takes the next scene as it is free, on its own client (one connection).
        with _client(arguments) as client:
            while True:
                try:
                    scene, out = pending.get_nowait()
                except queue.Empty:
                    return
                try:
                    image = client.render(_read_scene(scene), arguments.format,
                                          arguments.deadline_ms)
                    with open(out, "wb") as file:
                        file.write(image)
                except HalfwayError as error:
                    report(_describe_error(scene, error), False)
                except OSError as error:
                    report(f"{scene}: {error}", False)
                else:
                    report(_describe_image(scene, out, image), True)

    threads = [threading.Thread(target=render_pending)
               for _ in range(max(1, min(arguments.concurrency, len(outputs))))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return 1 if failures else 0


def _validate(arguments: argparse.Namespace) -> int:
    failures = 0
    with _client(arguments) as client:
        for scene in arguments.scenes:
            try:
                etag = client.validate(_read_scene(scene), arguments.format)
            except HalfwayError as error:
                print(_describe_error(scene, error), file=sys.stderr)
                failures += 1
            else:
                print(f"{scene}: valid, ETag {etag}")
    return 1 if failures else 0


def _submit(arguments: argparse.Namespace) -> int:
    failures = 0
    with _client(arguments) as client:
        for scene in arguments.scenes:
            try:
                job = client.submit(_read_scene(scene), arguments.format, arguments.deadline_ms)
            except HalfwayError as error:
                print(_describe_error(scene, error), file=sys.stderr)
                failures += 1
            else:
                print(job.id)
    return 1 if failures else 0


def _status(arguments: argparse.Namespace) -> int:
    with _client(arguments) as client:
        job = client.job(arguments.job)
        document = job.wait(arguments.wait) if arguments.wait is not None else job.status()
    print(json.dumps(document, indent=2))
    return 0 if document.get("status") != "failed" else 1


def _fetch(arguments: argparse.Namespace) -> int:
    with _client(arguments) as client:
        job = client.job(arguments.job, arguments.format)
        if arguments.wait is not None:
            job.wait(arguments.wait)
        image = job.image()
    out = arguments.out or f"{arguments.job}.{_extension(arguments.format)}"
    with open(out, "wb") as file:
        file.write(image)
    print(_describe_image(arguments.job, out, image))
    return 0


def _cancel(arguments: argparse.Namespace) -> int:
    with _client(arguments) as client:
        client.job(arguments.job).cancel()
    print(f"{arguments.job}: cancelled (or, had it ended, removed)")
    return 0


def _info(arguments: argparse.Namespace) -> int:
    with _client(arguments) as client:
        print(json.dumps(client.info(), indent=2))
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python3 -m halfway_client", description=__doc__,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--url", default=os.environ.get("HALFWAY_URL", "http://127.0.0.1:8080"),
                     help="the daemon (default $HALFWAY_URL or http://127.0.0.1:8080)")
    top.add_argument("--retries", type=int, default=3,
                     help="how often a 503 (full queue) is retried after its Retry-After "
                          "(default 3)")
    top.add_argument("--timeout", type=float, default=120.0, help="socket timeout, s")
    commands = top.add_subparsers(dest="command", required=True)

    def scene_options(command: argparse.ArgumentParser) -> None:
        command.add_argument("--format", default="png",
                             help="png (default), exr, tiff, jpeg, webp, or a media type")
        command.add_argument("--deadline-ms", type=int, default=None,
                             help="Halfway-Deadline-Ms: queue wait plus render")

    render = commands.add_parser("render", help="render scenes to image files")
    render.add_argument("scenes", nargs="+", metavar="SCENE", help="JSON scene files, - for stdin")
    render.add_argument("-o", "--out", help="the image file (one scene) or a folder (several)")
    render.add_argument("--concurrency", type=int, default=1,
                        help="scenes rendered at once, each thread its own connection")
    scene_options(render)
    render.set_defaults(run=_render)

    validate = commands.add_parser("validate", help="check scenes without rendering them")
    validate.add_argument("scenes", nargs="+", metavar="SCENE")
    validate.add_argument("--format", default="png")
    validate.set_defaults(run=_validate)

    submit = commands.add_parser("submit", help="queue scenes as jobs; prints each job's id")
    submit.add_argument("scenes", nargs="+", metavar="SCENE")
    scene_options(submit)
    submit.set_defaults(run=_submit)

    status = commands.add_parser("status", help="a job's status as JSON")
    status.add_argument("job", metavar="JOB_ID")
    status.add_argument("--wait", type=float, default=None, metavar="SECONDS",
                        help="wait up to SECONDS for the job to end")
    status.set_defaults(run=_status)

    fetch = commands.add_parser("fetch", help="a done job's image")
    fetch.add_argument("job", metavar="JOB_ID")
    fetch.add_argument("-o", "--out", help="the image file (default JOB_ID.png)")
    fetch.add_argument("--wait", type=float, default=None, metavar="SECONDS",
                       help="wait up to SECONDS for the job to end first")
    fetch.add_argument("--format", default="png", help="the format the job was submitted in")
    fetch.set_defaults(run=_fetch)

    cancel = commands.add_parser("cancel", help="cancel a job (or remove an ended one)")
    cancel.add_argument("job", metavar="JOB_ID")
    cancel.set_defaults(run=_cancel)

    info = commands.add_parser("info", help="GET /v1/info")
    info.set_defaults(run=_info)
    return top


def main(argv: Optional[Sequence[str]] = None) -> int:
    arguments = parser().parse_args(argv)
    if getattr(arguments, "concurrency", 1) < 1:
        print("--concurrency must be at least 1", file=sys.stderr)
        return 2
    try:
        return int(arguments.run(arguments))
    except HalfwayError as error:
        print(_describe_error(getattr(arguments, "job", arguments.command), error),
              file=sys.stderr)
        return 1
    except (OSError, TimeoutError, ValueError) as error:
        print(f"{arguments.command}: {error}", file=sys.stderr)
        return 1
