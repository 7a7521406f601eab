#!/usr/bin/python3
"""Writes the scenes of this corpus that are too big or too byte-exact to keep by hand.

    /usr/bin/python3 tests/data/scenes/generate_large.py

Regenerates, deterministically, the files below (they are committed; rerun after changing
this script). Their expected faults are in invalid/manifest.json like every other file's.

- at the scene limits of docs/scene.md (default limits): 16 lights, 1024 objects, 1024
  materials, a face of 256 vertices (valid) and one past each (too_large);
- nesting of exactly 32 containers (valid JSON, wrong_type) and of 33 (too_large);
- invalid UTF-8 (invalid_json), written as bytes so no editor can "fix" them.
"""

import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VALID = os.path.join(HERE, "valid")
INVALID = os.path.join(HERE, "invalid")


def write_bytes(directory, name, data):
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, name), "wb") as out:
        out.write(data)


def write_scene(directory, name, scene):
    # One object or light per line: readable, and diffs stay small.
    parts = []
    for key, value in scene.items():
        if isinstance(value, list) and len(value) > 4:
            items = ",\n    ".join(json.dumps(item, separators=(", ", ": ")) for item in value)
            parts.append(f'  "{key}": [\n    {items}\n  ]')
        elif isinstance(value, dict) and len(value) > 4:
            items = ",\n    ".join(
                f"{json.dumps(k)}: {json.dumps(v, separators=(', ', ': '))}"
                for k, v in value.items())
            parts.append(f'  "{key}": {{\n    {items}\n  }}')
        else:
            parts.append(f'  "{key}": {json.dumps(value, separators=(", ", ": "))}')
    write_bytes(directory, name, ("{\n" + ",\n".join(parts) + "\n}\n").encode())


def lights(count):
    # Point lights on a ring around the scene, all valid.
    result = []
    for i in range(count):
        angle = 2 * math.pi * i / count
        result.append({"position": [round(5 * math.cos(angle), 6), 2, round(5 * math.sin(angle), 6), 1],
                       "diffuse": [0.1, 0.1, 0.1]})
    return result


def objects(count):
    # A grid of small boxes, 32 per row, all in front of the default camera.
    result = []
    for i in range(count):
        x, y = i % 32, i // 32
        result.append({"mesh": {"box": {"size": [0.05, 0.05, 0.05]}},
                       "transform": [{"translate": [round(-1.55 + 0.1 * x, 6),
                                                    round(-1.55 + 0.1 * y, 6), 0]}]})
    return result


def materials(count):
    return {f"m{i:04d}": {"diffuse": [i / count, 0.5, 0.5]} for i in range(count)}


def polygon(vertex_count):
    # A convex polygon in the z = 0 plane: one face of vertex_count vertices.
    positions = []
    for i in range(vertex_count):
        angle = 2 * math.pi * i / vertex_count
        positions += [round(math.cos(angle), 9), round(math.sin(angle), 9), 0]
    return {"objects": [{"mesh": {"positions": positions, "faces": [list(range(vertex_count))]}}]}


def nested_objects(depth):
    # depth containers in all: the scene object, "objects", and depth - 2 arrays inside it.
    arrays = depth - 1
    return ('{"objects": ' + "[" * arrays + "]" * arrays + "}\n").encode()


def main():
    write_scene(VALID, "lights_16.json",
                {"lights": lights(16), "objects": [{"mesh": {"sphere": {}}}]})
    write_scene(INVALID, "too_large_lights_17.json",
                {"lights": lights(17), "objects": [{"mesh": {"sphere": {}}}]})
    write_scene(VALID, "objects_1024.json", {"objects": objects(1024)})
    write_scene(INVALID, "too_large_objects_1025.json", {"objects": objects(1025)})
    write_scene(VALID, "materials_1024.json",
                {"materials": materials(1024),
                 "objects": [{"mesh": {"sphere": {}}, "material": "m1023"}]})
    write_scene(INVALID, "too_large_materials_1025.json",
                {"materials": materials(1025),
                 "objects": [{"mesh": {"sphere": {}}, "material": "m0000"}]})
    write_scene(VALID, "face_256_vertices.json", polygon(256))
    write_scene(INVALID, "too_large_face_257_vertices.json", polygon(257))

    # 32 containers: within max_json_depth, so the fault is objects[0] being an array.
    write_bytes(INVALID, "wrong_type_nesting_32.json", nested_objects(32))
    # 33 containers: the 33rd, at /objects followed by 31 times /0, is too deep.
    write_bytes(INVALID, "too_large_nesting_33.json", nested_objects(33))

    # Invalid UTF-8. The column in the manifest is the byte where the text stops being UTF-8.
    write_bytes(INVALID, "json_invalid_utf8_byte.json",
                b'{"objects": [{"mesh": {"sphere": {}}, "material": "gold\xff"}]}\n')
    write_bytes(INVALID, "json_invalid_utf8_overlong.json",
                b'{"objects": [], "shading": "\xc0\xaf"}\n')
    write_bytes(INVALID, "json_invalid_utf8_truncated.json",
                b'{"objects": [],\n "materials": {"\xe2\x82": {}}}\n')
    write_bytes(INVALID, "json_invalid_utf8_surrogate_bytes.json",
                b'{"objects": [], "model": "\xed\xa0\x80"}\n')
    return 0


if __name__ == "__main__":
    sys.exit(main())
