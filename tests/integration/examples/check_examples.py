#!/usr/bin/python3
"""The gallery and the tutorial as a newcomer sees them: every example still renders its picture.

usage: check_examples.py HALFWAYD DIFF_DIR

Every scene under examples/ (examples/tutorial/ included) has its rendered PNG next to it and
every PNG its scene. The scenes are rendered again through a halfwayd on an ephemeral port and
compared pixel by pixel with the committed PNGs, within the tolerance below; a mismatch writes
DIFF_DIR/NAME.diff.png (expected | rendered | difference: differing pixels red, pixels that differ
but within the tolerance yellow, the rest the expected image darkened) and DIFF_DIR/NAME.png (the
new render, to commit if the change is intended). docs/gallery.md shows every example and links
its scene; docs/tutorial.md shows every tutorial scene verbatim in a json block, and every scene
in a json block there is one of examples/tutorial/; the web editor's picker module
clients/web/gallery_examples.js is what tools/make_web_gallery.py writes from them. Standard
library and python3-jsonschema only (PNG decoded here).

Re-render an example after changing it, with the project's own tool:
    build/tools/halfway render examples/NAME.json -o examples/NAME.png
"""

import concurrent.futures
import itertools
import json
import os
import re
import struct
import sys
import time
import zlib

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".."))
EXAMPLES = os.path.join(ROOT, "examples")
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
sys.path.insert(0, os.path.join(ROOT, "tests", "unit", "schema"))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import check_schema  # noqa: E402
import make_web_gallery  # noqa: E402
from daemon_support import Daemon  # noqa: E402

# The tolerance. A pixel "differs" when one of its channels (R, G, B, A; an RGB image has alpha
# 255) is more than CHANNEL_TOLERANCE 8-bit levels from the committed image. An example fails
# when more than DIFFERING_PIXELS_ALLOWED of its pixels differ, or when the mean absolute
# difference of its channels is above MEAN_TOLERANCE levels.
# - 2 levels: the shaders run in float32; the GL tier holds llvmpipe's per-vertex colours to
#   within 1/255 of a double-precision evaluation (docs/rendering.md), so two float32
#   rasterisers that each meet that may be 2 levels apart anywhere in an image.
# - 0.1% of the pixels: edges. Another rasteriser may resolve a pixel centre on a silhouette to
#   the other side, and such a pixel may be off by anything (softpipe: at most 6 pixels, 0.003%
#   of 13_primitives; the allowance is 25 times that, and still far below a highlight).
# - Multisampled examples ("samples" > 1) are held to the mean only: OpenGL leaves the sample
#   positions to the implementation, so every edge pixel of such an image may move by a
#   sample's share of its colour on another rasteriser (softpipe: 4.3% of the pixels of
#   16_multisampling differ by more than 2 levels, by up to 66, a mean of 0.26).
# Measured: a re-render on the machine that rendered the committed images (Mesa llvmpipe) is
# identical, 0 pixels differ; Mesa softpipe, another rasteriser and shader interpreter
# (GALLIUM_DRIVER=softpipe MESA_GL_VERSION_OVERRIDE=4.5 MESA_GLSL_VERSION_OVERRIDE=450, which
# this test passes under), differs by at most 1 level inside surfaces and on at most 6 edge
# pixels of an image; docs/gallery.md ("How the gallery is tested") has the table.
CHANNEL_TOLERANCE = 2
DIFFERING_PIXELS_ALLOWED = 0.001
MEAN_TOLERANCE = 1.0

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class PngError(ValueError):
    pass


def _unfilter_up(filtered, previous):
    """Bytewise (a + b) mod 256 over a whole row at once, as wide integers (no carries between
    bytes): halfway's "fast" PNGs filter every row with Up, and a per-byte loop in Python would
    cost a second per image."""
    length = len(filtered)
    a = int.from_bytes(filtered, "little")
    b = int.from_bytes(previous, "little")
    low7 = int.from_bytes(b"\x7f" * length, "little")
    high = int.from_bytes(b"\x80" * length, "little")
    total = ((a & low7) + (b & low7)) ^ ((a ^ b) & high)
    return total.to_bytes(length, "little")


def _unfilter_sub(filtered, channels):
    row = bytearray(len(filtered))
    for channel in range(channels):
        row[channel::channels] = bytes(
            itertools.accumulate(filtered[channel::channels], lambda x, y: (x + y) & 0xFF))
    return bytes(row)


def _unfilter_slow(kind, filtered, previous, channels):
    row = bytearray(filtered)
    for i in range(len(row)):
        left = row[i - channels] if i >= channels else 0
        up = previous[i]
        if kind == 3:
            row[i] = (row[i] + ((left + up) >> 1)) & 0xFF
        else:  # Paeth
            upper_left = previous[i - channels] if i >= channels else 0
            estimate = left + up - upper_left
            da, db, dc = abs(estimate - left), abs(estimate - up), abs(estimate - upper_left)
            predictor = left if da <= db and da <= dc else (up if db <= dc else upper_left)
            row[i] = (row[i] + predictor) & 0xFF
    return bytes(row)


