#!/usr/bin/env python3
"""mkpng16.py OUT W H PATTERN [R G B] - writes a 16-bit RGB PNG for the
environment tests: PATTERN 'flat' (every pixel R G B, 0..65535), 'grad'
(R = x, G = y ramps, B = 0.5), 'face' (R G B with a dark 2-texel border
and a cross in the middle: a cube face that shows its orientation)."""
import struct
import sys
import zlib


def chunk(kind, data):
    c = struct.pack('>I', len(data)) + kind + data
    return c + struct.pack('>I', zlib.crc32(kind + data) & 0xffffffff)


def main():
    out, w, h, pat = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    rgb = [int(v) for v in sys.argv[5:8]] if len(sys.argv) >= 8 else [65535, 65535, 65535]
    raw = bytearray()
    for y in range(h):
        raw.append(0)
        for x in range(w):
            if pat == 'flat':
                px = rgb
            elif pat == 'grad':
                px = [x * 65535 // max(1, w - 1), y * 65535 // max(1, h - 1), 32768]
            else:
                edge = x < 2 or y < 2 or x >= w - 2 or y >= h - 2
                cross = abs(x - w // 2) < max(1, w // 32) or (abs(y - h // 2) < max(1, h // 32) and x < w // 2)
                px = [v // 8 for v in rgb] if edge or cross else rgb
            raw += struct.pack('>HHH', *px)
    png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 16, 2, 0, 0, 0))
    png += chunk(b'IDAT', zlib.compress(bytes(raw), 9)) + chunk(b'IEND', b'')
    with open(out, 'wb') as f:
        f.write(png)


main()
