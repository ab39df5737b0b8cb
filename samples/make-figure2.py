#!/usr/bin/env python3
"""Writes the scene of the paper's Figure 2 (environment mapping):
figure2.gltf + figure2.bin, the six wall textures fig2-wall-{px,nx,py,ny,pz,nz}.png
(8-bit sRGB, the walls' base colour) and the same six as the cube map
fig2-env-{...}.png (16-bit linear: the walls' albedo, which the light-lit
room shows at about that radiance times the light).

A 4 m cube room, its six faces textured so that from the centre each wall
is exactly its face of the cube map (the glTF UVs are GL's (s, t) of the
face: elm(5)'s cube convention), a mirror-like metal sphere of radius
0.8 m in the middle, one spot light behind the camera and a camera inside
the room. Run `python3 make-figure2.py` in samples/ to regenerate (the
files are committed)."""
import json
import math
import struct
import zlib

FACES = ["px", "nx", "py", "ny", "pz", "nz"]
# base colours (sRGB 0..255): light and dark squares per wall
COLOURS = {"px": ((200, 70, 60), (120, 30, 30)), "nx": ((70, 170, 80), (30, 90, 40)),
           "py": ((235, 235, 225), (180, 180, 170)), "ny": ((150, 150, 160), (60, 60, 75)),
           "pz": ((220, 190, 70), (130, 100, 30)), "nz": ((70, 110, 210), (30, 50, 120))}
TEX = 128