def read_png(data):
    """(width, height, RGBA bytes) of an 8-bit RGB or RGBA, non-interlaced PNG."""
    if not data.startswith(PNG_SIGNATURE):
        raise PngError("not a PNG")
    position, header, compressed = len(PNG_SIGNATURE), None, []
    while position + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[position:position + 8])
        body = data[position + 8:position + 8 + length]
        position += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            compressed.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        raise PngError("no IHDR chunk")
    width, height, depth, colour_type, _, _, interlace = header
    if depth != 8 or colour_type not in (2, 6) or interlace:
        raise PngError(f"unsupported PNG: depth {depth}, colour type {colour_type}, "
                       f"interlace {interlace} (8-bit RGB or RGBA, not interlaced)")
    channels = 3 if colour_type == 2 else 4
    stride = width * channels
    raw = zlib.decompress(b"".join(compressed))
    if len(raw) != height * (stride + 1):
        raise PngError(f"image data is {len(raw)} bytes, expected {height * (stride + 1)}")
    rows, previous = [], bytes(stride)
    for y in range(height):
        kind = raw[y * (stride + 1)]
        filtered = raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)]
        if kind == 0:
            row = filtered
        elif kind == 1:
            row = _unfilter_sub(filtered, channels)
        elif kind == 2:
            row = _unfilter_up(filtered, previous)
        elif kind in (3, 4):
            row = _unfilter_slow(kind, filtered, previous, channels)
        else:
            raise PngError(f"row {y}: unknown filter {kind}")
        rows.append(row)
        previous = row
    pixels = b"".join(rows)
    if channels == 3:
        rgba = bytearray(width * height * 4)
        for channel in range(3):
            rgba[channel::4] = pixels[channel::3]
        rgba[3::4] = b"\xff" * (width * height)
        pixels = bytes(rgba)
    return width, height, pixels


