"""Small model files in every format `halfway import` reads, written by the tests that need
them (tests/integration/cli/check_import.py, tests/integration/check_mesh_import.py): an OBJ cube with its
MTL, an STL tetrahedron, a PLY house of a quad and a triangle, an OFF pyramid, and a glTF quad
under a translated parent and a scaled child (embedded buffer, and the same as GLB).
Standard library only."""
import base64
import json
import struct


CUBE_OBJ = """mtllib cube.mtl
v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
usemtl red
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 2 3 7 6
f 3 4 8 7
f 4 1 5 8
"""
CUBE_MTL = """newmtl red
Ka 0.1 0.05 0.05
Kd 0.8 0.1 0.1
Ks 0.5 0.25 0.125
Ns 64
Ke 0 0 0.25
d 0.75
"""
TETRAHEDRON_STL = """solid tet
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
facet normal -1 0 0
 outer loop
  vertex 0 0 0
  vertex 0 0 1
  vertex 0 1 0
 endloop
endfacet
facet normal 0.5 0.5 0.5
 outer loop
  vertex 1 0 0
  vertex 0 1 0
  vertex 0 0 1
 endloop
endfacet
endsolid tet
"""
HOUSE_PLY = """ply
format ascii 1.0
element vertex 5
property float x
property float y
property float z
element face 2
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
0.5 1.5 0
4 0 1 2 3
3 3 2 4
"""
PYRAMID_OFF = """OFF
5 5 0
0 0 0
1 0 0
1 0 1
0 0 1
0.5 1 0.5
4 0 1 2 3
3 0 4 1
3 1 4 2
3 2 4 3
3 3 4 0
"""


def quad_gltf():
    """A unit quad under a parent node translated by (1, 0, 0) and a child scaled by 2, with a
    dielectric base colour of roughness 0.5 and an emissive factor."""
    data = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0) + struct.pack(
        "<6H", 0, 1, 2, 2, 1, 3)
    return json.dumps({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "parent", "translation": [1, 0, 0], "children": [1]},
                  {"name": "child", "scale": [2, 2, 2], "mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1,
                                    "material": 0}]}],
        "materials": [{"name": "blue",
                       "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 0.5],
                                                "metallicFactor": 0, "roughnessFactor": 0.5},
                       "emissiveFactor": [0.1, 0, 0]}],
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}]})


def quad_glb():
    """The same quad as a binary glTF: the JSON chunk, then the buffer as the BIN chunk."""
    document = json.loads(quad_gltf())
    data = base64.b64decode(document["buffers"][0].pop("uri").split(",", 1)[1])
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    data += b"\0" * (-len(data) % 4)
    chunks = (struct.pack("<I4s", len(text), b"JSON") + text
              + struct.pack("<I4s", len(data), b"BIN\0") + data)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks
