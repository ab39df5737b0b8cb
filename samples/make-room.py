#!/usr/bin/env python3
"""Writes elm's bundled sample scene: room.gltf + room.bin + checker.png.

A 6 x 3 x 6 m room open towards the camera (+Z), with a checkered floor, a
box, a sphere and a thin pillar; a spot light, a point light and a camera.
Everything here is generated: run `python3 make-room.py` in samples/ to
regenerate the files (they are committed, so elm needs no Python)."""
import json
import math
import struct
import zlib

def png_rgba8(path, w, h, pixel):
    raw = bytearray()
    for y in range(h):
        raw.append(0)
        for x in range(w):
            raw.extend(pixel(x, y))
    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(data)

def checker(x, y):
    a = ((x // 32) + (y // 32)) % 2
    return (200, 190, 170, 255) if a else (90, 80, 70, 255)

class Builder:
    def __init__(self):
        self.bin = bytearray()
        self.views, self.accessors, self.meshes, self.nodes = [], [], [], []

    def _view(self, data, target):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data), "target": target})
        self.bin.extend(data)
        return len(self.views) - 1

    def _acc(self, values, ncomp, ctype, typ, target, minmax=False):
        fmt = "<" + ("f" if ctype == 5126 else "I") * len(values)
        view = self._view(struct.pack(fmt, *values), target)
        a = {"bufferView": view, "componentType": ctype, "count": len(values) // ncomp, "type": typ}
        if minmax:
            a["min"] = [min(values[i::ncomp]) for i in range(ncomp)]
            a["max"] = [max(values[i::ncomp]) for i in range(ncomp)]
        self.accessors.append(a)
        return len(self.accessors) - 1

    def mesh(self, name, pos, nrm, uv, idx, material):
        attrs = {"POSITION": self._acc(pos, 3, 5126, "VEC3", 34962, True),
                 "NORMAL": self._acc(nrm, 3, 5126, "VEC3", 34962)}
        if uv:
            attrs["TEXCOORD_0"] = self._acc(uv, 2, 5126, "VEC2", 34962)
        prim = {"attributes": attrs, "indices": self._acc(idx, 1, 5125, "SCALAR", 34963), "material": material}
        self.meshes.append({"name": name, "primitives": [prim]})
        return len(self.meshes) - 1

def quad(c, u, v, n, uv_scale=None):
    """Quad centred at c spanning +-u, +-v, facing n (CCW seen from n)."""
    p = [[c[i] - u[i] - v[i] for i in range(3)], [c[i] + u[i] - v[i] for i in range(3)],
         [c[i] + u[i] + v[i] for i in range(3)], [c[i] - u[i] + v[i] for i in range(3)]]
    cross = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    idx = [0, 1, 2, 0, 2, 3] if sum(cross[i] * n[i] for i in range(3)) > 0 else [0, 2, 1, 0, 3, 2]
    uv = [0, 1, 1, 1, 1, 0, 0, 0] if uv_scale else None
    if uv:
        uv = [t * uv_scale for t in uv]
    return sum(p, []), n * 4, uv, idx

def box(hx, hy, hz):
    pos, nrm, idx = [], [], []
    for axis in range(3):
        for s in (-1, 1):
            n = [0, 0, 0]; n[axis] = s
            c = [0, 0, 0]; c[axis] = s * (hx, hy, hz)[axis]
            a, b = [(1, 2), (0, 2), (0, 1)][axis]
            u = [0, 0, 0]; u[a] = (hx, hy, hz)[a]
            v = [0, 0, 0]; v[b] = (hx, hy, hz)[b]
            p, nn, _, i = quad(c, u, v, n)
            base = len(pos) // 3
            pos += p; nrm += nn; idx += [base + k for k in i]
    return pos, nrm, idx

def sphere(r, seg=128, rings=64):
    pos, nrm, idx = [], [], []
    for j in range(rings + 1):
        th = math.pi * j / rings
        for i in range(seg + 1):
            ph = 2 * math.pi * i / seg
            n = [math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph)]
            nrm += n; pos += [r * k for k in n]
    for j in range(rings):
        for i in range(seg):
            a = j * (seg + 1) + i; b = a + seg + 1
            idx += [a, b, a + 1, a + 1, b, b + 1]
    return pos, nrm, idx