def write_png(path, width, height, rgb):
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body +
                struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))
    stride = width * 3
    raw = b"".join(b"\x00" + rgb[y * stride:(y + 1) * stride] for y in range(height))
    with open(path, "wb") as file:
        file.write(PNG_SIGNATURE + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
                   chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def compare(expected, actual):
    """(largest channel difference, pixels past CHANNEL_TOLERANCE, mean absolute channel
    difference, each pixel's largest channel difference or None when the images are equal)."""
    if expected == actual:
        return 0, 0, 0.0, None
    differences = [abs(a - b) for a, b in zip(expected, actual)]
    largest = [max(differences[i:i + 4]) for i in range(0, len(differences), 4)]
    return (max(largest), sum(1 for d in largest if d > CHANNEL_TOLERANCE),
            sum(differences) / len(differences), largest)


def write_diff(path, width, height, expected, actual, largest):
    """expected | rendered | difference, side by side, as one RGB PNG."""
    def rgb(rgba):
        out = bytearray(width * height * 3)
        for channel in range(3):
            out[channel::3] = rgba[channel::4]
        return out
    left, middle = rgb(expected), rgb(actual)
    difference = bytearray(width * height * 3)
    for i, d in enumerate(largest):
        if d > CHANNEL_TOLERANCE:
            difference[3 * i:3 * i + 3] = b"\xff\x00\x00"
        elif d:
            difference[3 * i:3 * i + 3] = b"\xff\xff\x00"
        else:
            difference[3 * i:3 * i + 3] = bytes(v // 4 for v in left[3 * i:3 * i + 3])
    stride = width * 3
    rows = b"".join(left[y * stride:(y + 1) * stride] + middle[y * stride:(y + 1) * stride] +
                    difference[y * stride:(y + 1) * stride] for y in range(height))
    write_png(path, 3 * width, height, rows)


def example_files():
    """{name: (scene path or None, png path or None)}, names relative to examples/ without suffix."""
    found = {}
    for folder, _, files in os.walk(EXAMPLES):
        for file in files:
            stem, suffix = os.path.splitext(file)
            if suffix not in (".json", ".png"):
                continue
            name = os.path.relpath(os.path.join(folder, stem), EXAMPLES)
            scene, png = found.get(name, (None, None))
            path = os.path.join(folder, file)
            found[name] = (path, png) if suffix == ".json" else (scene, path)
    return dict(sorted(found.items()))


def json_blocks(markdown):
    return re.findall(r"```json\n(.*?)```", markdown, re.S)


def check_docs(names, failures):
    gallery_path = os.path.join(ROOT, "docs", "gallery.md")
    tutorial_path = os.path.join(ROOT, "docs", "tutorial.md")
    def read(path):
        try:
            with open(path) as file:
                return file.read()
        except OSError as error:
            failures.append(f"{os.path.relpath(path, ROOT)}: {error.strerror}")
            return ""
    gallery, tutorial = read(gallery_path), read(tutorial_path)
    for name in names:
        in_tutorial = name.startswith("tutorial/")
        document = tutorial if in_tutorial else gallery
        where = "docs/tutorial.md" if in_tutorial else "docs/gallery.md"
        for reference in (f"../examples/{name}.png", f"../examples/{name}.json"):
            if f"({reference})" not in document and f'src="{reference}"' not in document:
                failures.append(f"{where} does not show {reference}")
    tutorial_scenes = {name: json.load(open(os.path.join(EXAMPLES, name + ".json")))
                       for name in names if name.startswith("tutorial/")}
    shown = []
    for block in json_blocks(tutorial):
        try:
            value = json.loads(block)
        except ValueError as error:
            failures.append(f"docs/tutorial.md: a json block is not JSON ({error}): {block[:80]!r}")
            continue
        if isinstance(value, dict) and "objects" in value:
            matches = [name for name, scene in tutorial_scenes.items() if scene == value]
            if not matches:
                failures.append("docs/tutorial.md: a scene block is none of examples/tutorial/: "
                                f"{block[:80]!r}")
            shown += matches
    for name in tutorial_scenes:
        if name not in shown:
            failures.append(f"docs/tutorial.md: no json block shows examples/{name}.json")


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    halfwayd, diff_dir = sys.argv[1], sys.argv[2]
    os.makedirs(diff_dir, exist_ok=True)
    started = time.monotonic()
    failures = []
    files = example_files()
    complete = {}
    for name, (scene, png) in files.items():
        if scene is None:
            failures.append(f"examples/{name}.png has no scene examples/{name}.json")
        elif png is None:
            failures.append(f"examples/{name}.json has no rendered examples/{name}.png "
                            f"(halfway render examples/{name}.json -o examples/{name}.png)")
        else:
            complete[name] = (scene, png)
    try:
        with open(make_web_gallery.MODULE) as file:
            if file.read() != make_web_gallery.module_text():
                failures.append("clients/web/gallery_examples.js is not the gallery's scenes: "
                                "run tools/make_web_gallery.py")
    except OSError as error:
        failures.append(f"clients/web/gallery_examples.js: {error.strerror}")
    schema_report = check_schema.Report()
    validator = check_schema.load_validator(schema_report)
    failures += schema_report.failures
    for name, (scene_path, _) in complete.items():
        with open(scene_path) as file:
            for error in validator.iter_errors(json.load(file)):
                where = "/" + "/".join(str(p) for p in error.absolute_path)
                failures.append(f"examples/{name}.json: the scene schema refuses {where}: "
                                f"{error.message[:160]}")
    if len(complete) < 12:
        failures.append(f"only {len(complete)} complete examples, the gallery promises 12 or more")
    check_docs(complete, failures)

    daemon = Daemon(halfwayd)
    try:
        def render(item):
            name, (scene_path, _) = item
            with open(scene_path, "rb") as file:
                status, headers, body = daemon.render(file.read().decode())
            return name, status, headers, body
        # As many clients as the daemon has workers (2 on 2 cores), so both render at once.
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            results = list(pool.map(render, complete.items()))
    finally:
        daemon.stop()

    for name, status, headers, body in results:
        if status != 200 or headers.get("content-type") != "image/png":
            failures.append(f"{name}: POST /v1/render answered {status} "
                            f"{headers.get('content-type')}: {body[:300]!r}")
            continue
        with open(complete[name][1], "rb") as file:
            committed = file.read()
        try:
            width, height, expected = read_png(committed)
            rendered_width, rendered_height, actual = read_png(body)
        except (PngError, zlib.error) as error:
            failures.append(f"{name}: {error}")
            continue
        rendered_path = os.path.join(diff_dir, name.replace("/", "_") + ".png")
        if (width, height) != (rendered_width, rendered_height):
            with open(rendered_path, "wb") as file:
                file.write(body)
            failures.append(f"{name}: rendered {rendered_width}x{rendered_height}, committed "
                            f"{width}x{height} (the new render: {rendered_path})")
            continue
        largest, differing, mean, per_pixel = compare(expected, actual)
        with open(complete[name][0]) as file:
            multisampled = json.load(file).get("image", {}).get("samples", 1) > 1
        allowed = width * height if multisampled else int(DIFFERING_PIXELS_ALLOWED * width * height)
        passes = differing <= allowed and mean <= MEAN_TOLERANCE
        print(f"{'ok' if passes else 'FAIL':4} {name}: {width}x{height}, largest channel difference "
              f"{largest}, {differing} pixels past {CHANNEL_TOLERANCE} levels (allowed "
              f"{'any: multisampled' if multisampled else allowed}), mean {mean:.3f} (allowed "
              f"{MEAN_TOLERANCE})", flush=True)
        if not passes:
            diff_path = os.path.join(diff_dir, name.replace("/", "_") + ".diff.png")
            write_diff(diff_path, width, height, expected, actual, per_pixel)
            with open(rendered_path, "wb") as file:
                file.write(body)
            failures.append(f"{name}: {differing} pixels differ by more than {CHANNEL_TOLERANCE} "
                            f"levels (largest {largest}, allowed {allowed}), mean difference "
                            f"{mean:.3f} (allowed {MEAN_TOLERANCE}); expected | rendered | "
                            f"difference in {diff_path}, the new render in {rendered_path}")

    for failure in failures:
        print(f"FAIL: {failure}", flush=True)
    print(f"{len(complete)} examples rendered and compared in {time.monotonic() - started:.1f} s, "
          f"{len(failures)} failures", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
