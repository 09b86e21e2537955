#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/seed_*) from the file
formats' documentation: a few valid inputs per target, small enough to mutate quickly. The
binary formats are written here independently of the C++ writers, checksums included.
Run from the repository root: tests/fuzz/make_seeds.py [TERRAIN_EXPORT_BINARY]"""
import os
import struct
import subprocess
import sys

ROOT = os.path.dirname(os.path.abspath(__file__))


def crc32c(data, crc=0):
    crc ^= 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 & -(crc & 1))
    return crc ^ 0xFFFFFFFF


def put(target, name, data):
    d = os.path.join(ROOT, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed_" + name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def weights(tensors, version=2, counter=0):
    out = b"WMLOCONN" + struct.pack("<IIQQ", version, 4, counter, len(tensors))
    datas = [struct.pack("<%df" % len(v), *v) for _, _, _, v in tensors]
    for (name, rows, cols, _), data in zip(tensors, datas):
        out += struct.pack("<I", len(name)) + name.encode() + struct.pack("<qq", rows, cols)
        if version >= 2:
            out += struct.pack("<I", crc32c(data))
    if version >= 2:
        out += struct.pack("<I", crc32c(out))
    return out + b"".join(datas)


def state(fields, version=2):
    out = b"WMLOCOST" + struct.pack("<IQ", version, len(fields))
    for name, elem, rows, cols, data in fields:
        rec = struct.pack("<I", len(name)) + name.encode() + struct.pack("<Iqq", elem, rows, cols) + data
        out += rec + (struct.pack("<I", crc32c(rec)) if version >= 2 else b"")
    return out + (struct.pack("<I", crc32c(out)) if version >= 2 else b"")


def sealed(text):
    body = text + "# crc32c:00000000\n"
    return body.replace("crc32c:00000000", "crc32c:%08x" % crc32c(body.encode()))


assert crc32c(b"123456789") == 0xE3069283

put("json", "object", '{"a": [1, 2.5e-3, true, null], "b": {"c": "x\\u00e9\\n"}}')
put("json", "nested", "[[[[]]], {}, -0.0, 1e308, \"\"]")

for name in ("flat", "stairs"):
    with open(os.path.join(ROOT, "..", "..", "examples", "configs", name + ".cfg")) as f:
        put("settings", name, f.read())
put("settings", "sealed", sealed("train.iterations = 5\nenv.blind = true\nactor.expert_hidden = 64,32\n"
                                 "terrain = gap\nrewards.alive = 0.5\nmodel = a b\n"))

tensors = [("l0.w", 2, 3, [0.5, -1, 2, 0, 1e-3, 3]), ("l0.b", 2, 1, [0.25, -0.25])]
put("weights", "v2", weights(tensors, counter=7))
put("weights", "v1", weights(tensors, version=1))

fields = [("count", 4, 1, 1, struct.pack("<i", 3)),
          ("values", 8, 2, 1, struct.pack("<2d", 0.5, -2)),
          ("matrix", 4, 2, 3, struct.pack("<6f", *range(6))),
          ("rng", 40, 1, 1, struct.pack("<QQI4II", 1, 2, 4, 0, 0, 0, 0, 0))]
put("state", "v2", state(fields))
put("state", "v1", state(fields, version=1))

put("motion", "walk", "# wmloco-motion v1\n# fps: 50\nroot_x,root_y,root_z,root_qw,root_qx,root_qy,root_qz,"
    "left_knee_joint,right_knee_joint\n0,0,0.78,1,0,0,0,0.3,0.1\n0.01,0,0.78,1,0,0,0,0.25,0.15\n"
    "0.02,0,0.79,0.999,0,0,0.04,0.2,0.2\n")

put("mjcf", "two_bodies", """<mujoco model="m">
  <compiler angle="radian"/>
  <default><joint damping="0.1"/></default>
  <worldbody>
    <body name="pelvis" pos="0 0 1">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="2" diaginertia="0.1 0.1 0.1"/>
      <geom type="box" size="0.1 0.1 0.1"/>
      <body name="thigh" pos="0 0 -0.2">
        <joint name="hip" type="hinge" axis="0 1 0" range="-1 1"/>
        <inertial pos="0 0 -0.1" mass="1" diaginertia="0.01 0.01 0.01"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="hip" ctrlrange="-10 10"/></actuator>
</mujoco>
""")

if len(sys.argv) > 1:  # a held-out Easy tile of each obstacle class, as terrain_export writes it
    for cls in ("stairs", "gap", "stones"):
        put("terrain", cls, subprocess.run([sys.argv[1], "--class", cls, "--format", "json"],
                                           check=True, capture_output=True, text=True).stdout)