def main():
    png_rgba8("checker.png", 256, 256, checker)
    g = Builder()
    W, H, D = 3.0, 3.0, 3.0
    floor = g.mesh("floor", *quad([0, 0, 1.5], [W, 0, 0], [0, 0, D + 1.5], [0, 1, 0], 3.75), 0)
    back = g.mesh("back wall", *quad([0, H / 2, -D], [W, 0, 0], [0, H / 2, 0], [0, 0, 1]), 1)
    left = g.mesh("left wall", *quad([-W, H / 2, 0], [0, 0, D], [0, H / 2, 0], [1, 0, 0]), 2)
    right = g.mesh("right wall", *quad([W, H / 2, 0], [0, 0, D], [0, H / 2, 0], [-1, 0, 0]), 3)
    ceil = g.mesh("ceiling", *quad([0, H, 0], [W, 0, 0], [0, 0, D], [0, -1, 0]), 1)
    bp, bn, bi = box(0.5, 0.5, 0.5)
    boxm = g.mesh("box", bp, bn, None, bi, 4)
    sp, sn, si = sphere(0.6)
    sph = g.mesh("sphere", sp, sn, None, si, 5)
    pp, pn, pi_ = box(0.08, 1.0, 0.08)
    pillar = g.mesh("pillar", pp, pn, None, pi_, 4)
    s45 = math.sin(math.pi / 8); c45 = math.cos(math.pi / 8)
    nodes = [
        {"name": "Floor", "mesh": floor}, {"name": "Back", "mesh": back},
        {"name": "Left", "mesh": left}, {"name": "Right", "mesh": right},
        {"name": "Ceiling", "mesh": ceil},
        {"name": "Box", "mesh": boxm, "translation": [-1.2, 0.5, -0.8], "rotation": [0, s45, 0, c45]},
        {"name": "Sphere", "mesh": sph, "translation": [1.1, 0.6, 0.2]},
        {"name": "Pillar", "mesh": pillar, "translation": [0.0, 1.0, -1.8]},
    ]
    # Spot: above and in front, aimed at the middle of the floor.
    eye, target = [0.5, 2.8, 1.5], [0.0, 0.0, -0.5]
    d = [target[i] - eye[i] for i in range(3)]
    n = math.sqrt(sum(x * x for x in d)); d = [x / n for x in d]
    # rotation taking -Z to d (shortest arc)
    a = [0, 0, -1]
    ax = [a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2], a[0] * d[1] - a[1] * d[0]]
    cosang = sum(a[i] * d[i] for i in range(3))
    q = [ax[0], ax[1], ax[2], 1 + cosang]
    qn = math.sqrt(sum(x * x for x in q)); q = [x / qn for x in q]
    nodes.append({"name": "Spot", "translation": eye, "rotation": q,
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    nodes.append({"name": "Bulb", "translation": [-1.6, 2.4, 0.8],
                  "extensions": {"KHR_lights_punctual": {"light": 1}}})
    # Camera at the open side, looking slightly down into the room.
    t = math.radians(-14) / 2
    nodes.append({"name": "Main", "camera": 0, "translation": [0.0, 1.7, 5.2],
                  "rotation": [math.sin(t), 0, 0, math.cos(t)]})
    gltf = {
        "asset": {"version": "2.0", "generator": "elm samples/make-room.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "Spot", "type": "spot", "color": [1.0, 0.92, 0.8], "intensity": 60.0,
             "spot": {"innerConeAngle": 0.45, "outerConeAngle": 0.7}},
            {"name": "Bulb", "type": "point", "color": [0.7, 0.8, 1.0], "intensity": 8.0, "range": 12.0},
        ]}},
        "scene": 0,
        "scenes": [{"name": "Room", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": [{"name": "Main", "type": "perspective",
                     "perspective": {"yfov": 0.7, "aspectRatio": 1.5, "znear": 0.1, "zfar": 50.0}}],
        "meshes": g.meshes,
        "materials": [
            {"name": "checker floor", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}},
            {"name": "white plaster", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.78, 1], "metallicFactor": 0}},
            {"name": "red plaster", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.15, 0.12, 1], "metallicFactor": 0}},
            {"name": "green plaster", "pbrMetallicRoughness": {"baseColorFactor": [0.15, 0.55, 0.2, 1], "metallicFactor": 0}},
            {"name": "blue paint", "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.3, 0.75, 1], "metallicFactor": 0}},
            {"name": "ivory", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.85, 0.7, 1], "metallicFactor": 0}},
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
        "images": [{"uri": "checker.png"}],
        "buffers": [{"uri": "room.bin", "byteLength": len(g.bin)}],
        "bufferViews": g.views,
        "accessors": g.accessors,
    }
    open("room.bin", "wb").write(g.bin)
    with open("room.gltf", "w") as f:
        json.dump(gltf, f, indent=1)
        f.write("\n")

if __name__ == "__main__":
    main()
