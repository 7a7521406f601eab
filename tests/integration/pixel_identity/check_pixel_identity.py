#!/usr/bin/python3
"""Pixels unchanged (issue 16): every scene of the test corpus, the gallery, the tutorial, the
accuracy suite and the standard benchmark scenes renders to the same decoded pixels as the
baseline build did.

usage: check_pixel_identity.py HALFWAY BENCH_LOAD DIFF_DIR [--baseline-halfway PATH]
       check_pixel_identity.py --write MANIFEST HALFWAY BENCH_LOAD --baseline-commit SHA
                                                                     [--one-per-invocation]

The scenes (the current tree's files, the same text for both builds):
  corpus/NAME      tests/data/scenes/valid/NAME.json
  examples/NAME    examples/NAME.json
  tutorial/NAME    examples/tutorial/NAME.json
  accuracy/CASE_fragment, accuracy/CASE_vertex
                   the hard cases of tests/gl/accuracy_test.cpp (hard_cases(), read from the
                   C++ source), each with "shading" set to the mode, as that test renders them
  standard/s1..s4  bench/standard_scenes.hpp's S1-S4 as `bench_load --print 0` writes them
Each is rendered to PNG by HALFWAY (`halfway render`, one invocation a group with -o DIR), the
PNG decoded by the examples test's decoder (tests/integration/examples/check_examples.py: RGB gets alpha
255) and the SHA-256 of its RGBA bytes compared with the manifest's, exactly. A scene whose text
is not the one the manifest was made from fails too: its digest says nothing about the new text
(make the manifest again, below). A scene the manifest does not know is listed, not compared.

The manifest's "exceptions" name the scenes another issue changed the meaning of since the
baseline, each with its reason and what is still compared: "alpha, and colour where opaque"
(a pixel's RGBA where its alpha is 255, only its alpha elsewhere) or "nothing". The rules that
choose them are EXCEPTION_RULES below; --write applies them and records why.

A mismatch writes DIFF_DIR/GROUP/NAME.png (this build's render) and, with --baseline-halfway
(a build of the baseline commit, e.g. a worktree's), DIFF_DIR/GROUP/NAME.diff.png (baseline |
this build | difference, as the examples test draws it) and the differing pixels' count and
largest channel difference.

Make the manifest with the baseline build (tests/integration/pixel_identity/README.md has the commands):
    check_pixel_identity.py --write tests/integration/pixel_identity/baseline_89b3fb5.json \\
        /work/base-89b3fb5/build/tools/halfway build/bench/bench_load \\
        --baseline-commit 89b3fb5 --one-per-invocation
"""

import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration", "examples"))
from check_examples import compare, read_png, write_diff  # noqa: E402

ACCURACY_SOURCE = os.path.join(ROOT, "tests", "gl", "accuracy_test.cpp")
FILE_GROUPS = {
    "corpus": os.path.join(ROOT, "tests", "data", "scenes", "valid"),
    "examples": os.path.join(ROOT, "examples"),
    "tutorial": os.path.join(ROOT, "examples", "tutorial"),
}
STANDARD_SCENES = ("s1", "s2", "s3", "s4")

COLOUR_WHERE_OPAQUE = "alpha, and colour where opaque"
NOTHING = "nothing"

# Scenes too costly for this test: the PNG decoder is pure Python.
TOO_LARGE_PIXELS = 8_000_000


def background_alpha(scene):
    background = scene.get("image", {}).get("background", [0, 0, 0, 1])
    return background[3] if len(background) == 4 else 1


def translucent_background(name, scene, baseline_error):
    if background_alpha(scene) < 1:
        return (COLOUR_WHERE_OPAQUE,
                "issue 15 (ef47515): under a background of alpha below 1 the straight-alpha PNG "
                "carries the background's RGB where nothing covers a pixel (the baseline wrote "
                "the premultiplied 0) and the un-premultiplied colour at partial coverage; "
                "opaque pixels and every alpha are unchanged")
    return None


def refused_by_baseline(name, scene, baseline_error):
    if baseline_error is not None:
        return (NOTHING,
                "the baseline refuses it: the scene uses what came after 89b3fb5 (Newell's "
                "teapot primitive, issue 15); the baseline said: " + baseline_error)
    return None


