#!/usr/bin/env python3
"""Holds server/ and renderer/ to the rooms their READMEs name.

Each README has a table of rooms from the top floor down. A room is a folder under src/ and the
same folder under include/halfway/NAME/ ("." for the files directly there). The checks:
- every folder there is a room of the table, and every room of the table is a folder;
- no include runs up: a file includes only its own room and the rooms below it;
- no circle: a source and its header are one unit, and no unit reaches itself through includes.
And README.md's layout table names every top-level folder of the repository, and only folders
that exist.
Exit status 0 when all hold; each fault is printed with its file and line.

Usage: check_layers.py [REPOSITORY_ROOT]   (default: two folders above this script)
       check_layers.py --self-test         (each check shown to fail on a tree made to fail it)
"""
import os
import re
import subprocess
import sys
import tempfile

COMPONENTS = ("server", "renderer")
INCLUDE = re.compile(r'^\s*#\s*include\s+([<"])([^>"]+)[>"]', re.M)


def rooms_of(readme):
    rooms = []
    for line in open(readme, encoding="utf-8"):
        match = re.match(r"\|\s*`([^`]+)`\s*\|", line)
        if match:
            rooms.append(match.group(1).rstrip("/") or ".")
    return rooms


def source_files(root, component):
    for base in (f"{component}/src", f"{component}/include/halfway/{component}"):
        for folder, _, names in os.walk(os.path.join(root, base)):
            for name in sorted(names):
                if name.endswith((".cpp", ".hpp")):
                    path = os.path.join(folder, name)
                    yield os.path.relpath(path, root), os.path.relpath(path, os.path.join(root, base))


def room_of(relative):
    folder = os.path.dirname(relative)
    return folder.split(os.sep)[0] if folder else "."


def check(root):
    faults = []
    for component in COMPONENTS:
        readme = os.path.join(root, component, "README.md")
        rooms = rooms_of(readme)
        if not rooms:
            faults.append(f"{component}/README.md: no table of rooms")
            continue
        rank = {room: index for index, room in enumerate(rooms)}
        files = dict(source_files(root, component))
        folders = {room_of(relative) for relative in files.values()}
        for folder in sorted(folders - set(rooms)):
            faults.append(f"{component}/README.md: the folder {folder}/ is not in the table of rooms")
        for room in rooms:
            if room not in folders:
                faults.append(f"{component}/README.md: the room {room}/ has no folder")
        by_relative = {}
        for path, relative in files.items():
            by_relative.setdefault(relative, []).append(path)
        unit = lambda path: os.path.splitext(path.replace(f"include/halfway/{component}", "src"))[0]
        edges = {}
        for path, relative in files.items():
            text = open(os.path.join(root, path), encoding="utf-8").read()
            for match in INCLUDE.finditer(text):
                bracket, target = match.groups()
                line = text.count("\n", 0, match.start()) + 1
                prefix = f"halfway/{component}/"
                if bracket == "<" and target.startswith(prefix):
                    included = target[len(prefix):]
                elif bracket == '"':
                    beside = os.path.normpath(os.path.join(os.path.dirname(relative), target))
                    included = beside if beside in by_relative else target
                else:
                    continue
                if included not in by_relative:
                    continue
                mine, theirs = room_of(relative), room_of(included)
                if mine in rank and theirs in rank and rank[theirs] < rank[mine]:
                    faults.append(f"{path}:{line}: includes {target}, in {theirs}/, a room above {mine}/")
                for target_path in by_relative[included]:
                    if unit(target_path) != unit(path):
                        edges.setdefault(unit(path), set()).add(unit(target_path))
        faults += [f"{component}: include circle {' -> '.join(circle)}" for circle in circles(edges)]
    return faults + layout_faults(root)


def layout_faults(root):
    """README.md's layout table against the repository's top-level folders."""
    faults, listed = [], set()
    text = open(os.path.join(root, "README.md"), encoding="utf-8").read()
    section = re.search(r"^## Layout\n(.*?)(?=^## )", text, re.M | re.S)
    if not section:
        return ["README.md: no Layout section"]
    for match in re.finditer(r"^\|\s*`([^`]+)/`\s*\|", section.group(1), re.M):
        folder = match.group(1)
        listed.add(folder.split("/")[0])
        if not os.path.isdir(os.path.join(root, folder)):
            faults.append(f"README.md: the layout table names {folder}/, which does not exist")
    for folder in sorted(top_level_folders(root) - listed):
        faults.append(f"README.md: the layout table does not name the folder {folder}/")
    return faults


