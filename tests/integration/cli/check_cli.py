#!/usr/bin/env python3
"""The `halfway` command as a person at a shell uses it: validate, render (offline, several
scenes into a folder, and through a running daemon with --server), --version.

usage: check_cli.py PATH_TO_HALFWAY [PATH_TO_HALFWAYD]
With PATH_TO_HALFWAYD, the daemon (on a free loopback port) serves the --server checks and its
--version is compared with the tool's. Prints 'cli: N passed, M failed' and exits non-zero on
any failure.
"""
import json
import re
import socket
import subprocess
import sys
import tempfile
import threading
import urllib.request
from pathlib import Path

halfway = sys.argv[1]
halfwayd = sys.argv[2] if len(sys.argv) > 2 else None
passed = failed = 0


def run(*args, stdin=None):
    return subprocess.run([halfway, *args], input=stdin, capture_output=True, text=True,
                          timeout=60)


def check(name, condition, context=""):
    global passed, failed
    if condition:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}\n{context}", file=sys.stderr)


# An invalid scene on the command line: exit 1, problem document on stderr, nothing on stdout.
with tempfile.TemporaryDirectory() as tmp:
    bad = Path(tmp) / "bad.json"
    bad.write_text('{"objects": [{"mesh": {"sphere": {"radius": -2}}}]}')
    r = run("validate", str(bad))
    check("invalid exits 1", r.returncode == 1, r.stderr)
    check("invalid prints nothing on stdout", r.stdout == "", r.stdout)
    try:
        problem = json.loads(r.stderr)
    except json.JSONDecodeError as e:
        problem = {}
        check("problem document is JSON", False, f"{e}: {r.stderr}")
    check("problem code", problem.get("code") == "invalid_value", r.stderr)
    check("problem pointer", problem.get("pointer") == "/objects/0/mesh/sphere/radius", r.stderr)
    check("problem status", problem.get("status") == 400, r.stderr)
    check("problem type", problem.get("type") == "/errors/invalid_value", r.stderr)
    check("problem title", isinstance(problem.get("title"), str), r.stderr)

    good = Path(tmp) / "good.json"
    good.write_text('{"objects": [{"mesh": {"sphere": {}}}]}')
    r = run("validate", str(good))
    check("valid exits 0", r.returncode == 0, r.stderr)
    canonical = json.loads(r.stdout)
    check("canonical form has defaults", canonical["image"]["width"] == 512, r.stdout)
    # The canonical form printed is itself a valid scene with the same hash.
    respelled = Path(tmp) / "canonical.json"
    respelled.write_text(r.stdout)
    h1 = run("validate", "--hash", str(good)).stdout.strip()
    h2 = run("validate", "--hash", str(respelled)).stdout.strip()
    check("hash is sha256", h1.startswith("sha256:") and len(h1) == 71, h1)
    check("canonical form keeps the hash", h1 == h2, f"{h1} {h2}")

    r = run("validate", "--jsonl", str(good), str(bad))
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    check("jsonl exit 1 when one is invalid", r.returncode == 1)
    check("jsonl one line per file", [l["valid"] for l in lines] == [True, False], r.stdout)
    check("jsonl carries the problem", lines[1]["problem"]["code"] == "invalid_value", r.stdout)

    r = run("validate", "--max-tessellation=100", str(good))
    check("limits are flags", r.returncode == 1 and json.loads(r.stderr)["code"] == "too_large",
          r.stderr)
    r = run("validate", "--max-tessellation=abc", str(good))
    check("a bad limit value is a usage error", r.returncode == 2, r.stderr)
    r = run("validate", str(Path(tmp) / "missing.json"))
    check("an unreadable file is a usage error", r.returncode == 2, r.stderr)

r = run("validate", stdin='{"objects": [], "camera": {"eye": [0, 0, 0], "at": [0, 0, 0]}}')
check("stdin is read by default", r.returncode == 1 and
      json.loads(r.stderr)["code"] == "degenerate_camera", r.stderr)
r = run("validate", "--default")
check("the embedded default scene is valid", r.returncode == 0, r.stderr)
r = run("frobnicate")
check("an unknown command is a usage error", r.returncode == 2)
r = run("validate", "--help")
check("help lists the limits", r.returncode == 0 and "--max-width" in r.stdout, r.stdout)

