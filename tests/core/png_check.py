#!/usr/bin/env python3
"""Decodes the PNGs of core/image.hpp with an independent decoder and compares them with the
pixels they were written from, sample for sample.

usage: png_check.py PNG_DUMP DIR

Runs PNG_DUMP DIR (tests/core/png_dump.cpp), which writes NAME.png and NAME.raw (a line
"width height channels frames", then the samples). The decoder is Python's standard library
only: chunks walked and their CRCs checked with zlib.crc32, IDAT (and APNG's fdAT) inflated with
zlib, every PNG scanline filter undone (None, Sub, Up, Average, Paeth).
"""
import pathlib
import struct
import subprocess
import sys
import zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"


def chunks(data, name):
    """(type, body) of every chunk, CRCs checked; ends at IEND."""
    if data[:8] != SIGNATURE:
        raise ValueError(f"{name}: not a PNG signature: {data[:8]!r}")
    pos = 8
    while pos < len(data):
        if pos + 12 > len(data):
            raise ValueError(f"{name}: truncated chunk at byte {pos}")
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        if zlib.crc32(kind + body) != crc:
            raise ValueError(f"{name}: bad CRC in chunk {kind!r} at byte {pos}")
        yield kind.decode("ascii"), body
        pos += 12 + length
        if kind == b"IEND":
            if pos != len(data):
                raise ValueError(f"{name}: {len(data) - pos} bytes after IEND")
            return
    raise ValueError(f"{name}: no IEND chunk")


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def unfilter(raw, width, height, bpp, name):
    """The samples of `height` filtered scanlines of `width` pixels, `bpp` bytes each."""
    stride = width * bpp
    if len(raw) != height * (stride + 1):
        raise ValueError(f"{name}: {len(raw)} inflated bytes, expected {height * (stride + 1)}")
    out = bytearray()
    prev = bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1:start + 1 + stride])
        for i in range(stride):
            left = line[i - bpp] if i >= bpp else 0
            up = prev[i]
            up_left = prev[i - bpp] if i >= bpp else 0
            if kind == 0:
                pred = 0
            elif kind == 1:
                pred = left
            elif kind == 2:
                pred = up
            elif kind == 3:
                pred = (left + up) // 2
            elif kind == 4:
                pred = paeth(left, up, up_left)
            else:
                raise ValueError(f"{name}: unknown filter type {kind} on row {y}")
            line[i] = (line[i] + pred) & 0xFF
        out += line
        prev = line
    return bytes(out)


def decode(data, name):
    """(width, height, channels, [samples of each frame]) of a PNG or APNG."""
    header, frames, frame = None, [], None
    for kind, body in chunks(data, name):
        if kind == "IHDR":
            width, height, depth, colour, method, filt, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or colour not in (0, 2) or (method, filt, interlace) != (0, 0, 0):
                raise ValueError(f"{name}: unexpected IHDR {depth, colour, method, filt, interlace}")
            header = (width, height, 1 if colour == 0 else 3)
        elif kind == "fcTL":
            frame = bytearray()
            frames.append(frame)
        elif kind in ("IDAT", "fdAT"):
            if frame is None:  # a plain PNG: its IDAT chunks are the one image
                frame = bytearray()
                frames.append(frame)
            frame += body if kind == "IDAT" else body[4:]  # fdAT starts with a sequence number
    if header is None:
        raise ValueError(f"{name}: no IHDR")
    width, height, channels = header
    images = [unfilter(zlib.decompress(bytes(f)), width, height, channels, name) for f in frames]
    return width, height, channels, images


def main():
    dump, out = sys.argv[1], pathlib.Path(sys.argv[2])
    subprocess.run([dump, str(out)], check=True)
    raws = sorted(out.glob("*.raw"))
    if not raws:
        print(f"no .raw files in {out}")
        return 1
    failed = 0
    for raw_path in raws:
        name = raw_path.stem
        raw = raw_path.read_bytes()
        line_end = raw.index(b"\n")
        width, height, channels, count = map(int, raw[:line_end].split())
        expected = raw[line_end + 1:]
        size = width * height * channels
        got_w, got_h, got_c, images = decode(raw_path.with_suffix(".png").read_bytes(), name)
        problems = []
        if (got_w, got_h, got_c) != (width, height, channels):
            problems.append(f"size {got_w}x{got_h}x{got_c}, written {width}x{height}x{channels}")
        if len(images) != count:
            problems.append(f"{len(images)} frames, written {count}")
        for k, image in enumerate(images[:count]):
            want = expected[k * size:(k + 1) * size]
            if image != want:
                n = min(len(image), len(want))
                first = next((i for i in range(n) if image[i] != want[i]), n)
                problems.append(f"frame {k}: differs from sample {first} on "
                                f"({len(image)} decoded, {len(want)} written)")
        print(f"{name}: {width}x{height}x{channels}, {count} frame(s): "
              + ("; ".join(problems) if problems else "identical"))
        failed += bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
