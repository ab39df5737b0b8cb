#!/usr/bin/env python3
"""env-lost.py MASK.png [UNLIT.png R G B] - the share of the camera's pixels
whose environment reflection an ELM loses because its light does not see
them: MASK is elm-ref's (or elm-apply's) mask of the map's light (255 lit,
0 shadowed, 128 not reached); every pixel not 255 has no reflection in the
map. With UNLIT (elm-ref --base unlit --bits 16: the base colour) and a
colour R G B (0..1), the share among the pixels of that base colour too
(e.g. the sphere of samples/figure2.gltf, 0.95 0.95 0.95)."""
import struct
import sys
import zlib


def read_png(path):
    d = open(path, 'rb').read()
    assert d[:8] == b'\x89PNG\r\n\x1a\n', path
    off, idat, hdr = 8, b'', None
    while off < len(d):
        n, = struct.unpack('>I', d[off:off + 4])
        kind = d[off + 4:off + 8]
        body = d[off + 8:off + 8 + n]
        if kind == b'IHDR':
            hdr = struct.unpack('>IIBBBBB', body)
        elif kind == b'IDAT':
            idat += body
        off += 12 + n
    w, h, bits, ctype = hdr[0], hdr[1], hdr[2], hdr[3]
    ch = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    bpp = ch * bits // 8
    raw = zlib.decompress(idat)
    stride = w * bpp
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    px = []
    for line in rows:
        for x in range(w):
            s = line[x * bpp:(x + 1) * bpp]
            if bits == 16:
                px.append(tuple(v / 65535.0 for v in struct.unpack('>%dH' % ch, s)))
            else:
                px.append(tuple(v / 255.0 for v in s))
    return w, h, px


w, h, mask = read_png(sys.argv[1])
lost = sum(1 for m in mask if m[0] < 1.0)
print('pixels %d, reflection lost (light does not see them) %d = %.2f %%' % (len(mask), lost, 100.0 * lost / len(mask)))
if len(sys.argv) >= 6:
    _, _, unlit = read_png(sys.argv[2])
    want = [float(v) for v in sys.argv[3:6]]
    sel = [i for i, p in enumerate(unlit) if all(abs(p[k] - want[k]) < 2e-3 for k in range(3))]
    ls = sum(1 for i in sel if mask[i][0] < 1.0)
    print('of colour %s: pixels %d, reflection lost %d = %.2f %%' % (' '.join(sys.argv[3:6]), len(sel), ls,
                                                                     100.0 * ls / max(1, len(sel))))
