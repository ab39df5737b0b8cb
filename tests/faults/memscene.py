#!/usr/bin/env python3
"""Writes a scene of a given size for the memory-budget measurements and
tests (tests/cli/memory.sh, tests/faults/memfactor.sh):

  memscene.py OUT.gltf [--grid N] [--tex T] [--mips]

  --grid N  a 4 m ground grid of N x N quads: 2 N^2 triangles and (N+1)^2
            vertices with POSITION, NORMAL and TEXCOORD_0 (32 bytes a
            vertex, 4 bytes an index), in OUT.bin
  --tex T   its base colour a T x T RGB PNG (OUT.png, incompressible
            noise, so no decompression-ratio rule refuses it)
  --mips    the texture's sampler asks for mipmaps (the default: LINEAR)
  --point   the light is a point light "Bulb" (a cube map) instead

A spot light "Spot" 2 m above the grid points down at it, and a camera
"Cam" looks at it from above, so that elm-bake and elm-apply render every
triangle and sample every texel.
"""
import array
import json
import os
import struct
import sys
import zlib


def grid(n):
    pos = array.array("f")
    nrm = array.array("f")
    uv = array.array("f")
    for j in range(n + 1):
        z = -2 + 4 * j / n
        for i in range(n + 1):
            pos.extend((-2 + 4 * i / n, 0, z))
            nrm.extend((0, 1, 0))
            uv.extend((i / n, j / n))
    idx = array.array("I")
    w = n + 1
    for j in range(n):
        for i in range(n):
            a = j * w + i
            idx.extend((a, a + w, a + 1, a + 1, a + w, a + w + 1))
    return pos, nrm, uv, idx


def png(t):
    raw = bytearray()
    noise = os.urandom(t * 3)
    for y in range(t):
        raw.append(0)
        raw += noise[(y * 7) % 3:] + noise[:(y * 7) % 3]
    def chunk(k, d):
        c = struct.pack(">I", len(d)) + k + d
        return c + struct.pack(">I", zlib.crc32(k + d) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", t, t, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(bytes(raw), 1)) + chunk(b"IEND", b""))


def main():
    args = sys.argv[1:]
    out = args.pop(0)
    n, tex, mips, point = 1, 0, False, False
    while args:
        a = args.pop(0)
        if a == "--grid":
            n = int(args.pop(0))
        elif a == "--tex":
            tex = int(args.pop(0))
        elif a == "--mips":
            mips = True
        elif a == "--point":
            point = True
        else:
            sys.exit("memscene.py: unknown option " + a)
    base = os.path.splitext(out)[0]
    pos, nrm, uv, idx = grid(n)
    blobs = [pos.tobytes(), nrm.tobytes(), uv.tobytes(), idx.tobytes()]
    views, off = [], 0
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(b)})
        off += len(b)
    with open(base + ".bin", "wb") as f:
        for b in blobs:
            f.write(b)
    nv = (n + 1) ** 2
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": off, "uri": os.path.basename(base) + ".bin"}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3",
             "min": [-2, 0, -2], "max": [2, 0, 2]},
            {"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": nv, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ],
        "meshes": [{"name": "grid", "primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "nodes": [
            {"name": "grid", "mesh": 0},
            {"name": "Spot", "translation": [0, 2, 0], "rotation": [-0.7071068, 0, 0, 0.7071068],
             "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "Cam", "translation": [0, 3, 0.01], "rotation": [-0.7071068, 0, 0, 0.7071068],
             "camera": 0},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 1.2, "znear": 0.1, "zfar": 20}}],
        "scenes": [{"nodes": [0, 1, 2]}],
        "scene": 0,
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "Spot", "type": "spot", "intensity": 20, "spot": {"outerConeAngle": 1.0}}]}},
    }
    if point:
        doc["nodes"][1]["name"] = "Bulb"
        doc["extensions"]["KHR_lights_punctual"]["lights"][0] = {"name": "Bulb", "type": "point", "intensity": 20}
    if tex:
        with open(base + ".png", "wb") as f:
            f.write(png(tex))
        doc["images"] = [{"uri": os.path.basename(base) + ".png"}]
        doc["samplers"] = [{"magFilter": 9729, "minFilter": 9987 if mips else 9729}]
        doc["textures"] = [{"source": 0, "sampler": 0}]
        doc["materials"] = [{"name": "tex", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        doc["meshes"][0]["primitives"][0]["material"] = 0
    with open(out, "w") as f:
        json.dump(doc, f)


main()
