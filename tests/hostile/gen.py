#!/usr/bin/env python3
"""gen.py - writes the hostile and broken inputs of tests/cli/hostile.sh.

Usage: gen.py OUT

Every case of the bad-input checklist (../shared/notes/hardening.md) is
generated here from scratch (no third-party bytes), into:

  OUT/assets/        the asset folder: NAME.gltf / NAME.glb cases and the
                     files their URIs name (ok.bin, tex.png, ...)
  OUT/secret/        outside the asset folder: secret.bin, secret.png, the
                     canary the confinement cases try to reach
  OUT/cases.tsv      one line per simple case:
                       NAME <TAB> FILE <TAB> EXIT <TAB> TEXT [<TAB> TEXT ...]
                     elm-bake -o DIR FILE must exit with EXIT (cli/common.h)
                     and its stderr hold FILE's name and every TEXT
  OUT/marker         the canary's unique bytes (also inside secret.*)

hostile.sh runs the cases and adds the ones that need the file system
(FIFOs, symlinks, devices, the working directory, full disks, signals).

The base scene: a 2x2 ground quad at y = 0 (normals +Y, UVs) and a spot
light 2 m above it looking down; it bakes.
"""
import copy
import json
import os
import struct
import sys
import zlib

OUT = sys.argv[1]
A = os.path.join(OUT, "assets")
S = os.path.join(OUT, "secret")
os.makedirs(A, exist_ok=True)
os.makedirs(S, exist_ok=True)
MARKER = b"ELM-CANARY-" + os.urandom(8).hex().encode() + b"-DO-NOT-READ"


def write(path, data):
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# ---------------------------------------------------------------- buffers
def f32(*v):
    return struct.pack("<%df" % len(v), *v)


QUAD_POS = (-1, 0, -1, -1, 0, 1, 1, 0, 1, 1, 0, -1)
QUAD_NRM = (0, 1, 0) * 4
QUAD_IDX = (0, 1, 2, 0, 2, 3)
QUAD_UV = (0, 0, 0, 1, 1, 1, 1, 0)


def quad_bin(pos=QUAD_POS, nrm=QUAD_NRM, idx=QUAD_IDX):
    """positions 0..48, normals 48..96, u16 indices 96..108, pad, UVs 112..144"""
    b = f32(*pos) + f32(*nrm) + struct.pack("<6H", *idx) + b"\0\0\0\0" + f32(*QUAD_UV)
    assert len(b) == 144
    return b


OK_BIN = quad_bin()
write(os.path.join(A, "ok.bin"), OK_BIN)


def png(w, h, raw, depth=8, color=6, chunks=b""):
    def ch(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + ch(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, color, 0, 0, 0)) + chunks +
            ch(b"IDAT", raw if isinstance(raw, bytes) and raw[:1] == b"\x78" else zlib.compress(raw)) + ch(b"IEND", b""))


def png_chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)


TEX = png(2, 2, bytes([0, 255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 0, 255, 255, 200, 100, 50, 128]))
write(os.path.join(A, "tex.png"), TEX)

