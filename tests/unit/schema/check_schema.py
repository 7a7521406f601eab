#!/usr/bin/python3
"""Holds protocol/scene.schema.json and the scene parser to each other.

    /usr/bin/python3 tests/unit/schema/check_schema.py build/tools/halfway
    /usr/bin/python3 tests/unit/schema/check_schema.py --schema-only

Needs only Debian's python3-jsonschema (4.10, Draft202012Validator); resolves no remote
references. The parser is reached through its CLI: `halfway validate --jsonl FILE...` prints
one JSON object per file, {"file", "valid": true, "hash"} or {"file", "valid": false,
"problem": {code, pointer, detail, errors, ...}}, and exits 0 when every file is valid, else 1.

1. The schema is checked against the draft 2020-12 metaschema.
2. Corpus (tests/data/scenes): every valid/ scene must be accepted by both the schema and the
   parser; every invalid/ scene must get from the parser, first, the code and pointer that
   invalid/manifest.json gives (and the line and column, where given, in the detail), and from
   the schema the verdict of the manifest's "schema" member ("rejects", "accepts" where only the
   parser can see the fault, "not_json" where Python's json module cannot represent the text
   faithfully, so no schema verdict exists).
3. Mutation test: a few thousand mutants of the valid corpus (fixed seed), each run through
   both. Where the parser accepts, the schema must accept; where the schema rejects, the parser
   must reject; where the parser rejects and the schema accepts, the parser's first fault must be
   one that a JSON Schema cannot express, from the list SCHEMA_BLIND below.

What the schema cannot express, so that only the parser catches it (docs/scene.md):
  - duplicate keys (invalid_json at the second occurrence): JSON Schema sees parsed objects;
  - numbers that overflow a double, 1e400 (invalid_value): no JSON Schema instance holds them;
  - nesting deeper than max_json_depth (too_large);
  - eye == at, up parallel to at - eye (degenerate_camera at /camera);
  - far > near (invalid_value at /camera/far), left < right (at /camera/right) and
    bottom < top (at /camera/top), defaults included: comparisons between two fields;
  - (x, y, z) / w finite for a point light (invalid_value at /lights/i/position);
  - transform steps whose composed matrix overflows a double (invalid_value at
    /objects/i/transform);
  - an object's material name existing in /materials (invalid_value at /objects/i/material);
  - explicit meshes: positions and triangles lengths multiples of 3, normals length equal to
    the positions length, zero normals (invalid_value at .../positions, .../triangles,
    .../normals, .../normals/k), and indices less than the vertex count (index_out_of_range);
  - a mesh reference's id being held by a mesh store (unknown_mesh at .../mesh/ref): the CLI has
    none, so every well-formed reference is unknown_mesh there;
  - every configurable limit (too_large): width, height, pixels, pixel samples, lights,
    objects, materials, slices x stacks, face vertices, shininess, total vertices and
    triangles. Limits are configuration (GET /v1/info), not schema.
"""

import argparse
import concurrent.futures
import copy
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time

import jsonschema
from jsonschema import Draft202012Validator

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
SCHEMA_PATH = os.path.join(ROOT, "protocol", "scene.schema.json")
SCENES = os.path.join(ROOT, "tests", "data", "scenes")
VALID_DIR = os.path.join(SCENES, "valid")
INVALID_DIR = os.path.join(SCENES, "invalid")
MANIFEST_PATH = os.path.join(INVALID_DIR, "manifest.json")

CODES = {"invalid_json", "unknown_field", "missing_field", "wrong_type", "invalid_value",
         "degenerate_camera", "index_out_of_range", "too_large"}
SCHEMA_VERDICTS = {"rejects", "accepts", "not_json"}