# halfway render: the offline renderer as a script uses it.
with tempfile.TemporaryDirectory() as tmp:
    out = Path(tmp) / "default.png"
    r = run("render", "--default", "-o", str(out))
    check("render --default exits 0", r.returncode == 0, r.stderr)
    data = out.read_bytes() if out.exists() else b""
    check("render writes a PNG", data[:8] == b"\x89PNG\r\n\x1a\n", repr(data[:8]))
    check("an opaque scene is an RGB PNG", len(data) > 25 and data[25] == 2, repr(data[25:26]))
    width = int.from_bytes(data[16:20], "big") if len(data) > 24 else 0
    check("the default scene is 512 wide", width == 512, str(width))
    again = Path(tmp) / "again.png"
    run("render", "--default", "-o", str(again))
    check("identical scenes give identical bytes", again.exists() and again.read_bytes() == data)

    piped = subprocess.run([halfway, "render", "-", "-o", "-"], capture_output=True, timeout=120,
                           input=b'{"image": {"width": 8, "height": 4, "background": [0, 0, 1, 0.5]}, "objects": []}')
    check("render reads stdin and writes stdout", piped.returncode == 0 and
          piped.stdout[:4] == b"\x89PNG", piped.stderr.decode(errors="replace"))
    check("a translucent scene is an RGBA PNG", len(piped.stdout) > 25 and piped.stdout[25] == 6)

    # "auto" tessellation: the choice on stderr, and no "auto" line without it.
    auto = subprocess.run([halfway, "render", "-", "-o", "-"], capture_output=True, timeout=120,
                          input=b'{"image": {"width": 64, "height": 64}, "shading": "fragment", '
                                b'"lights": [{"position": [1, 2, 3, 1]}], "objects": [{"mesh": '
                                b'{"sphere": {"slices": "auto", "stacks": "auto", "max_error": 2}}}]}')
    check("render with auto says its choice on stderr", auto.returncode == 0 and re.search(
        rb"auto tessellation: objects/0=\d+x\d+;predicted=[\d.e+-]+;max_error=2", auto.stderr)
          is not None, auto.stderr.decode(errors="replace"))
    check("render without auto says nothing of it", b"auto" not in piped.stderr)

    exr = Path(tmp) / "hdr.exr"
    r = run("render", "--default", "-o", str(exr))
    check("the extension picks EXR", r.returncode == 0 and exr.exists() and
          exr.read_bytes()[:4] == b"\x76\x2f\x31\x01", r.stderr)
    tiff = Path(tmp) / "x.out"
    r = run("render", "--default", "--format", "tiff", "-o", str(tiff))
    check("--format tiff", r.returncode == 0 and tiff.read_bytes()[:2] in (b"II", b"MM"), r.stderr)

    bad = Path(tmp) / "bad.json"
    bad.write_text('{"objects": [], "camera": {"fovy": 200}}')
    r = run("render", str(bad), "-o", str(Path(tmp) / "never.png"))
    check("render of an invalid scene exits 1", r.returncode == 1, r.stderr)
    check("and prints the problem document", json.loads(r.stderr or "{}").get("pointer") ==
          "/camera/fovy", r.stderr)
    check("and writes no file", not (Path(tmp) / "never.png").exists())
    r = run("render", "--default", "-o", str(out), "--egl-device", "99")
    check("a missing EGL device is a clear start-up error", r.returncode == 3 and
          "99" in r.stderr, r.stderr)
    r = run("render", "--default")
    check("render without -o is a usage error", r.returncode == 2, r.stderr)

# Several scenes: one folder, one image per scene named after its file, every scene tried.
with tempfile.TemporaryDirectory() as tmp:
    scenes = Path(tmp) / "scenes"
    scenes.mkdir()
    (scenes / "small.json").write_text('{"image": {"width": 16, "height": 8}, "objects": []}')
    (scenes / "broken.json").write_text('{"objects": [], "lihgts": []}')
    folder = Path(tmp) / "out"
    r = run("render", "--default", str(scenes / "small.json"), "-o", str(folder))
    check("several scenes exit 0", r.returncode == 0, r.stderr)
    check("several scenes: NAME.png each in the folder -o makes",
          sorted(p.name for p in folder.iterdir()) == ["default.png", "small.png"]
          if folder.is_dir() else False, r.stderr)
    check("several scenes: the default one is the default scene",
          (folder / "default.png").read_bytes() == data if folder.is_dir() else False)
    r = run("render", str(scenes / "small.json"), str(scenes / "broken.json"), "--format", "tiff",
            "-o", str(folder))
    check("several scenes with an invalid one exit 1, the others rendered",
          r.returncode == 1 and (folder / "small.tiff").exists()
          and not (folder / "broken.tiff").exists(), r.stderr)
    check("the invalid one's problem suggests the nearest field",
          'did you mean \\"lights\\"?' in r.stderr, r.stderr)
    other = Path(tmp) / "other"
    other.mkdir()
    (other / "small.json").write_text('{"objects": []}')
    r = run("render", str(scenes / "small.json"), str(other / "small.json"), "-o", str(folder))
    check("two scenes with one output name are a usage error",
          r.returncode == 2 and "small.png" in r.stderr, r.stderr)
    r = run("render", "--default", str(scenes / "small.json"), "-o", "-")
    check("several scenes to standard output are a usage error", r.returncode == 2, r.stderr)

