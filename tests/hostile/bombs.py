#!/usr/bin/env python3
"""bombs.py - writes the decompression bombs and off-nominal inputs of
tests/cli/bombs.sh (issue 10, second round), from scratch.

Usage: bombs.py OUT [MAP.png MAP.exr]

  OUT/scene.gltf, scene.bin     a 2x2 textured ground quad under a spot
                                light 2 m up, looking down; a camera
  OUT/tex-png1.gltf             its texture: a 31 KB 1-bit greyscale PNG
                                declaring 16000x16000 (tex-png1.png)
  OUT/tex-jpeg.gltf             a 1 MB baseline JPEG declaring 16000x16000
                                (tex-jpeg.jpg: every 8x8 block is 2 bits)
  OUT/quat-*.gltf, matrix-*.gltf  the spot's node with off-unit, zero and
                                overflowing rotations / matrices
  OUT/tiny.gltf                 the same scene at 1e-6 scale (radiance far
                                beyond half float's 65504)
  OUT/plain.exr                 a 16384^2 EXR of zeros (2.4 MB), no metadata
With MAP.png (an ELM PNG map baked from scene.gltf) and MAP.exr:
  OUT/map-bomb.png              MAP.png's metadata, IHDR 16384x16384 RGBA8,
                                and 318 KB of a deflate stream of zeros
  OUT/map-full.png              the same with a complete stream (1 MB; only
                                with ELM_BOMBS_FULL set: 6 GB to read)
  OUT/map-*.png                 MAP.png with one metadata value changed
                                (emptyValue NaN, near 0, far <= near, a
                                non-finite matrix, a non-square single map)
"""
import json
import os
import struct
import sys
import zlib

OUT = sys.argv[1]
os.makedirs(OUT, exist_ok=True)


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)