def chunk(tag, data):
    c = struct.pack(">I", len(data)) + tag + data
    return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def png(path, w, h, rows, bits):
    ctype = 2
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, ctype, 0, 0, 0))
    data += chunk(b"IDAT", zlib.compress(bytes(rows), 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(data)


def texel(face, x, y):
    light, dark = COLOURS[face]
    sq = ((x * 8 // TEX) + (y * 8 // TEX)) % 2
    c = light if sq else dark
    # an arrow-like mark in the upper left quarter shows the orientation
    if TEX // 8 <= x < TEX * 3 // 8 and TEX // 8 <= y < TEX // 8 + 6:
        c = (20, 20, 20)
    if TEX // 8 <= x < TEX // 8 + 6 and TEX // 8 <= y < TEX * 3 // 8:
        c = (20, 20, 20)
    return c


def to_linear(v):
    v /= 255.0
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4


def write_textures():
    for f in FACES:
        r8, r16 = bytearray(), bytearray()
        for y in range(TEX):
            r8.append(0)
            r16.append(0)
            for x in range(TEX):
                c = texel(f, x, y)
                r8.extend(c)
                for v in c:
                    r16.extend(struct.pack(">H", int(round(to_linear(v) * 65535))))
        png("fig2-wall-%s.png" % f, TEX, TEX, r8, 8)
        png("fig2-env-%s.png" % f, TEX, TEX, r16, 16)


def face_dir(f, sc, tc):
    # GL's cube-map table, inverted: the direction of (sc, tc) on face f
    return {0: (1, -tc, -sc), 1: (-1, -tc, sc), 2: (sc, 1, tc), 3: (sc, -1, -tc),
            4: (sc, -tc, 1), 5: (-sc, -tc, -1)}[f]


class Builder:
    def __init__(self):
        self.bin = bytearray()
        self.views, self.accessors = [], []

    def _view(self, data, target):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.views.append({"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data), "target": target})
        self.bin.extend(data)
        return len(self.views) - 1

    def floats(self, vals, n, typ):
        data = struct.pack("<%df" % len(vals), *vals)
        acc = {"bufferView": self._view(data, 34962), "componentType": 5126, "count": len(vals) // n, "type": typ}
        if n == 3:
            acc["min"] = [min(vals[i::3]) for i in range(3)]
            acc["max"] = [max(vals[i::3]) for i in range(3)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def indices(self, idx):
        data = struct.pack("<%dI" % len(idx), *idx)
        self.accessors.append({"bufferView": self._view(data, 34963), "componentType": 5125, "count": len(idx),
                               "type": "SCALAR"})
        return len(self.accessors) - 1


def main():
    write_textures()
    b = Builder()
    H = 2.0
    N = 8       # each wall: N x N quads (finer tessellation for the light's per-vertex nothing: just even)
    prims = []
    for f in range(6):
        pos, nrm, uv, idx = [], [], [], []
        for j in range(N + 1):
            for i in range(N + 1):
                sc, tc = 2.0 * i / N - 1.0, 2.0 * j / N - 1.0
                d = face_dir(f, sc, tc)
                pos += [H * d[0], H * d[1], H * d[2]]
                n = face_dir(f, 0.0, 0.0)
                nrm += [-n[0], -n[1], -n[2]]        # inwards
                uv += [i / N, j / N]
        for j in range(N):
            for i in range(N):
                a, c = j * (N + 1) + i, (j + 1) * (N + 1) + i
                idx += [a, a + 1, c, a + 1, c + 1, c]      # front faces inwards, as the normals
        prims.append({"attributes": {"POSITION": b.floats(pos, 3, "VEC3"), "NORMAL": b.floats(nrm, 3, "VEC3"),
                                     "TEXCOORD_0": b.floats(uv, 2, "VEC2")},
                      "indices": b.indices(idx), "material": f})
    # the sphere
    R, SEG, RING = 0.8, 96, 48
    pos, nrm, idx = [], [], []
    for j in range(RING + 1):
        th = math.pi * j / RING
        for i in range(SEG + 1):
            ph = 2 * math.pi * i / SEG
            n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
            pos += [R * n[0], R * n[1], R * n[2]]
            nrm += list(n)
    for j in range(RING):
        for i in range(SEG):
            a, c = j * (SEG + 1) + i, (j + 1) * (SEG + 1) + i
            idx += [a, c, a + 1, a + 1, c, c + 1]
    sphere = {"attributes": {"POSITION": b.floats(pos, 3, "VEC3"), "NORMAL": b.floats(nrm, 3, "VEC3")},
              "indices": b.indices(idx), "material": 6}
    materials = [{"name": "wall-" + FACES[f], "doubleSided": True,
                  "pbrMetallicRoughness": {"baseColorTexture": {"index": f}, "metallicFactor": 0.0,
                                           "roughnessFactor": 1.0}} for f in range(6)]
    materials.append({"name": "mirror-ball", "pbrMetallicRoughness": {"baseColorFactor": [0.95, 0.95, 0.95, 1.0],
                                                                     "metallicFactor": 1.0, "roughnessFactor": 0.15}})

    def look_at(eye, target):
        # a node rotation (quaternion) whose -Z looks from eye to target, +Y up
        fx, fy, fz = (target[k] - eye[k] for k in range(3))
        ln = math.sqrt(fx * fx + fy * fy + fz * fz)
        f = (fx / ln, fy / ln, fz / ln)
        z = (-f[0], -f[1], -f[2])
        up = (0.0, 1.0, 0.0)
        x = (up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2], up[0] * z[1] - up[1] * z[0])
        lx = math.sqrt(sum(v * v for v in x))
        x = tuple(v / lx for v in x)
        y = (z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0])
        m00, m11, m22 = x[0], y[1], z[2]
        tr = m00 + m11 + m22
        if tr > 0:
            s = math.sqrt(tr + 1.0) * 2
            q = ((y[2] - z[1]) / s, (z[0] - x[2]) / s, (x[1] - y[0]) / s, 0.25 * s)
        elif m00 > m11 and m00 > m22:
            s = math.sqrt(1.0 + m00 - m11 - m22) * 2
            q = (0.25 * s, (y[0] + x[1]) / s, (z[0] + x[2]) / s, (y[2] - z[1]) / s)
        elif m11 > m22:
            s = math.sqrt(1.0 + m11 - m00 - m22) * 2
            q = ((y[0] + x[1]) / s, 0.25 * s, (z[1] + y[2]) / s, (z[0] - x[2]) / s)
        else:
            s = math.sqrt(1.0 + m22 - m00 - m11) * 2
            q = ((z[0] + x[2]) / s, (z[1] + y[2]) / s, 0.25 * s, (x[1] - y[0]) / s)
        return list(q)

    cam_eye, light_eye = (0.9, 0.5, 1.9), (0.1, 1.0, 1.95)
    gltf = {
        "asset": {"version": "2.0", "generator": "elm samples/make-figure2.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "Spot", "type": "spot", "color": [1.0, 0.97, 0.9], "intensity": 30.0,
             "spot": {"innerConeAngle": 0.75, "outerConeAngle": 1.0}}]}},
        "scene": 0, "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [{"name": "Room", "mesh": 0}, {"name": "Ball", "mesh": 1},
                  {"name": "Spot", "translation": list(light_eye), "rotation": look_at(light_eye, (0, 0, 0)),
                   "extensions": {"KHR_lights_punctual": {"light": 0}}},
                  {"name": "Main", "camera": 0, "translation": list(cam_eye),
                   "rotation": look_at(cam_eye, (-0.15, 0.0, 0.0))}],
        "cameras": [{"name": "Main", "type": "perspective",
                     "perspective": {"yfov": 1.1, "aspectRatio": 16 / 9, "znear": 0.05, "zfar": 20.0}}],
        "meshes": [{"name": "room", "primitives": prims}, {"name": "ball", "primitives": [sphere]}],
        "materials": materials,
        "textures": [{"source": f, "sampler": 0} for f in range(6)],
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}],
        "images": [{"uri": "fig2-wall-%s.png" % FACES[f]} for f in range(6)],
        "buffers": [{"uri": "figure2.bin", "byteLength": len(b.bin)}],
        "bufferViews": b.views, "accessors": b.accessors,
    }
    open("figure2.bin", "wb").write(bytes(b.bin))
    with open("figure2.gltf", "w") as fh:
        json.dump(gltf, fh, indent=1)
        fh.write("\n")


main()
