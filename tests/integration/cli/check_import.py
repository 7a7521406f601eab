#!/usr/bin/env python3
"""`halfway import` as a person uses it: small model files in every format it reads, written
here (OBJ + MTL, STL, PLY, OFF, glTF with an embedded buffer), imported, checked by the
project's own parser (`halfway validate`), their triangle counts, materials, normals and
transforms compared with what the files say, the framed scene rendered (`halfway render`), and
garbage, truncated and hostile files refused with exit status 1 and a message, within the
memory and CPU bounds (docs/import.md).

usage: check_import.py PATH_TO_HALFWAY
Prints 'import: N passed, M failed' and exits non-zero on any failure.
"""
import json
import math
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
from check_examples import read_png as decode_png  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model_files import (CUBE_MTL, CUBE_OBJ, HOUSE_PLY, PYRAMID_OFF,  # noqa: E402
                         TETRAHEDRON_STL, quad_glb, quad_gltf)

halfway = sys.argv[1]
passed = failed = 0


def run(*args, timeout=120):
    return subprocess.run([halfway, *args], capture_output=True, text=True, timeout=timeout)


def check(name, condition, context=""):
    global passed, failed
    if condition:
        passed += 1
    else:
        failed += 1
        print(f"FAIL {name}\n{context}", file=sys.stderr)


def close(a, b, tolerance=1e-6):
    return len(a) == len(b) and all(abs(x - y) <= tolerance for x, y in zip(a, b))


def triangles_of(mesh):
    if "triangles" in mesh:
        return len(mesh["triangles"]) // 3
    return sum(len(face) - 2 for face in mesh["faces"])


def imported(tmp, model, *options):
    """(process, scene or None) of `halfway import MODEL -o OUT OPTIONS`."""
    out = Path(tmp) / (Path(model).name + ".json")
    r = run("import", str(model), "-o", str(out), *options)
    scene = json.loads(out.read_text()) if r.returncode == 0 and out.exists() else None
    return r, scene


def valid(path):
    r = run("validate", "--quiet", str(path))
    return r.returncode == 0, r.stderr


def read_png(data):
    """(width, height, rows of RGBA tuples): the examples test's PNG decoder, by row and pixel."""
    width, height, pixels = decode_png(data)
    return width, height, [[tuple(pixels[(y * width + x) * 4:(y * width + x) * 4 + 4])
                            for x in range(width)] for y in range(height)]