def png(ihdr, idat, text=b""):
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + text + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def zeros_stream(row_bytes, rows, stop_at=None):
    """zlib stream of `rows` rows of (filter 0 + row_bytes zeros); cut at stop_at bytes"""
    z = zlib.compressobj(9)
    row = bytes(row_bytes + 1)
    out = []
    n = 0
    per = max(1, (1 << 22) // len(row))
    for r in range(0, rows, per):
        out.append(z.compress(row * min(per, rows - r)))
        n += len(out[-1])
        if stop_at and n >= stop_at:
            return b"".join(out)[:stop_at]
    out.append(z.flush())
    return b"".join(out)


# ------------------------------------------------------------------ scene
POS = (-1, 0, -1, -1, 0, 1, 1, 0, 1, 1, 0, -1)
NRM = (0, 1, 0) * 4
IDX = (0, 1, 2, 0, 2, 3)
UV = (0, 0, 0, 1, 1, 1, 1, 0)


def scene(image=None, scale=1.0, spot_node=None):
    pos = tuple(v * scale for v in POS)
    b = struct.pack("<12f", *pos) + struct.pack("<12f", *NRM) + struct.pack("<6H", *IDX) + b"\0" * 4 + \
        struct.pack("<8f", *UV)
    name = "scene%s.bin" % ("" if scale == 1.0 else "-tiny")
    write(name, b)
    spot = {"name": "spot", "translation": [0, 2 * scale, 0], "rotation": [-0.70710678, 0, 0, 0.70710678],
            "extensions": {"KHR_lights_punctual": {"light": 0}}}
    if spot_node:
        spot = dict(spot, **spot_node)
        for k in [k for k, v in spot.items() if v is None]:
            del spot[k]
    d = {
        "asset": {"version": "2.0", "generator": "elm tests/hostile/bombs.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "spot", "name": "Spot", "intensity": 20, "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [{"name": "ground", "mesh": 0}, spot,
                  {"name": "eye", "camera": 0, "translation": [0, 3 * scale, 3 * scale],
                   "rotation": [-0.38268343, 0, 0, 0.92387953]}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01 * scale}}],
        "meshes": [{"name": "ground", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-scale, 0, -scale], "max": [scale, 0, scale]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 12}],
        "buffers": [{"byteLength": 144, "uri": name}],
    }
    if image:
        d["bufferViews"].append({"buffer": 0, "byteOffset": 112, "byteLength": 32})
        d["accessors"].append({"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"})
        prim = d["meshes"][0]["primitives"][0]
        prim["attributes"]["TEXCOORD_0"] = 3
        prim["material"] = 0
        d["materials"] = [{"name": "ground", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        d["textures"] = [{"source": 0}]
        d["images"] = [{"uri": image}]
    return json.dumps(d, indent=1)


write("scene.gltf", scene())
write("tiny.gltf", scene(scale=1e-6))

# ---- item 1: textures that expand far beyond their bytes
W = 16000
write("tex-png1.png", png(struct.pack(">IIBBBBB", W, W, 1, 0, 0, 0, 0), zeros_stream(W // 8, W)))
write("tex-png1.gltf", scene("tex-png1.png"))


def jpeg_grey(w, h):
    """Baseline greyscale JPEG, one Huffman code of 1 bit each for DC
    category 0 and AC end-of-block: every 8x8 block is the bits 00."""
    def seg(m, d):
        return b"\xff" + bytes([m]) + struct.pack(">H", len(d) + 2) + d
    dqt = seg(0xDB, b"\x00" + bytes([1] * 64))
    sof = seg(0xC0, struct.pack(">BHHB", 8, h, w, 1) + b"\x01\x11\x00")
    counts = bytes([1] + [0] * 15)
    dht = seg(0xC4, b"\x00" + counts + b"\x00" + b"\x10" + counts + b"\x00")
    sos = seg(0xDA, b"\x01\x01\x00\x00\x3f\x00")
    blocks = ((w + 7) // 8) * ((h + 7) // 8)
    return b"\xff\xd8" + dqt + sof + dht + sos + bytes((2 * blocks + 7) // 8) + b"\xff\xd9"


write("tex-jpeg.jpg", jpeg_grey(W, W))
write("tex-jpeg.gltf", scene("tex-jpeg.jpg"))

# a small JPEG of the same construction: it must still decode (64x64 grey)
write("tex-jpeg-small.jpg", jpeg_grey(64, 64))
write("tex-jpeg-small.gltf", scene("tex-jpeg-small.jpg"))

# ---- item 3: rotations and matrices
write("quat-overflow.gltf", scene(spot_node={"rotation": [-0.707, 0, 0, 1e39]}))
write("quat-zero.gltf", scene(spot_node={"rotation": [0, 0, 0, 0]}))
write("quat-long.gltf", scene(spot_node={"rotation": [-1.4142136, 0, 0, 1.4142136]}))      # |q| = 2
write("quat-near-unit.gltf", scene(spot_node={"rotation": [-0.7071, 0, 0, 0.7071]}))       # |q| = 0.99998
write("quat-tiny.gltf", scene(spot_node={"rotation": [-1e-30, 0, 0, 1e-30]}))
write("matrix-overflow.gltf", scene(spot_node={"rotation": None, "translation": None,
                                               "matrix": [1e39, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 2, 0, 1]}))
write("scale-overflow.gltf", scene(spot_node={"scale": [1e39, 1, 1]}))
write("translation-overflow.gltf", scene(spot_node={"translation": [0, 1e39, 0]}))

# ---- item 2, EXR: a 16384^2 scanline EXR of zeros (ZIP, 1024 chunks of 16
# lines, 2.4 MB) without any ELM metadata: refused before decoding
def exr_attr(name, typ, data):
    return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data


def exr_zeros(w, h):
    chl = b"".join(c + b"\0" + struct.pack("<iBBBBii", 1, 0, 0, 0, 0, 1, 1) for c in (b"A", b"B", b"G", b"R")) + b"\0"
    box = struct.pack("<iiii", 0, 0, w - 1, h - 1)
    head = (b"\x76\x2f\x31\x01" + struct.pack("<I", 2) + exr_attr("channels", "chlist", chl) +
            exr_attr("compression", "compression", b"\x03") + exr_attr("dataWindow", "box2i", box) +
            exr_attr("displayWindow", "box2i", box) + exr_attr("lineOrder", "lineOrder", b"\0") +
            exr_attr("pixelAspectRatio", "float", struct.pack("<f", 1)) +
            exr_attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) +
            exr_attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0")
    chunks = (h + 15) // 16
    data = zlib.compress(bytes(16 * w * 4 * 2), 9)
    table = b""
    body = b""
    pos = len(head) + 8 * chunks
    for i in range(chunks):
        table += struct.pack("<Q", pos + len(body))
        body += struct.pack("<ii", 16 * i, len(data)) + data
    return head + table + body


write("plain.exr", exr_zeros(16384, 16384))

# ---- item 6: a GLB header, good and bad (stdin)
write("bad-version.glb", b"glTF" + struct.pack("<II", 1, 1 << 20) + bytes(64))
write("too-long.glb", b"glTF" + struct.pack("<II", 2, 0xFFFFFFF0) + bytes(64))

# ---- items 2 and 5: ELM maps, from a real baked map
if len(sys.argv) >= 4:
    src = open(sys.argv[2], "rb").read()
    text = []
    off = 8
    while off < len(src):
        n, = struct.unpack(">I", src[off:off + 4])
        t = src[off + 4:off + 8]
        if t == b"tEXt":
            k, v = src[off + 8:off + 8 + n].split(b"\0", 1)
            text.append((k, v))
        off += 12 + n

    def text_chunks(**change):
        out = b""
        for k, v in text:
            key = k.decode()
            if key in change:
                v = change[key].encode()
            out += chunk(b"tEXt", k + b"\0" + v)
        return out

    M = 16384
    rgba8 = struct.pack(">IIBBBBB", M, M, 8, 6, 0, 0, 0)
    write("map-bomb.png", png(rgba8, zeros_stream(4 * M, M, stop_at=318 * 1024), text_chunks()))
    if os.environ.get("ELM_BOMBS_FULL"):    # a complete stream: 1 MB, 6 GB to read (within the default budget)
        write("map-full.png", png(rgba8, zeros_stream(4 * M, M), text_chunks()))

    # metadata out of range, on the real 16x16 pixels
    ihdr = src[16:29]
    idat = b""
    off = 8
    while off < len(src):
        n, = struct.unpack(">I", src[off:off + 4])
        if src[off + 4:off + 8] == b"IDAT":
            idat += src[off + 8:off + 8 + n]
        off += 12 + n
    write("map-empty-nan.png", png(ihdr, idat, text_chunks(**{"elm:emptyValue": "nan"})))
    write("map-near-zero.png", png(ihdr, idat, text_chunks(**{"elm:near": "0"})))
    write("map-near-negative.png", png(ihdr, idat, text_chunks(**{"elm:near": "-1"})))
    write("map-far-le-near.png", png(ihdr, idat, text_chunks(**{"elm:far": "0.001"})))
    write("map-view-inf.png", png(ihdr, idat, text_chunks(**{"elm:view": " ".join(["inf"] + ["0"] * 15)})))
    write("map-proj-overflow.png", png(ihdr, idat, text_chunks(**{"elm:proj": " ".join(["1e400"] + ["0"] * 15)})))
    # a single map 16x8: the same rows, fewer of them
    w, h = struct.unpack(">II", ihdr[:8])
    raw = zlib.decompress(idat)
    row = len(raw) // h
    write("map-non-square.png", png(struct.pack(">II", w, h // 2) + ihdr[8:], zlib.compress(raw[:row * (h // 2)]),
                                     text_chunks()))
