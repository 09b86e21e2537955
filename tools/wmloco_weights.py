#!/usr/bin/python3
"""Reads wmloco weight files (include/wmloco/nn/serialize.hpp) into numpy arrays.

A checkpoint's tensors.bin, a plain weights file and export_onnx's <out>.steps.bin all use the
format: little-endian, magic "WMLOCONN", u32 version (1 or 2), u32 scalar size (4 or 8),
u64 counter, u64 tensor count N, N x {u32 name length, name, i64 rows, i64 cols, u32 CRC-32C of
the data (version 2)}, u32 CRC-32C of the header (version 2), then each tensor's rows x cols
scalars column-major. Every checksum is verified, as the C++ loader does.

    import wmloco_weights
    tensors, counter = wmloco_weights.read("run/checkpoint/tensors.bin")
    tensors["model/actor.expert0.l0.w"]        # numpy array [rows, cols]

    tools/wmloco_weights.py FILE               # lists name, shape and range of every tensor
"""
import struct
import sys

import numpy as np

MAGIC = b"WMLOCONN"


def _crc32c_table():
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ (0x82F63B78 if c & 1 else 0)
        table.append(c)
    return table


_TABLE = _crc32c_table()


def crc32c(data):
    """CRC-32C (Castagnoli) of bytes, as include/wmloco/core/checksum.hpp computes it."""
    c = 0xFFFFFFFF
    table = _TABLE
    for b in data:
        c = (c >> 8) ^ table[(c ^ b) & 0xFF]
    return c ^ 0xFFFFFFFF


def read(path):
    """The tensors of a weights file as {name: float array [rows, cols]} (in file order) and its
    counter. Raises ValueError naming the file and what is wrong."""
    with open(path, "rb") as f:
        data = f.read()

    def fail(what):
        raise ValueError(f"weights file '{path}': {what}")

    pos = 0

    def take(fmt, what):
        nonlocal pos
        n = struct.calcsize(fmt)
        if pos + n > len(data):
            fail(f"truncated (reading {what} at byte {pos} of {len(data)})")
        values = struct.unpack_from(fmt, data, pos)
        pos += n
        return values[0]

    if data[:8] != MAGIC:
        fail("not a wmloco weights file (bad magic)")
    pos = 8
    version = take("<I", "version")
    if version not in (1, 2):
        fail(f"format version {version}, expected 2")
    scalar = take("<I", "scalar size")
    counter = take("<Q", "counter")
    count = take("<Q", "tensor count")
    if count > (len(data) - pos) // 20:  # an entry takes >= 20 bytes
        fail(f"announces {count} tensors, more than its {len(data)} bytes can hold")
    header = []
    for i in range(count):
        length = take("<I", "name length")
        if pos + length > len(data):
            fail(f"truncated or corrupt (in the name of tensor {i})")
        name = data[pos:pos + length].decode("utf-8")
        pos += length
        rows, cols = take("<q", "rows"), take("<q", "cols")
        crc = take("<I", "tensor checksum") if version >= 2 else None
        header.append((name, rows, cols, crc))
    if version >= 2:
        computed = crc32c(data[:pos])
        stored = take("<I", "header checksum")
        if stored != computed:
            fail(f"the header does not match its checksum (stored {stored:08x}, computed "
                 f"{computed:08x}): the file is corrupt")
    dtype = {4: "<f4", 8: "<f8"}.get(scalar)
    if dtype is None:
        fail(f"scalar size {scalar} bytes, expected 4 or 8")
    need = pos + sum(rows * cols * scalar for _, rows, cols, _ in header)
    if len(data) != need:
        fail(f"{len(data)} bytes, the header announces {need}")
    tensors = {}
    for name, rows, cols, crc in header:
        chunk = data[pos:pos + rows * cols * scalar]
        pos += len(chunk)
        if crc is not None and crc32c(chunk) != crc:
            fail(f"tensor '{name}' does not match its checksum (stored {crc:08x}, computed "
                 f"{crc32c(chunk):08x}): the file is corrupt")
        tensors[name] = np.frombuffer(chunk, dtype=dtype).reshape(cols, rows).T  # column-major
    return tensors, counter


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print("usage: wmloco_weights.py FILE   (lists the tensors of a wmloco weights file)")
        return 0 if len(argv) == 2 else 2
    try:
        tensors, counter = read(argv[1])
    except (OSError, ValueError) as e:
        print(f"wmloco_weights: {e}", file=sys.stderr)
        return 1
    print(f"{argv[1]}: {len(tensors)} tensors, counter {counter}, checksums verified")
    for name, t in tensors.items():
        print(f"  {name:48s} {t.shape[0]:6d} x {t.shape[1]:<6d} "
              f"[{t.min():+.4g}, {t.max():+.4g}]")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