# --version: the tool's, the daemon's and /v1/info's are one string.
r = run("--version")
version = re.fullmatch(r"halfway (\d+\.\d+\.\d+(?:\+[0-9A-Za-z.-]+)?)\n", r.stdout)
check("halfway --version", r.returncode == 0 and version is not None, r.stdout + r.stderr)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


if halfwayd:
    r = subprocess.run([halfwayd, "--version"], capture_output=True, text=True, timeout=30)
    check("halfwayd --version is the tool's version", version is not None and
          r.returncode == 0 and r.stdout == f"halfwayd {version.group(1)}\n", r.stdout + r.stderr)
    daemon = subprocess.Popen([halfwayd, "--port", "0", "--workers", "1"],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        first = [""]
        reader = threading.Thread(target=lambda: first.__setitem__(0, daemon.stdout.readline()),
                                  daemon=True)
        reader.start()
        reader.join(60)
        announced = re.fullmatch(r"listening on (http://127\.0\.0\.1:\d+)\n", first[0])
        check("halfwayd announces its port", announced is not None, first[0])
        url = announced.group(1) if announced else "http://127.0.0.1:9"
        with urllib.request.urlopen(url + "/v1/info", timeout=30) as answer:
            info = json.loads(answer.read())
        check("/v1/info reports the --version string",
              version is not None and info.get("version") == version.group(1), info.get("version"))
        with tempfile.TemporaryDirectory() as tmp:
            served = Path(tmp) / "served.png"
            r = run("render", "--default", "--server", url, "-o", str(served))
            check("render --server exits 0", r.returncode == 0, r.stderr)
            check("render --server gives the offline render's bytes",
                  served.exists() and served.read_bytes() == data, r.stderr)
            r = run("render", "--default", "--server", url + "/", "--format", "exr", "-o",
                    str(Path(tmp) / "served.exr"))
            check("render --server asks for the format (EXR)", r.returncode == 0 and
                  (Path(tmp) / "served.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01", r.stderr)
            bad = Path(tmp) / "bad.json"
            bad.write_text('{"objects": [], "lihgts": []}')
            small = Path(tmp) / "small.json"
            small.write_text('{"image": {"width": 16, "height": 8}, "objects": []}')
            folder = Path(tmp) / "out"
            r = run("render", str(small), str(bad), "--server", url, "-o", str(folder))
            problem_text = r.stderr[r.stderr.find("{"):]
            try:
                problem = json.loads(problem_text)
            except json.JSONDecodeError:
                problem = {}
            check("render --server: the daemon's problem document, exit 1, the other rendered",
                  r.returncode == 1 and problem.get("pointer") == "/lihgts"
                  and "lights" in problem.get("detail", "") and (folder / "small.png").exists()
                  and not (folder / "bad.png").exists(), r.stderr)
            r = run("render", "--default", "--server", url, "--max-width=64", "-o", str(served))
            check("render --server with a limit flag is a usage error", r.returncode == 2
                  and "daemon's limits" in r.stderr, r.stderr)
            r = run("render", "--default", "--server", "https://127.0.0.1:1", "-o", str(served))
            check("render --server with an https URL is a usage error",
                  r.returncode == 2 and "http://" in r.stderr, r.stderr)
            closed = free_port()
            r = run("render", "--default", "--server", f"http://127.0.0.1:{closed}", "-o",
                    str(Path(tmp) / "never.png"))
            check("render --server to a closed port exits 2 and says so", r.returncode == 2
                  and "connect" in r.stderr and not (Path(tmp) / "never.png").exists(), r.stderr)
    finally:
        daemon.terminate()
        try:
            daemon.wait(30)
        except subprocess.TimeoutExpired:
            daemon.kill()
            daemon.wait()

print(f"cli: {passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