# (code, pointer) pairs the parser may report first for a scene the schema accepts: the rules
# of docs/scene.md that a JSON Schema cannot express (see the module docstring). A parser fault
# outside this list on a schema-valid scene means the schema is too lax, or the parser strays
# from docs/scene.md.
SCHEMA_BLIND = [
    ("degenerate_camera", r"/camera"),                       # eye == at, up parallel
    ("invalid_value", r"/camera/far"),                       # far > near
    ("invalid_value", r"/camera/(right|top)"),               # left < right, bottom < top
    ("invalid_value", r"/lights/\d+/position"),              # (x, y, z) / w finite
    ("invalid_value", r"/objects/\d+/material"),             # the named material exists
    ("invalid_value", r"/objects/\d+/mesh/(positions|triangles|normals)"),  # lengths
    ("invalid_value", r"/objects/\d+/mesh/normals/\d+"),     # a zero normal
    ("index_out_of_range", r"/objects/\d+/mesh/(faces/\d+/\d+|triangles/\d+)"),
    # Limits (default values: max_width / max_height 8192, max_pixels 2^24,
    # max_pixel_samples 2^25, max_lights 16, max_objects 1024, max_materials 1024,
    # max_tessellation 2^20, max_face_vertices 256, max_shininess 1e6, max_vertices and
    # max_triangles 2^22). An integer parameter too big for its type (slices = 2^32) may be
    # reported at itself or at its primitive: both are too_large, both fine.
    ("too_large", r"/image(/width|/height)?"),
    ("too_large", r"/(lights|objects|materials)"),
    ("too_large", r"/objects/\d+/mesh/(sphere|plane|cylinder|cone|torus|teapot)(/[a-z_]+(/\d+)?)?"),
    ("too_large", r"/objects/\d+/mesh/faces/\d+"),
    ("too_large", r"(/materials/[^/]+|/objects/\d+/material)/shininess"),
    ("invalid_value", r"/objects/\d+/transform"),            # composed steps overflow
    ("unknown_mesh", r"/objects/\d+/mesh/ref"),  # the CLI has no mesh store (docs/scene.md)
]
SCHEMA_BLIND = [(code, re.compile(pattern + r"\Z")) for code, pattern in SCHEMA_BLIND]

SEED = 20240917
DEFAULT_MUTANTS = 5000
MAX_PRINTED_MUTANTS = 50


class Report:
    def __init__(self):
        self.failures = []

    def fail(self, message, quiet=False):
        self.failures.append(message)
        if not quiet:
            print("FAIL " + message, flush=True)


# ---------------------------------------------------------------- schema

def load_validator(report):
    with open(SCHEMA_PATH, "rb") as f:
        schema = json.loads(f.read())
    try:
        Draft202012Validator.check_schema(schema)
    except jsonschema.exceptions.SchemaError as error:
        report.fail(f"{SCHEMA_PATH}: not a valid draft 2020-12 schema: {error.message} "
                    f"at {'/'.join(map(str, error.absolute_path))}")
        return None
    if schema.get("$schema") != "https://json-schema.org/draft/2020-12/schema":
        report.fail(f"{SCHEMA_PATH}: $schema is not draft 2020-12")
    if schema.get("$id") != "/v1/scene.schema.json":
        report.fail(f"{SCHEMA_PATH}: $id is not /v1/scene.schema.json")

    class LocalOnly(jsonschema.RefResolver):
        # Every reference is local (#/$defs/...); never fetch anything.
        def resolve_remote(self, uri):
            raise jsonschema.exceptions.RefResolutionError(f"remote reference {uri} refused")

    resolver = LocalOnly.from_schema(schema, id_of=Draft202012Validator.ID_OF)
    return Draft202012Validator(schema, resolver=resolver)


def schema_errors(validator, document):
    """Sorted error strings (empty: accepted)."""
    errors = []
    for error in validator.iter_errors(document):
        where = "/" + "/".join(str(p) for p in error.absolute_path)
        errors.append(f"{where}: {error.message[:160]}")
    return sorted(errors)


def stray_errors(validator, document, pointer):
    target = [unescape(t) for t in pointer.split("/")[1:]]
    strays = []
    for error in validator.iter_errors(document):
        path = [str(p) for p in error.absolute_path]
        shorter = min(len(path), len(target))
        if path[:shorter] != target[:shorter]:
            strays.append("/" + "/".join(path) + ": " + error.message[:120])
    return strays