# --------------------------------------------------------------- documents
SPOT = {"type": "spot", "name": "Spot", "intensity": 20, "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}}
DOWN = [-0.70710678, 0, 0, 0.70710678]          # -Z turned to -Y


def base(uri="ok.bin", byte_length=144, textured=False):
    d = {
        "asset": {"version": "2.0", "generator": "elm tests/hostile/gen.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [copy.deepcopy(SPOT)]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "ground", "mesh": 0},
                  {"name": "spot", "translation": [0, 2, 0], "rotation": DOWN,
                   "extensions": {"KHR_lights_punctual": {"light": 0}}}],
        "meshes": [{"name": "ground", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 12}],
        "buffers": [{"byteLength": byte_length, "uri": uri}],
    }
    if textured:
        d["bufferViews"].append({"buffer": 0, "byteOffset": 112, "byteLength": 32})
        d["accessors"].append({"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"})
        d["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 3
        d["meshes"][0]["primitives"][0]["material"] = 0
        d["materials"] = [{"name": "ground", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
        d["textures"] = [{"source": 0}]
        d["images"] = [{"uri": "tex.png"}]
    return d


def textured(image_uri):
    d = base(textured=True)
    d["images"] = [{"uri": image_uri}]
    return d


def data_uri(b):
    import base64
    return "data:application/octet-stream;base64," + base64.b64encode(b).decode()


def glb(doc, binary):
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<I", len(js)) + b"JSON" + js + struct.pack("<I", len(binary)) + b"BIN\0" + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


cases = []


def case(name, content, rc, *texts, ext=".gltf"):
    fname = name + ext
    if isinstance(content, dict):
        content = json.dumps(content, indent=1)
    write(os.path.join(A, fname), content)
    cases.append((name, fname, rc) + texts)


def modified(fn, **kw):
    d = base(**kw)
    fn(d)
    return d


# ---- valid references: these bake
case("ok", base(), 0)
case("ok-textured", base(textured=True), 0)
# A JPEG texture carrying an ICC profile whose 'mluc' record points 1 GiB
# past the profile: OpenImageIO 2.4's parser reads out of bounds; elm drops
# the metadata segments before decoding (formats/image.c), so it bakes.
JPEG_ICC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fuzz", "regress", "image",
                        "jpeg-icc-mluc-record-out-of-bounds.jpg")
if os.path.exists(JPEG_ICC):
    write(os.path.join(A, "icc.jpg"), open(JPEG_ICC, "rb").read())
    case("jpeg-bad-icc-profile", textured("icc.jpg"), 0)

# ---- malformed JSON, versions, extensions
case("json-malformed", '{"asset":{"version":"2.0"},\n  "nodes": [}', 3, "line 2, column", "malformed JSON")
case("json-not-object", "[1, 2]", 3, "JSON object")
case("json-duplicate-key", '{"asset":{"version":"2.0"},"asset":{"version":"2.0"}}', 3, "malformed JSON")
case("json-deep", '{"asset":{"version":"2.0"},"extras":' + "[" * 100000 + "]" * 100000 + "}", 6, "nesting")
case("json-truncated", json.dumps(base())[:-40], 3, "malformed JSON")
case("json-bad-utf8", b'{"asset":{"version":"2.0","generator":"\xff\xfe"}}', 3, "line 1")
case("version-1", modified(lambda d: d["asset"].update(version="1.0")), 3, "asset: version 1.0")
case("version-number", modified(lambda d: d["asset"].update(version=2)), 3, "version must be a string")
case("min-version-3", modified(lambda d: d["asset"].update(version="3.0", minVersion="3.0")), 3, "version 3.0", "not supported")
case("meshopt-khr-required", modified(lambda d: (d["extensionsUsed"].append("KHR_meshopt_compression"),
                                                 d.setdefault("extensionsRequired", []).append("KHR_meshopt_compression"))),
     3, "KHR_meshopt_compression")
case("basisu-required", modified(lambda d: (d["extensionsUsed"].append("KHR_texture_basisu"),
                                            d.setdefault("extensionsRequired", []).append("KHR_texture_basisu"))),
     3, "KHR_texture_basisu")

# ---- missing files
case("missing-bin", base(uri="missing.bin"), 3, "buffers[0]", "missing.bin")
case("missing-image", textured("missing.png"), 3, "images[0]", "missing.png")
case("wrong-bin-size", base(byte_length=200), 3, "buffers[0]", "byteLength")

# ---- accessors, views, indices
case("accessor-out-of-range", modified(lambda d: d["accessors"][0].update(count=5)), 3, "accessors[0]")
case("accessor-offset-out-of-range", modified(lambda d: d["accessors"][0].update(byteOffset=40)), 3, "accessors[0]")
case("view-out-of-range", modified(lambda d: d["bufferViews"][2].update(byteOffset=140)), 3, "bufferViews[2]")
case("view-2-63", modified(lambda d: d["bufferViews"][2].update(byteOffset=2**63, byteLength=2**63)), 3, "bufferViews[2]")
case("index-out-of-range", modified(lambda d: d["buffers"][0].update(uri=data_uri(quad_bin(idx=(0, 1, 2, 0, 2, 7))))),
     3, "meshes[0].primitives[0]", "7")
case("index-restart-value", modified(lambda d: d["buffers"][0].update(uri=data_uri(quad_bin(idx=(0, 1, 2, 0, 2, 65535))))),
     3, "meshes[0].primitives[0]", "65535")
case("count-times-stride-overflow", modified(lambda d: (d["bufferViews"][0].update(byteStride=12),
                                                        d["accessors"][0].update(count=2**62))),
     3, "accessors[0]")
case("count-2-64-1", modified(lambda d: d["accessors"][0].update(count=2**64 - 1)), 3, "accessors[0]")
case("count-zero", modified(lambda d: d["accessors"][0].update(count=0)), 3, "accessors[0]")
case("count-negative", modified(lambda d: d["accessors"][0].update(count=-3)), 3, "accessors[0]", "count")
case("stride-too-small", modified(lambda d: d["bufferViews"][0].update(byteStride=4)), 3, "byteStride")
case("stride-unaligned", modified(lambda d: d["bufferViews"][0].update(byteStride=14)), 3, "byteStride")
case("stride-too-large", modified(lambda d: d["bufferViews"][0].update(byteStride=256)), 3, "byteStride")
case("stride-negative", modified(lambda d: d["bufferViews"][0].update(byteStride=-12)), 3, "byteStride")
case("component-type-bad", modified(lambda d: d["accessors"][0].update(componentType=5127)), 3, "accessors[0]", "5127")
case("attribute-count-mismatch", modified(lambda d: d["accessors"][1].update(count=3)), 3, "meshes[0].primitives[0]")
case("primitive-mode-99", modified(lambda d: d["meshes"][0]["primitives"][0].update(mode=99)), 3, "meshes[0].primitives[0]", "mode")
case("sparse-index-out-of-range",
     modified(lambda d: (d["buffers"][0].update(uri=data_uri(OK_BIN + struct.pack("<H", 99) + b"\0\0" + f32(0, 1, 0)),
                                                byteLength=160),
                         d["bufferViews"].extend([{"buffer": 0, "byteOffset": 144, "byteLength": 2},
                                                  {"buffer": 0, "byteOffset": 148, "byteLength": 12}]),
                         d["accessors"][0].update(sparse={"count": 1, "indices": {"bufferView": 3, "componentType": 5123},
                                                          "values": {"bufferView": 4}}))),
     3, "accessors[0]", "sparse")
case("sparse-values-out-of-range",
     modified(lambda d: (d["bufferViews"].extend([{"buffer": 0, "byteOffset": 96, "byteLength": 2},
                                                  {"buffer": 0, "byteOffset": 140, "byteLength": 4}]),
                         d["accessors"][0].update(sparse={"count": 1, "indices": {"bufferView": 3, "componentType": 5123},
                                                          "values": {"bufferView": 4}}))),
     3, "accessors[0]", "sparse")
case("reference-dangling", modified(lambda d: d["nodes"][0].update(mesh=7)), 3, "nodes[0]", "mesh")

# ---- gigantic declared sizes (a small file must fail fast, with little memory)
case("buffer-1e15-bytes", base(byte_length=10**15), 6, "buffers[0]")
case("bufferless-2-33-vertices", modified(lambda d: (d["accessors"][0].pop("bufferView"), d["accessors"][0].update(count=2**33),
                                                     d["meshes"][0]["primitives"][0]["attributes"].pop("NORMAL"),
                                                     d["meshes"][0]["primitives"][0].pop("indices"))),
     6, "meshes:", "limit")
case("instances-2-40", modified(lambda d: (d["nodes"][0].update(extensions={"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 3}}}),
                                           d["extensionsUsed"].append("EXT_mesh_gpu_instancing"),
                                           d["accessors"].append({"componentType": 5126, "count": 2**40, "type": "VEC3"}))),
     6, "limit")
# within the vertex and index limits, but all zeros: 60 million vertices
# (2.9 GB and 16 s), 40 million instances (7 GB and 70 s) before the rule
# on implied zeros (formats/gltf_scene.c); max_instances and the memory
# budget stop the same instances when they come with data
case("bufferless-60m-vertices", modified(lambda d: (d["accessors"][0].pop("bufferView"), d["accessors"][0].update(count=60000000),
                                                    d["accessors"][0].pop("min"), d["accessors"][0].pop("max"),
                                                    d["meshes"][0]["primitives"][0]["attributes"].pop("NORMAL"),
                                                    d["meshes"][0]["primitives"][0].pop("indices"))),
     6, "accessors without a bufferView", "zeros")
case("instances-40m-bufferless", modified(lambda d: (d["nodes"][0].update(extensions={"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 3}}}),
                                                     d["extensionsUsed"].append("EXT_mesh_gpu_instancing"),
                                                     d["accessors"].append({"componentType": 5126, "count": 40000000, "type": "VEC3"}))),
     6, "accessors without a bufferView", "zeros")
# a 20 KB node name on 100,000 bufferless instances: 2 GB of name copies
# before instance names were cut to 255 bytes; now it loads in ~100 MB
case("instances-long-name", modified(lambda d: (d["nodes"][0].update(name="N" * 20000, extensions={"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 3}}}),
                                                d["extensionsUsed"].append("EXT_mesh_gpu_instancing"),
                                                d["accessors"].append({"componentType": 5126, "count": 100000, "type": "VEC3"}))), 0)
case("glb-length-4g", b"glTF" + struct.pack("<II", 2, 0xFFFFFFFF) + struct.pack("<I", 20) + b"JSON" + b'{"asset":{"version":"2.0"}}'[:20],
     3, "GLB", ext=".glb")
case("glb-chunk-past-end", b"glTF" + struct.pack("<II", 2, 40) + struct.pack("<I", 0x7FFFFFF0) + b"JSON" + b"{" * 20,
     3, "GLB", ext=".glb")
case("glb-bin-zero-length", glb(modified(lambda d: (d["buffers"][0].pop("uri"), d["buffers"][0].update(byteLength=0))), b""),
     3, "BIN chunk length 0", ext=".glb")
case("glb-ok", glb(modified(lambda d: d["buffers"][0].pop("uri")), OK_BIN), 0, ext=".glb")

# ---- textures that are not images, and decompression bombs
write(os.path.join(A, "gif.png"), b"GIF89a\x01\x00\x01\x00\x00\x00\x00;")
write(os.path.join(A, "text.png"), b"this is not an image at all\n")
write(os.path.join(A, "truncated.png"), TEX[:40])
case("texture-gif", textured("gif.png"), 3, "images[0]", "not a PNG or JPEG", "GIF")
case("texture-text", textured("text.png"), 3, "images[0]", "not a PNG or JPEG")
case("texture-truncated", textured("truncated.png"), 3, "images[0]", "corrupt PNG")
# 65535 x 65535 RGBA: 16 GiB decoded, from a 100-byte file
write(os.path.join(A, "bomb-65535.png"), png(65535, 65535, zlib.compress(b"\0" * 1000)))
case("texture-65535-squared", textured("bomb-65535.png"), 6, "images[0]", "65535x65535", "limit")
# 15000 x 15000: within the side limit and the texture budget (2.1 GB once
# loaded, of 2 GiB; 16384^2 is over it since issue 10's second round),
# but a 1 KB image stream cannot hold 1 GiB of pixels (deflate's ratio is
# at most 1032:1): refused before anything is allocated
write(os.path.join(A, "bomb-15000-short.png"), png(15000, 15000, zlib.compress(b"\0" * 100000)))
case("texture-15000-short-stream", textured("bomb-15000-short.png"), 3, "images[0]", "corrupt PNG")
# A progressive JPEG (elm's own 16x4 test image) whose frame header says
# 15000x15000: libjpeg would allocate the whole coefficient buffer (about
# 1.3 GB) before noticing that 1 KB cannot hold it; and one over the limit
PROG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fuzz", "corpus", "image", "progressive.jpg")
if os.path.exists(PROG):
    j = bytearray(open(PROG, "rb").read())
    k = j.find(b"\xff\xc2")
    struct.pack_into(">HH", j, k + 5, 15000, 15000)
    write(os.path.join(A, "prog-15000.jpg"), bytes(j))
    struct.pack_into(">HH", j, k + 5, 8627, 64737)
    write(os.path.join(A, "prog-64737.jpg"), bytes(j))
    case("texture-jpeg-15000-short-stream", textured("prog-15000.jpg"), 3, "images[0]", "corrupt JPEG", "15000x15000")
    case("texture-jpeg-64737-wide", textured("prog-64737.jpg"), 6, "images[0]", "64737x8627", "limit")
case("image-from-view-past-buffer", modified(lambda d: (d["bufferViews"].append({"buffer": 0, "byteOffset": 100, "byteLength": 44}),
                                                        d["images"].__setitem__(0, {"bufferView": 4, "mimeType": "image/png"})),
                                             textured=True), 3, "images[0]")
case("image-data-uri-bad-base64", modified(lambda d: d["images"].__setitem__(0, {"uri": "data:image/png;base64,@@@@"}), textured=True),
     3, "images[0]", "base64")

# ---- URIs
case("uri-dotdot", base(uri="../secret/secret.bin", byte_length=len(OK_BIN) + len(MARKER)), 3, "buffers[0]", "..")
case("uri-pct-dotdot", base(uri="%2e%2e/secret/secret.bin", byte_length=len(OK_BIN) + len(MARKER)), 3, "buffers[0]", "..")
case("uri-absolute", base(uri=os.path.abspath(os.path.join(S, "secret.bin")), byte_length=len(OK_BIN) + len(MARKER)),
     3, "buffers[0]", "absolute")
case("uri-pct-absolute", base(uri="%2f" + os.path.abspath(os.path.join(S, "secret.bin"))[1:], byte_length=len(OK_BIN) + len(MARKER)),
     3, "buffers[0]", "absolute")
case("uri-file-scheme", base(uri="file://" + os.path.abspath(os.path.join(S, "secret.bin")), byte_length=len(OK_BIN) + len(MARKER)),
     3, "buffers[0]", "scheme")
case("uri-http", base(uri="http://example.invalid/ok.bin"), 3, "buffers[0]", "scheme")
case("uri-shell", base(uri="$(touch pwned).bin"), 3, "buffers[0]", "$(touch pwned).bin")
case("uri-backtick", base(uri="`touch pwned`.bin"), 3, "buffers[0]")
case("uri-pct-00", base(uri="ok.bin%00.png"), 3, "buffers[0]", "%00")
case("uri-raw-nul", base(uri="ok.bin\u0000x"), 3, "buffers[0]", "NUL")
case("uri-bad-escape", base(uri="ok%zz.bin"), 3, "buffers[0]", "percent-escape")
case("uri-empty", base(uri=""), 3, "buffers[0]")
case("uri-dot", base(uri="."), 3, "buffers[0]", "directory")
case("uri-dir", base(uri="sub"), 3, "buffers[0]", "directory")
case("uri-dir-slash", base(uri="sub/"), 3, "buffers[0]", "directory")
case("uri-fifo", base(uri="fifo.bin"), 3, "buffers[0]", "FIFO")
case("uri-dev-zero", base(uri="/dev/zero"), 3, "buffers[0]", "absolute")
case("uri-symlink-dev-zero", base(uri="zero.bin"), 3, "buffers[0]")
case("uri-symlink-escape", base(uri="link.bin", byte_length=len(OK_BIN) + len(MARKER)), 3, "buffers[0]", "outside the asset folder")
case("uri-symlink-dir-escape", base(uri="linkdir/secret.bin", byte_length=len(OK_BIN) + len(MARKER)), 3, "buffers[0]",
     "outside the asset folder")
case("uri-cwd-only", base(uri="secret.bin", byte_length=len(OK_BIN) + len(MARKER)), 3, "buffers[0]", "secret.bin")
case("image-uri-dotdot", textured("../secret/secret.png"), 3, "images[0]", "..")
case("image-uri-symlink-escape", textured("link.png"), 3, "images[0]", "outside the asset folder")
case("image-uri-cwd-only", textured("secret.png"), 3, "images[0]", "secret.png")

# ---- non-finite numbers
NAN = float("nan")
INF = float("inf")
case("nan-position", base(uri=data_uri(quad_bin(pos=(NAN,) + QUAD_POS[1:]))), 3, "POSITION", "finite")
case("inf-position", base(uri=data_uri(quad_bin(pos=QUAD_POS[:4] + (INF,) + QUAD_POS[5:]))), 3, "POSITION", "finite")
case("nan-normal", base(uri=data_uri(quad_bin(nrm=(0, NAN, 0) + QUAD_NRM[3:]))), 3, "NORMAL", "finite")
# JSON has no NaN or Inf: 1e999 is how a file spells one (it overflows)
case("inf-matrix", json.dumps(modified(lambda d: d["nodes"][0].update(matrix=[12345.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])))
     .replace("12345.5", "1e999"), 3, "line 1, column", "1e999 is out of range")
case("inf-translation", json.dumps(modified(lambda d: d["nodes"][1].update(translation=[0, 12345.5, 0])))
     .replace("12345.5", "-1e400"), 3, "line 1, column", "-1e400 is out of range")
case("overflowing-world-matrix", modified(lambda d: (d["nodes"].append({"scale": [1e200, 1e200, 1e200], "children": [0]}),
                                                     d["scenes"][0].update(nodes=[2, 1]))),
     3, "nodes[2]", "32-bit float")
case("nan-light-intensity-string", modified(lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0].update(intensity="NaN")),
     3, "intensity")
case("quaternion-zero", modified(lambda d: d["nodes"][1].update(rotation=[0, 0, 0, 0])), 3, "nodes[1]", "rotation")

# ---- valid but odd: these bake
case("zero-area-triangles", base(uri=data_uri(quad_bin(pos=(0, 0, 0) * 4))), 0)
case("zero-length-normals", base(uri=data_uri(quad_bin(nrm=(0, 0, 0) * 4))), 0)

# ---- graph
case("node-cycle", modified(lambda d: (d["nodes"][0].update(children=[2]), d["nodes"].append({"children": [0]}))),
     3, "nodes")
case("node-self-child", modified(lambda d: d["nodes"][0].update(children=[0])), 3, "nodes[0]")
case("node-two-parents", modified(lambda d: (d["nodes"].append({"children": [0]}), d["nodes"].append({"children": [0]}),
                                             d["scenes"][0].update(nodes=[2, 3, 1]))), 3, "nodes")
case("scene-root-twice", modified(lambda d: d["scenes"][0].update(nodes=[0, 0, 1])), 3, "scenes[0]")

# ---- lights in the glTF
def set_spot(**kw):
    return modified(lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0]["spot"].update(**kw))


case("light-outer-cone-too-wide", set_spot(outerConeAngle=2.0), 3, "outerConeAngle")
case("light-outer-cone-zero", set_spot(outerConeAngle=0.0, innerConeAngle=0.0), 3, "outerConeAngle")
case("light-inner-above-outer", set_spot(innerConeAngle=0.7, outerConeAngle=0.6), 3, "innerConeAngle")
case("light-negative-intensity", modified(lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0].update(intensity=-1)),
     3, "intensity")
case("light-unknown-type", modified(lambda d: d["extensions"]["KHR_lights_punctual"]["lights"][0].update(type="area")), 3, "type")
case("light-dangling", modified(lambda d: d["nodes"][1]["extensions"]["KHR_lights_punctual"].update(light=5)), 3, "nodes[1]", "light")

# ---- light inside a closed box (valid): a 1 m cube around a point light
def box_scene(double_sided):
    # 8 corners, 12 outward-facing triangles (CCW seen from outside)
    c = [(x, y, z) for x in (-0.5, 0.5) for y in (0.5, 1.5) for z in (-0.5, 0.5)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    pos = [v for p in c for v in p]
    idx = []
    for a, b_, c_, d_ in faces:
        idx += [a, b_, c_, a, c_, d_]
    box = f32(*pos) + struct.pack("<36H", *idx)
    binary = OK_BIN + box
    d = base(uri=data_uri(binary), byte_length=len(binary))
    d["bufferViews"] += [{"buffer": 0, "byteOffset": 144, "byteLength": 96},
                         {"buffer": 0, "byteOffset": 240, "byteLength": 72}]
    d["accessors"] += [{"bufferView": 3, "componentType": 5126, "count": 8, "type": "VEC3",
                        "min": [-0.5, 0.5, -0.5], "max": [0.5, 1.5, 0.5]},
                       {"bufferView": 4, "componentType": 5123, "count": 36, "type": "SCALAR"}]
    d["meshes"].append({"name": "box", "primitives": [{"attributes": {"POSITION": 3}, "indices": 4, "material": 0}]})
    d["materials"] = [{"name": "box", "doubleSided": double_sided}]
    d["extensions"]["KHR_lights_punctual"]["lights"] = [{"type": "point", "name": "Inside", "intensity": 10}]
    d["nodes"] = [{"name": "ground", "mesh": 0}, {"name": "box", "mesh": 1},
                  {"name": "inside", "translation": [0, 1, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}}]
    d["scenes"] = [{"nodes": [0, 1, 2]}]
    return d


write(os.path.join(A, "light-in-box.gltf"), json.dumps(box_scene(True), indent=1))
write(os.path.join(A, "light-in-box-single-sided.gltf"), json.dumps(box_scene(False), indent=1))

# ---- light definition files (elm-bake --lights FILE base scene)
LIGHTS = []


def lights_case(name, content, rc, *texts):
    fname = name + ".json"
    write(os.path.join(A, fname), content if isinstance(content, str) else json.dumps(content, indent=1))
    LIGHTS.append((name, fname, rc) + texts)


lights_case("lights-malformed", '{"lights": [\n  {"name": "Key",, }\n]}', 3, ":2:")
lights_case("lights-zero-direction", {"lights": [{"name": "Sun", "type": "directional", "direction": [0, 0, 0]}]}, 3, "direction")
lights_case("lights-nan-direction", '{"lights": [{"name": "Sun", "type": "directional", "direction": [0, NaN, 0]}]}', 3, ":1:")
lights_case("lights-outer-cone-zero", {"lights": [{"name": "Spot", "spot": {"outerConeAngle": 0}}]}, 3, "outerConeAngle")
lights_case("lights-outer-cone-180", {"lights": [{"name": "Spot", "spot": {"outerConeAngle": 3.1416}}]}, 3, "outerConeAngle")
lights_case("lights-near-zero", {"lights": [{"name": "Spot", "bake": {"near": 0}}]}, 3, "near")
lights_case("lights-near-negative", {"lights": [{"name": "Spot", "bake": {"near": -1}}]}, 3, "near")
lights_case("lights-near-above-far", {"lights": [{"name": "Spot", "bake": {"near": 5, "far": 1}}]}, 3, "near")
lights_case("lights-up-parallel", {"lights": [{"name": "Key", "type": "spot", "position": [0, 2, 0],
                                               "direction": [0, -1, 0], "up": [0, 1, 0]}]}, 3, "up")
lights_case("lights-resolution-huge", {"lights": [{"name": "Spot", "bake": {"resolution": 16385}}]}, 3, "resolution")
lights_case("lights-unknown-key", {"lights": [{"name": "Spot", "colour": [1, 0, 0]}]}, 3, "colour")
lights_case("lights-new-without-type", {"lights": [{"name": "Extra", "position": [0, 1, 0]}]}, 3, "type")
lights_case("lights-deep", '{"lights":' + "[" * 10000 + "]" * 10000 + "}", 6, "nesting")

# ---- the canary, outside the asset folder
SECRET_BIN = OK_BIN + MARKER          # a valid buffer: if read, the bake would succeed
write(os.path.join(S, "secret.bin"), SECRET_BIN)
write(os.path.join(S, "secret.png"), png(2, 2, bytes(18), chunks=png_chunk(b"tEXt", b"Comment\0" + MARKER)))
write(os.path.join(OUT, "marker"), MARKER)

with open(os.path.join(OUT, "cases.tsv"), "w") as f:
    for c in cases:
        f.write("\t".join(str(x) for x in c) + "\n")
with open(os.path.join(OUT, "lights.tsv"), "w") as f:
    for c in LIGHTS:
        f.write("\t".join(str(x) for x in c) + "\n")
print("gen.py: %d scene cases, %d light-file cases in %s" % (len(cases), len(LIGHTS), OUT))
