#!/usr/bin/env python3
"""Holds server/ and renderer/ to the rooms their READMEs name.

Each README has a table of rooms from the top floor down. A room is a folder under src/ and the
same folder under include/halfway/NAME/ ("." for the files directly there). The checks:
- every folder there is a room of the table, and every room of the table is a folder;
- no include runs up: a file includes only its own room and the rooms below it;
- no circle: a source and its header are one unit, and no unit reaches itself through includes.
Exit status 0 when all hold; each fault is printed with its file and line.
"""
import os
import re
import sys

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
    return faults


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


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..", "..")
    faults = check(os.path.abspath(root))
    for fault in faults:
        print(fault)
    print(f"{'FAIL' if faults else 'ok'}: {len(faults)} faults in the rooms of {', '.join(COMPONENTS)}")
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