def too_large(name, scene, baseline_error):
    image = scene.get("image", {})
    pixels = image.get("width", 512) * image.get("height", 512)
    if pixels > TOO_LARGE_PIXELS:
        return (NOTHING,
                f"{pixels / 1e6:.1f} M pixels: the test's pure-Python PNG decoder would take "
                "minutes; the image limit it exists for is the protocol's, not the renderer's")
    return None


# In order: the first rule that matches a scene decides its exception.
EXCEPTION_RULES = (too_large, refused_by_baseline, translucent_background)


# The accuracy suite's scenes, read from its C++ source: raw strings joined by +, the
# on_floor(lights, material[, camera]) helper and the `shiny` constant, as hard_cases() uses
# them. A change that this reader cannot follow fails loudly (fewer cases than the suite has).
_TOKEN = re.compile(r'R"\((?P<raw>.*?)\)"|"(?P<text>(?:[^"\\]|\\.)*)"|(?P<name>[A-Za-z_][\w:]*)'
                    r'|(?P<comment>//[^\n]*)|(?P<space>\s+)|(?P<number>[0-9][0-9.eE+-]*)'
                    r'|(?P<punct>.)', re.S)


def _tokens(text):
    return [(m.lastgroup, m.group(m.lastgroup)) for m in _TOKEN.finditer(text)
            if m.lastgroup not in ("comment", "space")]


class _Reader:
    def __init__(self, tokens, functions, constants):
        self.tokens, self.at, self.functions, self.constants = tokens, 0, functions, constants

    def peek(self):
        return self.tokens[self.at] if self.at < len(self.tokens) else (None, None)

    def take(self, value=None):
        token = self.peek()
        if value is not None and token[1] != value:
            raise ValueError(f"expected {value!r}, found {token[1]!r}")
        self.at += 1
        return token

    def expression(self, scope):
        value = self.term(scope)
        while self.peek()[1] == "+":
            self.take()
            value += self.term(scope)
        return value

    def term(self, scope):
        kind, value = self.take()
        if kind == "raw":
            return value
        if kind == "name" and self.peek()[1] == "(":
            parameters, body = self.functions[value]
            self.take("(")
            arguments = []
            while self.peek()[1] != ")":
                arguments.append(self.expression(scope))
                if self.peek()[1] == ",":
                    self.take()
            self.take(")")
            inner = {}
            for i, (parameter, default) in enumerate(parameters):
                inner[parameter] = arguments[i] if i < len(arguments) else default
            return _Reader(body, self.functions, self.constants).expression(inner)
        if kind == "name":
            if value in scope:
                return scope[value]
            return _Reader(self.constants[value], self.functions, self.constants).expression({})
        raise ValueError(f"unexpected {value!r}")


def accuracy_scenes():
    """{case name: scene text} of tests/gl/accuracy_test.cpp's hard_cases()."""
    with open(ACCURACY_SOURCE) as file:
        source = file.read()
    functions, constants = {}, {}
    helper = re.search(r"std::string on_floor\((.*?)\)\s*\{\s*return(.*?);\s*\}", source, re.S)
    parameters = []
    for declaration in _split_top_level(helper.group(1)):
        name_and_default = declaration.split("=", 1)
        name = name_and_default[0].split("&")[-1].strip()
        default = (_Reader(_tokens(name_and_default[1]), {}, {}).expression({})
                   if len(name_and_default) == 2 else None)
        parameters.append((name, default))
    functions["on_floor"] = (parameters, _tokens(helper.group(2)))
    for name, expression in re.findall(r"const std::string (\w+) =(.*?);", source, re.S):
        constants[name] = _tokens(expression)  # read only when a case names it
    body = re.search(r"std::vector<hard_case> hard_cases\(\) \{\s*return \{(.*?)\n    \};\n\}",
                     source, re.S).group(1)
    reader = _Reader(_tokens(body), functions, constants)
    cases = {}
    while reader.peek()[0] is not None:
        reader.take("{")
        _, name = reader.take()
        reader.take(",")
        cases[name] = reader.expression({})
        while reader.take()[1] != "}":  # the budgets
            pass
        if reader.peek()[1] == ",":
            reader.take()
    listed = len(re.findall(r'\{\s*"', re.sub(r'R"\(.*?\)"', "", body, flags=re.S)))
    if len(cases) != listed or not cases:
        raise SystemExit(f"{ACCURACY_SOURCE}: read {len(cases)} of hard_cases()'s {listed} "
                         "cases; teach accuracy_scenes() the new form")
    return cases