with tempfile.TemporaryDirectory() as tmp:
    d = Path(tmp)
    (d / "cube.obj").write_text(CUBE_OBJ)
    (d / "cube.mtl").write_text(CUBE_MTL)
    (d / "tet.stl").write_text(TETRAHEDRON_STL)
    (d / "house.ply").write_text(HOUSE_PLY)
    (d / "pyramid.off").write_text(PYRAMID_OFF)
    (d / "quad.gltf").write_text(quad_gltf())
    (d / "quad.glb").write_bytes(quad_glb())

    # OBJ + MTL: the quads kept as faces, the MTL's terms as halfway's, d as the diffuse alpha.
    r, scene = imported(tmp, d / "cube.obj")
    check("obj imports", r.returncode == 0 and scene is not None, r.stderr)
    if scene:
        ok, why = valid(d / "cube.obj.json")
        check("obj scene is valid", ok, why)
        check("obj one object", len(scene["objects"]) == 1, scene)
        mesh = scene["objects"][0]["mesh"]
        check("obj 12 triangles", triangles_of(mesh) == 12, mesh)
        check("obj 8 shared vertices", len(mesh["positions"]) == 24, mesh)
        check("obj no normals: the scene computes them", "normals" not in mesh, mesh)
        material = scene["materials"][scene["objects"][0]["material"]]
        check("obj Ka", close(material["ambient"], [0.1, 0.05, 0.05]), material)
        check("obj Kd and d", close(material["diffuse"], [0.8, 0.1, 0.1, 0.75]), material)
        check("obj Ks", close(material["specular"], [0.5, 0.25, 0.125]), material)
        check("obj Ns", material["shininess"] == 64, material)
        check("obj Ke", close(material["emission"], [0, 0, 0.25]), material)
        check("obj summary", "1 objects, 12 triangles, 1 materials" in r.stderr, r.stderr)

    # STL: its facet normals kept (hard edges: no vertex shared across facets).
    r, scene = imported(tmp, d / "tet.stl")
    check("stl imports", r.returncode == 0 and scene is not None, r.stderr)
    if scene:
        check("stl scene is valid", valid(d / "tet.stl.json")[0])
        mesh = scene["objects"][0]["mesh"]
        check("stl 4 triangles", triangles_of(mesh) == 4, mesh)
        check("stl normals given", len(mesh.get("normals", [])) == len(mesh["positions"]), mesh)
        normals = [tuple(mesh["normals"][i:i + 3]) for i in range(0, len(mesh["normals"]), 3)]
        check("stl facet normals", {(0, 0, -1), (0, -1, 0), (-1, 0, 0), (0.5, 0.5, 0.5)}
              == set(normals), normals)
        check("stl default material", "material" not in scene["objects"][0], scene)

    # PLY and OFF: polygons of several sizes in one mesh.
    for name, triangles in (("house.ply", 3), ("pyramid.off", 6)):
        r, scene = imported(tmp, d / name)
        check(f"{name} imports", r.returncode == 0 and scene is not None, r.stderr)
        if scene:
            check(f"{name} scene is valid", valid(d / f"{name}.json")[0])
            check(f"{name} triangles", sum(triangles_of(o["mesh"]) for o in scene["objects"])
                  == triangles, scene)

    # glTF: the node hierarchy as one matrix, metallic-roughness as Blinn-Phong.
    r, scene = imported(tmp, d / "quad.gltf")
    check("gltf imports", r.returncode == 0 and scene is not None, r.stderr)
    if scene:
        check("gltf scene is valid", valid(d / "quad.gltf.json")[0])
        placed = scene["objects"][0]
        check("gltf 2 triangles", triangles_of(placed["mesh"]) == 2, placed)
        # Column-major parent(translate 1,0,0) x child(scale 2).
        check("gltf node transforms composed",
              close(placed.get("transform", {}).get("matrix", []),
                    [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 1, 0, 0, 1]), placed)
        material = scene["materials"][placed["material"]]
        check("gltf base colour as diffuse", close(material["diffuse"], [0.2, 0.4, 0.6, 0.5]),
              material)
        check("gltf dielectric specular 0.04", close(material["specular"], [0.04] * 3), material)
        # roughness 0.5: alpha = 0.25, shininess = 2 / alpha^2 - 2 = 30
        check("gltf roughness as shininess", math.isclose(material["shininess"], 30), material)
        check("gltf emission", close(material["emission"], [0.1, 0, 0]), material)

    # GLB: the same scene from the binary container.
    r, glb_scene = imported(tmp, d / "quad.glb")
    check("glb imports", r.returncode == 0 and glb_scene is not None, r.stderr)
    check("glb is the gltf's scene", glb_scene == scene, f"{glb_scene}\n{scene}")

    # --scale-to-unit: centred, largest extent 1; --frame: camera and light that see it all.
    r, scene = imported(tmp, d / "cube.obj", "--scale-to-unit", "--frame")
    check("framed import", r.returncode == 0 and scene is not None, r.stderr)
    if scene:
        matrix = scene["objects"][0]["transform"]["matrix"]
        corners = [[matrix[c] * x + matrix[4 + c] * y + matrix[8 + c] * z + matrix[12 + c]
                    for c in range(3)] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
        check("scale-to-unit bounds", close([min(p[c] for p in corners) for c in range(3)],
                                            [-0.5] * 3)
              and close([max(p[c] for p in corners) for c in range(3)], [0.5] * 3), matrix)
        check("frame camera", close(scene["camera"]["at"], [0, 0, 0]), scene.get("camera"))
        check("frame light", len(scene.get("lights", [])) == 1, scene.get("lights"))
        scene["image"] = {"width": 96, "height": 96, "background": [0, 0, 0, 0]}
        (d / "framed.json").write_text(json.dumps(scene))
        rendered = run("render", str(d / "framed.json"), "-o", str(d / "framed.png"))
        check("framed scene renders", rendered.returncode == 0, rendered.stderr)
        if rendered.returncode == 0:
            width, height, rows = read_png((d / "framed.png").read_bytes())
            covered = [(x, y) for y in range(height) for x in range(width)
                       if rows[y][x][3] > 0]
            check("the model is in the middle", rows[height // 2][width // 2][3] > 0)
            check("the model fills the view", len(covered) > width * height // 5, len(covered))
            check("the model is whole (off the border)",
                  covered and min(x for x, _ in covered) > 0 and min(y for _, y in covered) > 0
                  and max(x for x, _ in covered) < width - 1
                  and max(y for _, y in covered) < height - 1)
            lit = [rows[y][x][:3] for x, y in covered]
            check("the light lights it", max(max(c) for c in lit) > 64, max(lit))

    # A limit of the scene: the parser's problem document, exit 1, no file.
    r, scene = imported(tmp, d / "cube.obj", "--max-triangles=11")
    check("too many triangles exits 1", r.returncode == 1 and scene is None, r.stderr)
    check("too many triangles says so", "too_large" in r.stderr and "max_triangles" in r.stderr,
          r.stderr)

    # Garbage in every format, truncated files, and headers that declare billions of vertices:
    # exit 1 with the file named and a reason, never a signal.
    random = bytes((i * 7919 + 13) * 104729 % 251 for i in range(4096))
    hostile = {f"garbage.{ext}": random for ext in ("obj", "stl", "ply", "off", "gltf", "glb")}
    hostile["truncated.gltf"] = quad_gltf().encode()[:200]
    hostile["truncated.glb"] = b"glTF" + struct.pack("<II", 2, 100000) + b"\0" * 12
    hostile["truncated.stl"] = b"\0" * 80 + struct.pack("<I", 100000000) + b"\0" * 100
    hostile["truncated.ply"] = HOUSE_PLY.encode()[:-12]
    hostile["billions.ply"] = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3000000000\n"
                               b"property float x\nproperty float y\nproperty float z\n"
                               b"end_header\n" + b"\0" * 64)
    hostile["points.obj"] = b"v 0 0 0\nv 1 0 0\np 1\nl 1 2\n"
    for name, body in hostile.items():
        (d / name).write_bytes(body)
        r, scene = imported(tmp, d / name)
        first = r.stderr.strip().splitlines()[:1]
        check(f"{name} exits 1", r.returncode == 1 and scene is None,
              f"status {r.returncode}: {r.stderr}")
        check(f"{name} names the file and a reason",
              bool(first) and first[0].startswith(f"halfway import: {d / name}: ")
              and len(first[0]) > len(f"halfway import: {d / name}: ") + 10, r.stderr)

    # The memory bound: a reader that believes a header asks for more than it allows.
    r, _ = imported(tmp, d / "billions.ply")
    check("memory bound", "ran out of memory (more than --max-memory-mb=4096)" in r.stderr,
          r.stderr)

    # The CPU bound: a 700 x 700 grid takes about 5 s of CPU here to read, join and write (the
    # 400 x 400 one 1.8 s); one second is not enough on a machine several times faster either.
    with open(d / "grid.obj", "w") as grid:
        n = 700
        grid.writelines(f"v {i} {j} 0\n" for i in range(n) for j in range(n))
        grid.writelines(f"f {a} {a + n} {a + n + 1} {a + 1}\n"
                        for a in (i * n + j + 1 for i in range(n - 1) for j in range(n - 1)))
    r, _ = imported(tmp, d / "grid.obj", "--max-cpu-seconds=1")
    check("cpu bound exits 1", r.returncode == 1, f"status {r.returncode}: {r.stderr}")
    check("cpu bound says so", "more than --max-cpu-seconds=1 of CPU time" in r.stderr, r.stderr)

    # Usage: a missing file and a bad option are exit 2, an unsupported format exit 1.
    r = run("import", str(d / "missing.obj"))
    check("missing file exits 2", r.returncode == 2 and "cannot read" in r.stderr, r.stderr)
    r = run("import", str(d / "cube.obj"), "--max-cpu-seconds=0")
    check("cpu seconds >= 1", r.returncode == 2, r.stderr)
    r = run("import", str(d / "cube.mtl"))
    check("unsupported format exits 1", r.returncode == 1 and "not one halfway imports"
          in r.stderr, r.stderr)

print(f"import: {passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