def top_level_folders(root):
    try:
        listing = subprocess.run(["git", "-C", root, "ls-files"], check=True,
                                 capture_output=True, text=True).stdout.split("\n")
        tops = {name.split("/")[0] for name in listing if "/" in name}
    except (OSError, subprocess.CalledProcessError):
        tops = {name for name in os.listdir(root) if os.path.isdir(os.path.join(root, name))}
    return {name for name in tops if not name.startswith(".")}


def circles(edges):
    found, state = [], {}

    def visit(node, trail):
        state[node] = "open"
        trail.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                found.append(trail[trail.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, trail)
        trail.pop()
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return found


def write(root, path, text):
    os.makedirs(os.path.dirname(os.path.join(root, path)), exist_ok=True)
    with open(os.path.join(root, path), "w", encoding="utf-8") as out:
        out.write(text)


def self_test():
    """A small tree that holds, then one fault at a time: each must be reported."""
    table = "| room | what |\n|---|---|\n| `top/` | t |\n| `low/` | l |\n| `.` | shared |\n"
    good = {
        "README.md": "## Layout\n\n| folder | what |\n|---|---|\n| `server/` | s |\n"
                     "| `renderer/` | r |\n\n## Next\n",
        "server/README.md": table,
        "renderer/README.md": table,
        "server/src/top/a.cpp": '#include <halfway/server/top/a.hpp>\n#include "low/b.hpp"\n',
        "server/include/halfway/server/top/a.hpp": "#include <halfway/server/low/b.hpp>\n",
        "server/include/halfway/server/low/b.hpp": "#include <halfway/server/c.hpp>\n",
        "server/include/halfway/server/c.hpp": "",
        "renderer/src/low/d.cpp": '#include "low/e.hpp"\n',
        "renderer/src/low/e.hpp": "#include <halfway/renderer/y.hpp>\n",
        "renderer/src/top/x.cpp": '#include "low/e.hpp"\n',
        "renderer/include/halfway/renderer/y.hpp": "",
    }
    cases = {
        "nothing": ({}, None),
        "an include up": ({"server/src/low/f.cpp": "#include <halfway/server/top/a.hpp>\n"},
                          "a room above"),
        "a private include up": ({"renderer/src/low/g.cpp": '#include "top/h.hpp"\n',
                                  "renderer/src/top/h.hpp": ""}, "a room above"),
        "a circle in a room": ({"renderer/src/low/e.hpp": '#include "low/i.hpp"\n',
                                "renderer/src/low/i.hpp": '#include "low/e.hpp"\n'},
                               "include circle"),
        "an include up from the shared room": (
            {"renderer/include/halfway/renderer/y.hpp": "#include <halfway/renderer/low/e.hpp>\n"},
            "a room above"),
        "a folder not in the table": ({"server/src/attic/j.cpp": ""}, "not in the table"),
        "a room without a folder": ({"renderer/README.md": table + "| `gone/` | g |\n"},
                                    "has no folder"),
        "a folder not in the layout": ({"extra/k.txt": ""}, "does not name the folder extra/"),
        "a layout row without a folder": (
            {"README.md": good["README.md"].replace("## Next", "| `ghost/` | g |\n\n## Next")},
            "names ghost/"),
    }
    failed = 0
    for name, (changes, expected) in cases.items():
        with tempfile.TemporaryDirectory() as root:
            for path, text in {**good, **changes}.items():
                write(root, path, text)
            faults = check(root)
        ok = not faults if expected is None else any(expected in fault for fault in faults)
        print(f"{'ok' if ok else 'FAIL'}: {name}: {faults or 'no faults'}")
        failed += not ok
    print(f"self-test: {len(cases) - failed} passed, {failed} failed")
    return 1 if failed else 0


def main():
    if sys.argv[1:] == ["--self-test"]:
        return self_test()
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..", "..")
    faults = check(os.path.abspath(root))
    for fault in faults:
        print(fault)
    print(f"{'FAIL' if faults else 'ok'}: {len(faults)} faults in the rooms of {', '.join(COMPONENTS)}")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