def _split_top_level(text):
    """`text` split at the commas outside raw strings."""
    parts, start = [], 0
    for match in re.finditer(r'R"\(.*?\)"|,', text, re.S):
        if match.group() == ",":
            parts.append(text[start:match.start()])
            start = match.end()
    return parts + [text[start:]]


def slug(name):
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


def scene_sources(bench_load):
    """{group: {name: scene text}}, every scene this test renders."""
    groups = {}
    for group, folder in FILE_GROUPS.items():
        groups[group] = {}
        for file in sorted(os.listdir(folder)):
            if file.endswith(".json"):
                with open(os.path.join(folder, file)) as scene:
                    groups[group][file[:-5]] = scene.read()
    groups["accuracy"] = {}
    for name, text in accuracy_scenes().items():
        for mode in ("fragment", "vertex"):
            scene = json.loads(text)
            scene["shading"] = mode
            groups["accuracy"][f"{slug(name)}_{mode}"] = json.dumps(scene, indent=1) + "\n"
    groups["standard"] = {
        name: subprocess.run([bench_load, "--scene", name, "--print", "0"], check=True,
                             capture_output=True, text=True).stdout
        for name in STANDARD_SCENES}
    return groups


def digest(data):
    return hashlib.sha256(data).hexdigest()


def opaque_colour(rgba):
    """The pixels' RGBA where alpha is 255, (0, 0, 0, alpha) elsewhere."""
    out = bytearray(rgba)
    for i in range(3, len(out), 4):
        if out[i] != 255:
            out[i - 3:i] = b"\x00\x00\x00"
    return bytes(out)


def problem_summary(stderr):
    """The problem document's title, pointer and detail from `halfway render`'s stderr, or its
    last line."""
    start = stderr.find("{")
    try:
        problem = json.loads(stderr[start:])
        return f"{problem['title']} at {problem['pointer']}: {problem['detail']}"
    except (ValueError, KeyError):
        return stderr.strip().splitlines()[-1] if stderr.strip() else "(nothing on stderr)"


def render(halfway, scenes, folder, one_per_invocation):
    """Renders {name: text} with `halfway render` into folder/NAME.png; returns {name: error
    text} for the scenes that did not render."""
    os.makedirs(folder, exist_ok=True)
    paths = []
    for name, text in scenes.items():
        path = os.path.join(folder, name + ".json")
        with open(path, "w") as file:
            file.write(text)
        paths.append(path)
    errors = {}
    if one_per_invocation:
        def one(path):
            name = os.path.basename(path)[:-5]
            result = subprocess.run([halfway, "render", path, "-o",
                                     os.path.join(folder, name + ".png")],
                                    capture_output=True, text=True)
            return name, result
        with concurrent.futures.ThreadPoolExecutor(os.cpu_count() or 2) as pool:
            for name, result in pool.map(one, paths):
                if result.returncode != 0:
                    errors[name] = f"exit {result.returncode}: {problem_summary(result.stderr)}"
    else:
        result = subprocess.run([halfway, "render", *paths, "-o", folder], capture_output=True,
                                text=True)
        for name in scenes:
            if not os.path.exists(os.path.join(folder, name + ".png")):
                errors[name] = f"no image (exit {result.returncode}): {result.stderr[-600:]}"
    return errors


def decoded(folder, name):
    with open(os.path.join(folder, name + ".png"), "rb") as file:
        return read_png(file.read())


def render_all(halfway, groups, work, one_per_invocation, skip=()):
    """{key: (error or None)} with the images under work/GROUP/NAME.png; `skip` keys not
    rendered."""
    errors = {}
    for group, scenes in groups.items():
        wanted = {name: text for name, text in scenes.items() if f"{group}/{name}" not in skip}
        for name, error in render(halfway, wanted, os.path.join(work, group),
                                  one_per_invocation).items():
            errors[f"{group}/{name}"] = error
    return errors


