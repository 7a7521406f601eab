#!/usr/bin/env python3
"""The OpenAPI document halfwayd serves, under a standard linter (Redocly CLI, recommended rules
as redocly.yaml sets them): written by dump_openapi, linted offline, clean = no error and no
warning. Also checks what the linter does not: no $ref leaves the document.

usage: check_openapi.py DUMP_OPENAPI_EXE

Redocly comes from this folder's package-lock.json (`npm ci --prefix tests/unit/openapi`, which
./run.sh test runs). Without it installed the test is skipped (exit 77) and says how to install
it; CI always installs it, so there it runs."""

import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REDOCLY = os.path.join(HERE, "node_modules", ".bin", "redocly")
SKIP = 77


def references(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "$ref" and isinstance(value, str):
                yield value
            else:
                yield from references(value)
    elif isinstance(node, list):
        for item in node:
            yield from references(item)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    if not os.path.exists(REDOCLY):
        print("SKIP: Redocly CLI is not installed here; run "
              "`npm ci --prefix tests/unit/openapi` (./run.sh test does)")
        return SKIP
    text = subprocess.run([sys.argv[1]], check=True, capture_output=True, text=True).stdout
    document = json.loads(text)
    external = [ref for ref in references(document) if not ref.startswith("#/")]
    if external:
        print("FAIL: references that leave the document:", external)
        return 1
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "openapi.json")
        with open(path, "w", encoding="utf-8") as out:
            out.write(text)
        lint = subprocess.run(
            [REDOCLY, "lint", path, "--config", os.path.join(HERE, "redocly.yaml"),
             "--format", "stylish"],
            capture_output=True, text=True, timeout=120,
            env=dict(os.environ, REDOCLY_TELEMETRY="off", REDOCLY_SUPPRESS_UPDATE_NOTICE="true"))
    report = lint.stdout + lint.stderr
    print(report)
    if lint.returncode != 0:
        print("FAIL: the linter found errors")
        return 1
    if "warning" in report.lower():
        print("FAIL: the linter found warnings")
        return 1
    print(f"PASS: {len(list(references(document)))} references, all inside; lint clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
