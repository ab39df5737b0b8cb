#!/usr/bin/env python3
"""Generates the scenes of tests/cli/faults.sh into DIR (no binary fixtures
in the tree):

  lights72.gltf  a 4 m ground quad lit by 72 spot lights (L00..L71)
  evil.gltf      the quad with a texture whose file name holds ': # $' and a
                 space, lit by a light whose name holds terminal escapes
                 (ESC ] title BEL, CSI as U+009B, a raw ESC [2J, U+202E);
                 its mesh and node names hold escapes too
  nopos.gltf     a mesh of two primitives, the second without POSITION
  evil-name      the light's name as raw bytes (for the JSON check)
"""
import base64
import json
import os
import struct
import sys
import zlib

EVIL = "Lamp\x1b]0;pwned\x07\u009b2J\x1b[2J\u202eevil\r\nfake: error"


def quad_buffer():
    pos = [(-2, 0, -2), (2, 0, -2), (2, 0, 2), (-2, 0, 2)]
    nrm = [(0, 1, 0)] * 4
    uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
    idx = [0, 2, 1, 0, 3, 2]
    b = b"".join(struct.pack("<3f", *p) for p in pos)
    b += b"".join(struct.pack("<3f", *n) for n in nrm)
    b += b"".join(struct.pack("<2f", *t) for t in uv)
    b += struct.pack("<6H", *idx) + b"\0\0"
    return b


def base_doc(buf):
    uri = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    return {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(buf), "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-2, 0, -2], "max": [2, 0, 2]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "meshes": [{"name": "ground", "primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "nodes": [{"name": "ground", "mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": []}},
    }


def add_spot(doc, name, x, z):
    lights = doc["extensions"]["KHR_lights_punctual"]["lights"]
    lights.append({"name": name, "type": "spot", "intensity": 10, "spot": {"outerConeAngle": 0.6}})
    # pointing down: rotate -90 degrees about X
    doc["nodes"].append({"name": name, "translation": [x, 2, z],
                         "rotation": [-0.7071068, 0, 0, 0.7071068],
                         "extensions": {"KHR_lights_punctual": {"light": len(lights) - 1}}})
    doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)


def png(w, h):
    rows = []
    for y in range(h):
        row = bytearray([0])
        for x in range(w):
            v = 255 if (x + y) % 2 else 40
            row += bytes((v, v, v, 255))
        rows.append(bytes(row))
    raw = b"".join(rows)

    def chunk(t, d):
        c = struct.pack(">I", len(d)) + t + d
        return c + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    buf = quad_buffer()

    d = base_doc(buf)
    for i in range(72):
        add_spot(d, "L%02d" % i, -1.5 + (i % 9) * 0.375, -1.5 + (i // 9) * 0.375)
    with open(os.path.join(out, "lights72.gltf"), "w") as f:
        json.dump(d, f)

    d = base_doc(buf)
    tex = "tex: #$ x.png"
    with open(os.path.join(out, tex), "wb") as f:
        f.write(png(4, 4))
    d["images"] = [{"uri": "tex%3A%20%23%24%20x.png"}]
    d["textures"] = [{"source": 0}]
    d["materials"] = [{"name": "mat\x1b[5m", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    d["meshes"][0]["primitives"][0]["material"] = 0
    d["meshes"][0]["name"] = "mesh\x1b[31m"
    d["nodes"][0]["name"] = "node\x1b[32m"
    add_spot(d, EVIL, 0, 0)
    with open(os.path.join(out, "evil.gltf"), "w") as f:
        json.dump(d, f)
    with open(os.path.join(out, "evil-name"), "w") as f:
        f.write(json.dumps(EVIL))

    d = base_doc(buf)
    d["meshes"][0]["name"] = "twoparts"
    d["meshes"][0]["primitives"].append({"attributes": {"NORMAL": 1}, "indices": 3})
    add_spot(d, "Spot", 0, 0)
    with open(os.path.join(out, "nopos.gltf"), "w") as f:
        json.dump(d, f)


main()