def renderer_description(halfway, work):
    """The GL renderer `halfway render --verbose` names, and the Debian Mesa package's version."""
    path = os.path.join(work, "probe.json")
    with open(path, "w") as file:
        file.write('{"image": {"width": 8, "height": 8}, "objects": []}')
    result = subprocess.run([halfway, "render", "--verbose", path, "-o",
                             os.path.join(work, "probe.png")], capture_output=True, text=True)
    match = re.search(r"encode [0-9.]+ ms; (.*)", result.stderr)
    mesa = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "libgl1-mesa-dri"],
                          capture_output=True, text=True).stdout.strip() or "unknown"
    return f"{match.group(1) if match else 'unknown'}; Debian libgl1-mesa-dri {mesa}"


def write_manifest(arguments):
    started = time.monotonic()
    groups = scene_sources(arguments.bench_load)
    with tempfile.TemporaryDirectory() as work:
        errors = render_all(arguments.halfway, groups, work, arguments.one_per_invocation)
        scenes, exceptions = {}, {}
        for group, members in groups.items():
            for name, text in members.items():
                key = f"{group}/{name}"
                scene = json.loads(text)
                error = errors.get(key)
                for rule in EXCEPTION_RULES:
                    exception = rule(key, scene, error)
                    if exception:
                        exceptions[key] = {"compare": exception[0], "reason": exception[1]}
                        break
                entry = {"scene_sha256": digest(text.encode())}
                if error is None and exceptions.get(key, {}).get("compare") != NOTHING:
                    width, height, rgba = decoded(os.path.join(work, group), name)
                    entry.update(width=width, height=height, rgba_sha256=digest(rgba),
                                 opaque_colour_sha256=digest(opaque_colour(rgba)))
                elif error is not None and key not in exceptions:
                    raise SystemExit(f"{key}: the baseline did not render it and no rule "
                                     f"excuses it: {error}")
                scenes[key] = entry
        manifest = {
            "baseline_commit": subprocess.run(
                ["git", "-C", ROOT, "rev-parse", arguments.baseline_commit], check=True,
                capture_output=True, text=True).stdout.strip(),
            "renderer": renderer_description(arguments.halfway, work),
            "made_with": "tests/integration/pixel_identity/check_pixel_identity.py --write (see its usage)",
            "digests": "SHA-256 of the decoded 8-bit RGBA bytes, rows top to bottom (an RGB PNG "
                       "gets alpha 255); opaque_colour_sha256: the same with the RGB of every "
                       "pixel whose alpha is not 255 set to 0",
            "exceptions": exceptions,
            "scenes": scenes,
        }
    with open(arguments.write, "w") as file:
        json.dump(manifest, file, indent=1, sort_keys=False)
        file.write("\n")
    print(f"{arguments.write}: {len(scenes)} scenes, {len(exceptions)} exceptions "
          f"({time.monotonic() - started:.1f} s)")
    return 0