def unescape(token):
    return token.replace("~1", "/").replace("~0", "~")


# ---------------------------------------------------------------- Python's view of the text

def python_reading(data):
    """(document, reason) where reason says why Python's json cannot represent the text
    faithfully (None when it can): a syntax error, duplicate keys, non-finite numbers, lone
    surrogates."""
    duplicates = []

    def pairs(items):
        keys = [k for k, _ in items]
        if len(set(keys)) != len(keys):
            duplicates.append(keys)
        return dict(items)

    try:
        document = json.loads(data, object_pairs_hook=pairs)
    except (ValueError, UnicodeDecodeError) as error:
        return None, f"Python cannot parse it ({error})"
    if duplicates:
        return document, "duplicate keys (Python keeps the last)"
    bad = []

    def visit(node):
        if isinstance(node, float) and not math.isfinite(node):
            bad.append("a non-finite number")
        elif isinstance(node, str) and any(0xD800 <= ord(c) <= 0xDFFF for c in node):
            bad.append("a lone surrogate")
        elif isinstance(node, dict):
            for k, v in node.items():
                visit(k)
                visit(v)
        elif isinstance(node, list):
            for v in node:
                visit(v)

    visit(document)
    if bad:
        return document, f"Python reads {bad[0]}"
    return document, None


# ---------------------------------------------------------------- the CLI