def check(arguments):
    started = time.monotonic()
    with open(arguments.manifest) as file:
        manifest = json.load(file)
    known, exceptions = manifest["scenes"], manifest["exceptions"]
    groups = scene_sources(arguments.bench_load)
    keys = [f"{group}/{name}" for group, members in groups.items() for name in members]
    unknown = [key for key in keys if key not in known]
    skip = set(unknown) | {key for key, e in exceptions.items() if e["compare"] == NOTHING}
    failures, compared = [], 0
    with tempfile.TemporaryDirectory() as work:
        errors = render_all(arguments.halfway, groups, work, arguments.one_per_invocation, skip)
        mismatched = {}
        for group, members in groups.items():
            for name, text in members.items():
                key = f"{group}/{name}"
                if key in skip:
                    continue
                entry = known[key]
                if digest(text.encode()) != entry["scene_sha256"]:
                    failures.append(f"{key}: the scene's text is not the one the manifest was "
                                    "made from; make the manifest again with the baseline build")
                    continue
                if key in errors:
                    failures.append(f"{key}: did not render: {errors[key]}")
                    continue
                width, height, rgba = decoded(os.path.join(work, group), name)
                compared += 1
                partial = exceptions.get(key, {}).get("compare") == COLOUR_WHERE_OPAQUE
                got = digest(opaque_colour(rgba) if partial else rgba)
                want = entry["opaque_colour_sha256" if partial else "rgba_sha256"]
                if (width, height) != (entry["width"], entry["height"]) or got != want:
                    failures.append(f"{key}: decoded pixels differ from the baseline's"
                                    + (" (compared: alpha, colour where opaque)" if partial
                                       else "") + f" ({width}x{height})")
                    mismatched[key] = (os.path.join(work, group), name, partial)
        if mismatched:
            write_mismatches(arguments, groups, mismatched, work, failures)
        renderer = renderer_description(arguments.halfway, work) if failures else None
    if renderer and renderer != manifest["renderer"]:
        print(f"NOTE this build renders with {renderer}; the manifest was made with "
              f"{manifest['renderer']}: another rasteriser may round differently")
    for key in unknown:
        print(f"{key}: not in the manifest (new since it was made): not compared")
    for failure in failures:
        print("FAIL", failure)
    print(f"pixel_identity: {compared} scenes compared against "
          f"{manifest['baseline_commit'][:12]} ({len(exceptions)} exceptions in the manifest, "
          f"{len(unknown)} new), {len(failures)} failed ({time.monotonic() - started:.1f} s)")
    return 1 if failures else 0


def write_mismatches(arguments, groups, mismatched, work, failures):
    for key, (folder, name, _) in mismatched.items():
        target = os.path.join(arguments.diff_dir, os.path.dirname(key))
        os.makedirs(target, exist_ok=True)
        with open(os.path.join(folder, name + ".png"), "rb") as source, \
                open(os.path.join(target, name + ".png"), "wb") as copy:
            copy.write(source.read())
    if not arguments.baseline_halfway:
        failures.append(f"this build's renders of the mismatches are in {arguments.diff_dir}; "
                        "--baseline-halfway PATH draws the differences")
        return
    baseline_work = os.path.join(work, "baseline")
    wanted = {}
    for key in mismatched:
        group, name = key.split("/", 1)
        wanted.setdefault(group, {})[name] = groups[group][name]
    errors = render_all(arguments.baseline_halfway, wanted, baseline_work, True)
    for key, (folder, name, partial) in mismatched.items():
        if key in errors:
            failures.append(f"{key}: the baseline did not render it now: {errors[key]}")
            continue
        width, height, expected = decoded(os.path.join(baseline_work, os.path.dirname(key)), name)
        _, _, actual = decoded(folder, name)
        if partial:
            expected, actual = opaque_colour(expected), opaque_colour(actual)
        if len(expected) != len(actual):
            failures.append(f"{key}: sizes differ")
            continue
        largest, _, mean, per_pixel = compare(expected, actual)
        differing = sum(1 for d in per_pixel if d) if per_pixel else 0
        path = os.path.join(arguments.diff_dir, os.path.dirname(key), name + ".diff.png")
        write_diff(path, width, height, expected, actual, per_pixel or [0] * (width * height))
        failures.append(f"{key}: {differing} of {width * height} pixels differ, by up to "
                        f"{largest} levels (mean {mean:.3f}); {path}")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", metavar="MANIFEST", help="make the manifest with HALFWAY")
    parser.add_argument("--baseline-commit", help="--write: the commit HALFWAY was built from")
    parser.add_argument("--one-per-invocation", action="store_true",
                        help="one `halfway render` a scene (a tool from before several scenes "
                             "went to one -o DIR)")
    parser.add_argument("--manifest",
                        default=os.path.join(ROOT, "tests", "integration", "pixel_identity",
                                             "baseline_89b3fb5.json"))
    parser.add_argument("--baseline-halfway", help="draw each mismatch's difference with it")
    parser.add_argument("halfway")
    parser.add_argument("bench_load")
    parser.add_argument("diff_dir", nargs="?")
    arguments = parser.parse_args()
    if arguments.write:
        if not arguments.baseline_commit:
            parser.error("--write needs --baseline-commit")
        return write_manifest(arguments)
    if not arguments.diff_dir:
        parser.error("DIFF_DIR is required")
    return check(arguments)


if __name__ == "__main__":
    sys.exit(main())