def start_cli(cli, files):
    return subprocess.Popen([cli, "validate", "--jsonl", *files], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


def finish_cli(process, files, report):
    """{absolute path: result object}; missing files are reported."""
    out, err = process.communicate()
    results = {}
    if process.returncode not in (0, 1):
        report.fail(f"CLI exited with {process.returncode} on a batch of {len(files)} files "
                    f"(first {files[0]}): {err.decode(errors='replace').strip()[:500]}")
    for line in out.decode(errors="replace").splitlines():
        if not line.strip():
            continue
        try:
            result = json.loads(line)
            results[os.path.abspath(result["file"])] = result
        except (ValueError, KeyError, TypeError):
            report.fail(f"CLI printed a line that is not a result object: {line[:200]}")
    for f in files:
        if f not in results:
            report.fail(f"CLI printed no result for {f}")
    all_valid = all(results.get(f, {}).get("valid") is True for f in files)
    if process.returncode == 0 and not all_valid or process.returncode == 1 and all_valid:
        report.fail(f"CLI exit status {process.returncode} does not match its results "
                    f"(batch starting {files[0]})")
    return results


def run_cli(cli, files, report, batches=None):
    """Runs the CLI over files in a few concurrent batches."""
    workers = max(1, min(4, os.cpu_count() or 1))
    batches = batches or workers
    size = max(1, -(-len(files) // batches))
    chunks = [files[i:i + size] for i in range(0, len(files), size)]
    results = {}
    with concurrent.futures.ThreadPoolExecutor(workers) as pool:
        futures = [pool.submit(lambda c: finish_cli(start_cli(cli, c), c, report), chunk)
                   for chunk in chunks]
        for future in futures:
            results.update(future.result())
    return results


def first_fault(result):
    problem = result.get("problem") or {}
    return problem.get("code"), problem.get("pointer"), problem.get("detail", "")


def check_problem_shape(name, result, report):
    problem = result.get("problem")
    if not isinstance(problem, dict):
        report.fail(f"{name}: invalid, but no problem document: {result}")
        return
    for member in ("code", "detail"):
        if member not in problem:
            report.fail(f"{name}: problem document without {member}: {problem}")
    errors = problem.get("errors")
    if errors is not None:
        if not isinstance(errors, list) or not errors or len(errors) > 16:
            report.fail(f"{name}: problem 'errors' must list 1 to 16 faults: {errors}")
        elif (errors[0].get("code"), errors[0].get("pointer")) != (problem.get("code"),
                                                                   problem.get("pointer")):
            report.fail(f"{name}: problem leads with {problem.get('code')} at "
                        f"{problem.get('pointer')!r} but errors[0] is {errors[0]}")


# ---------------------------------------------------------------- corpus

def corpus_files():
    valid = sorted(os.path.join(VALID_DIR, f) for f in os.listdir(VALID_DIR)
                   if f.endswith(".json"))
    invalid = sorted(os.path.join(INVALID_DIR, f) for f in os.listdir(INVALID_DIR)
                     if f.endswith(".json") and f != "manifest.json")
    return valid, invalid


def check_manifest(manifest, invalid, report):
    names = {os.path.basename(f) for f in invalid}
    for name in sorted(names - set(manifest)):
        report.fail(f"invalid/{name}: not in manifest.json")
    for name in sorted(set(manifest) - names):
        report.fail(f"manifest.json: {name} has no file")
    for name, entry in sorted(manifest.items()):
        if entry.get("code") not in CODES:
            report.fail(f"manifest.json: {name}: unknown code {entry.get('code')!r}")
        if not isinstance(entry.get("pointer"), str):
            report.fail(f"manifest.json: {name}: pointer must be a string")
        if entry.get("schema") not in SCHEMA_VERDICTS:
            report.fail(f"manifest.json: {name}: schema must be one of {sorted(SCHEMA_VERDICTS)}")
        if not entry.get("description"):
            report.fail(f"manifest.json: {name}: no description")


def check_corpus(validator, cli, report):
    valid, invalid = corpus_files()
    with open(MANIFEST_PATH, "rb") as f:
        manifest = json.loads(f.read())
    check_manifest(manifest, invalid, report)

    process_results = None
    if cli:
        files = valid + invalid
        process_results = run_cli(cli, files, report)

    for path in valid:
        name = "valid/" + os.path.basename(path)
        with open(path, "rb") as f:
            document, reason = python_reading(f.read())
        if reason:
            report.fail(f"{name}: corpus bug: {reason}")
        else:
            errors = schema_errors(validator, document)
            if errors:
                report.fail(f"{name}: schema rejects a valid scene: {'; '.join(errors[:3])}")
        if process_results is not None and path in process_results:
            result = process_results[path]
            if result.get("valid") is not True:
                code, pointer, detail = first_fault(result)
                report.fail(f"{name}: parser rejects a valid scene: {code} at {pointer!r}: "
                            f"{detail}")
            elif not re.fullmatch(r"sha256:[0-9a-f]{64}", str(result.get("hash"))):
                report.fail(f"{name}: valid, but hash is {result.get('hash')!r}")

    for path in invalid:
        base = os.path.basename(path)
        name = "invalid/" + base
        entry = manifest.get(base)
        if entry is None:
            continue
        with open(path, "rb") as f:
            document, reason = python_reading(f.read())
        if entry["schema"] == "not_json":
            if reason is None:
                report.fail(f"{name}: corpus bug: marked not_json, but Python reads it "
                            f"faithfully (schema says "
                            f"{'accepts' if not schema_errors(validator, document) else 'rejects'})")
        elif reason:
            report.fail(f"{name}: corpus bug: marked {entry['schema']}, but {reason}")
        else:
            errors = schema_errors(validator, document)
            verdict = "rejects" if errors else "accepts"
            if verdict != entry["schema"]:
                detail = f": {'; '.join(errors[:3])}" if errors else ""
                report.fail(f"{name}: schema {verdict}, manifest says {entry['schema']}{detail}")
            # One fault per file: every schema error must lie on the path to the fault (a
            # oneOf reports at the mesh, an additionalProperties at the object, ...).
            for stray in stray_errors(validator, document, entry["pointer"]):
                report.fail(f"{name}: corpus bug? a schema error away from the manifest "
                            f"pointer {entry['pointer']!r}: {stray}")
        if process_results is not None and path in process_results:
            result = process_results[path]
            if result.get("valid") is not False:
                report.fail(f"{name}: parser accepts it; expected {entry['code']} at "
                            f"{entry['pointer']!r} ({entry['description']})")
                continue
            check_problem_shape(name, result, report)
            code, pointer, detail = first_fault(result)
            if (code, pointer) != (entry["code"], entry["pointer"]):
                report.fail(f"{name}: parser reports {code} at {pointer!r}, expected "
                            f"{entry['code']} at {entry['pointer']!r} ({entry['description']}); "
                            f"detail: {detail}")
            if "line" in entry:
                found = re.search(r"line (\d+), column (\d+)", detail or "")
                where = (int(found.group(1)), int(found.group(2))) if found else None
                if where != (entry["line"], entry["column"]):
                    report.fail(f"{name}: expected line {entry['line']}, column "
                                f"{entry['column']} in the detail: {detail!r}")
    return len(valid), len(invalid)


# ---------------------------------------------------------------- mutation test

ENUM_STRINGS = ["perspective", "orthographic", "vertex", "fragment", "blinn-phong", "phong",
                "world", "eye", "smooth", "flat", "fast", "balanced", "small", "gold", "", "X"]
SPECIAL_NUMBERS = [0, -0.0, 1, -1, 2, 3, 0.5, 8, 16, 90, 91, 180, 179.5, 1e6, 1e7, 8192, 8193,
                   1024, 1025, 1048577, 4294967295, 4294967808, 2 ** 64 + 1, 1e20, 1e300,
                   -1e300, 5e-324, 1e308, -1e308]
OTHER_TYPES = ["x", "1", True, False, None, {}, [], 0, 1.5, -1, [0, 0, 0], [1, 1, 1, 1],
               {"a": 1}, [[0, 1, 2]]]


def collect(schema_node, keys):
    if isinstance(schema_node, dict):
        for k, v in schema_node.items():
            if k == "properties" and isinstance(v, dict):
                keys.update(v)
            collect(v, keys)
    elif isinstance(schema_node, list):
        for v in schema_node:
            collect(v, keys)
    return keys


def nodes(document, path=()):
    yield path, document
    if isinstance(document, dict):
        for k, v in document.items():
            yield from nodes(v, path + (k,))
    elif isinstance(document, list):
        for i, v in enumerate(document):
            yield from nodes(v, path + (i,))


def get(document, path):
    for step in path:
        document = document[step]
    return document


def pointer_of(path):
    return "".join("/" + str(p).replace("~", "~0").replace("/", "~1") for p in path)


def mutate_once(rng, document, known_keys, value_pool):
    """Mutates document in place; returns a description or None when nothing applied."""
    everything = list(nodes(document))
    path, value = everything[rng.randrange(len(everything))]
    where = pointer_of(path)

    def put(new):
        nonlocal document
        if not path:
            return None
        parent = get(document, path[:-1])
        parent[path[-1]] = new
        return True

    choices = ["retype", "pool"]
    if path:
        choices += ["remove"] * 3
    if isinstance(value, bool):
        choices += ["flip"]
    elif isinstance(value, (int, float)):
        choices += ["number"] * 6
    elif isinstance(value, str):
        choices += ["string"] * 3
    elif isinstance(value, list):
        choices += ["list"] * 4
    elif isinstance(value, dict):
        choices += ["dict"] * 4
    op = rng.choice(choices)

    if op == "remove":
        parent = get(document, path[:-1])
        del parent[path[-1]]
        return f"remove {where}"
    if op == "retype":
        new = copy.deepcopy(rng.choice(OTHER_TYPES))
        if not path:
            return None
        put(new)
        return f"{where} = {json.dumps(new)}"
    if op == "pool":
        new = copy.deepcopy(rng.choice(value_pool))
        if not path:
            return None
        put(new)
        return f"{where} = {json.dumps(new)[:60]}"
    if op == "flip":
        put(not value)
        return f"{where} = {json.dumps(not value)}"
    if op == "number":
        kind = rng.randrange(10)
        if kind == 0:
            new = -value
        elif kind == 1:
            new = rng.choice([0, -1])
        elif kind in (2, 3):
            # Off by one: finds the boundaries of minimum / exclusiveMinimum / enum.
            new = value + rng.choice([1, -1])
        elif kind == 4:
            new = value + rng.choice([0.5, -0.5, 1e-9, -1e-9])
        elif kind == 5:
            new = value * rng.choice([2, 0.5, 10, 1000, 1e6, -1, 1e-3, 3])
        elif kind == 6:
            new = float(value)
        else:
            new = rng.choice(SPECIAL_NUMBERS)
        if isinstance(new, float) and not math.isfinite(new):
            return None
        put(new)
        return f"{where} = {json.dumps(new)}"
    if op == "string":
        new = rng.choice(ENUM_STRINGS + [value + "s", value.upper()])
        put(new)
        return f"{where} = {json.dumps(new)}"
    if op == "list":
        kind = rng.randrange(6)
        if kind == 0 and value:
            value.pop()
            return f"pop the last element of {where}"
        if kind == 1 and value:
            del value[rng.randrange(len(value))]
            return f"delete an element of {where}"
        if kind == 2 and value:
            value.append(copy.deepcopy(rng.choice(value)))
            return f"append a copy of an element to {where}"
        if kind == 3:
            value.append(rng.choice([0, 1, -1, 0.5, "x", None, [0, 1, 2]]))
            return f"append {json.dumps(value[-1])} to {where}"
        if kind == 4:
            value.clear()
            return f"empty {where}"
        if kind == 5 and path:
            put([value])
            return f"wrap {where} in an array"
        return None
    if op == "dict":
        kind = rng.randrange(4)
        if kind == 0:
            key = rng.choice(["zz_unknown", "Width", "colour", "name"])
        elif kind in (1, 2):
            key = rng.choice(known_keys)
        else:
            if not value:
                return None
            old = rng.choice(sorted(value))
            key = rng.choice(known_keys)
            if key in value:
                return None
            value[key] = value.pop(old)
            return f"rename {where}/{old} to {key}"
        if key in value:
            return None
        value[key] = copy.deepcopy(rng.choice(value_pool + OTHER_TYPES))
        return f"add {where}/{key} = {json.dumps(value[key])[:60]}"
    return None


def make_mutants(count, seed):
    with open(SCHEMA_PATH, "rb") as f:
        known_keys = sorted(collect(json.loads(f.read()), set()) - {"$defs"})
    bases = []
    value_pool = []
    valid, _ = corpus_files()
    for path in valid:
        with open(path, "rb") as f:
            data = f.read()
        document = json.loads(data)
        # Big scenes mutate slowly and add little beyond their size: sample them less.
        weight = 1 if len(data) > 4000 else 8
        bases += [(os.path.basename(path), document)] * weight
        for _, node in nodes(document):
            text = json.dumps(node)
            if len(text) < 120:
                value_pool.append(node)
    value_pool = [json.loads(t) for t in sorted({json.dumps(v) for v in value_pool})]

    rng = random.Random(seed)
    seen = set()
    mutants = []
    attempts = 0
    while len(mutants) < count and attempts < count * 20:
        attempts += 1
        base_name, base = bases[rng.randrange(len(bases))]
        document = copy.deepcopy(base)
        steps = []
        for _ in range(1 if rng.random() < 0.75 else 2):
            description = mutate_once(rng, document, known_keys, value_pool)
            if description:
                steps.append(description)
        if not steps:
            continue
        try:
            text = json.dumps(document, allow_nan=False)
        except ValueError:
            continue
        if text in seen or document == base:
            continue
        seen.add(text)
        mutants.append((base_name, "; ".join(steps), text, document))
    return mutants


def schema_blind(code, pointer):
    return any(code == c and pointer is not None and p.match(pointer) for c, p in SCHEMA_BLIND)


def check_mutants(validator, cli, count, seed, keep, report):
    started = time.monotonic()
    mutants = make_mutants(count, seed)
    passed = failed = 0
    with tempfile.TemporaryDirectory(prefix="halfway-mutants-") as directory:
        files = []
        for i, (_, _, text, _) in enumerate(mutants):
            path = os.path.join(directory, f"m{i:05d}.json")
            with open(path, "w") as f:
                f.write(text)
            files.append(path)
        # The CLI runs while Python checks the schema.
        workers = max(1, min(4, os.cpu_count() or 1))
        size = max(1, -(-len(files) // workers))
        chunks = [files[i:i + size] for i in range(0, len(files), size)]
        processes = [(start_cli(cli, chunk), chunk) for chunk in chunks]
        verdicts = [validator.is_valid(document) for _, _, _, document in mutants]
        results = {}
        for process, chunk in processes:
            results.update(finish_cli(process, chunk, report))

        stats = {}
        for i, (base_name, steps, text, document) in enumerate(mutants):
            result = results.get(files[i])
            if result is None:
                failed += 1
                continue
            parser_ok = result.get("valid") is True
            schema_ok = verdicts[i]
            code, pointer, detail = first_fault(result)
            stats[(parser_ok, schema_ok)] = stats.get((parser_ok, schema_ok), 0) + 1
            problem = None
            if parser_ok and not schema_ok:
                errors = schema_errors(validator, document)
                problem = (f"parser accepts, schema rejects: {'; '.join(errors[:2])}")
            elif not parser_ok and schema_ok and not schema_blind(code, pointer):
                problem = (f"schema accepts, parser rejects with {code} at {pointer!r}, which "
                           f"the schema should express (or the parser strays from "
                           f"docs/scene.md): {detail}")
            if problem is None:
                passed += 1
                continue
            failed += 1
            if failed == MAX_PRINTED_MUTANTS + 1:
                print("(more failing mutants are counted, not printed; --keep-failing DIR "
                      "keeps them all)")
            report.fail(f"mutant m{i:05d} of valid/{base_name} ({steps}): {problem}"
                        + (f"\n     {text}" if len(text) < 400 else ""),
                        quiet=failed > MAX_PRINTED_MUTANTS)
            if keep:
                os.makedirs(keep, exist_ok=True)
                with open(os.path.join(keep, f"m{i:05d}.json"), "w") as f:
                    f.write(text)
    elapsed = time.monotonic() - started
    print(f"mutants: {len(mutants)} (seed {seed}); parser/schema both accept "
          f"{stats.get((True, True), 0)}, both reject {stats.get((False, False), 0)}, "
          f"only the parser rejects {stats.get((False, True), 0)}, "
          f"only the schema rejects {stats.get((True, False), 0)}; {elapsed:.1f} s")
    return passed, failed


# ---------------------------------------------------------------- main

def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cli", nargs="?", help="path of the halfway CLI")
    parser.add_argument("--schema-only", action="store_true",
                        help="check the schema and the corpus's schema verdicts only")
    parser.add_argument("--mutants", type=int, default=DEFAULT_MUTANTS)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--keep-failing", metavar="DIR",
                        help="write the mutants that fail into DIR")
    args = parser.parse_args()
    if not args.schema_only and not args.cli:
        parser.error("the CLI path is required unless --schema-only is given")
    cli = None
    if not args.schema_only:
        cli = os.path.abspath(args.cli)
        if not os.access(cli, os.X_OK):
            parser.error(f"{cli} is not an executable")

    started = time.monotonic()
    report = Report()
    validator = load_validator(report)
    if validator is None:
        return 1
    valid_count, invalid_count = check_corpus(validator, cli, report)
    corpus_failures = len(report.failures)
    print(f"corpus: {valid_count} valid and {invalid_count} invalid scenes, "
          f"{corpus_failures} disagreements"
          + (" (schema only)" if args.schema_only else ""))
    if args.schema_only:
        print("schema agreement: skipped (--schema-only)")
    else:
        passed, failed = check_mutants(validator, cli, args.mutants, args.seed,
                                       args.keep_failing, report)
        print(f"schema agreement: {passed} passed, {failed} failed")
    print(f"{len(report.failures)} failures in {time.monotonic() - started:.1f} s")
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
