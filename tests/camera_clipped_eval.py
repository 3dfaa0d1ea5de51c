# Evaluates camgeom.Pinhole.measure_clipped and measure on recorded blobs and prints every
# result's numbers as the hex of their IEEE doubles (so the comparison is bit for bit). Runs unchanged under CPython and under
# MicroPython (the WebAssembly port, via tools/mpy_wasm.mjs, which puts the modules on
# sys.path and the input at /input).
#
#   python tests/camera_clipped_eval.py INPUT.json firmware/openmv
#   node tools/mpy_wasm.mjs firmware/openmv tests/camera_clipped_eval.py INPUT.json
#
# INPUT.json: {"blobs": [[x, y, w, h, pixels, cxf, cyf, code], ...]}; the sphere's class.
import sys
import json
import struct
import binascii

if len(sys.argv) > 2:
    path = sys.argv[1]
    sys.path.insert(0, sys.argv[2])
else:
    path = "/input"

import config
import camgeom


class Blob:
    def __init__(self, v):
        self.v = v

    def x(self):
        return self.v[0]

    def y(self):
        return self.v[1]

    def w(self):
        return self.v[2]

    def h(self):
        return self.v[3]

    def pixels(self):
        return self.v[4]

    def cxf(self):
        return self.v[5]

    def cyf(self):
        return self.v[6]

    def code(self):
        return self.v[7]


print("impl", sys.implementation.name)
with open(path) as f:
    doc = json.load(f)
g = camgeom.Pinhole(config.WIDTH, config.HEIGHT, config.HFOV_DEG)
cls = config.CLASSES[0]
for v in doc["blobs"]:
    b = Blob(v)
    if g.truncated(b, config.BORDER_PX):
        m = g.measure_clipped(b, cls, config.CLIP_EDGE_SIGMA_PX, config.CLIP_MIN_W_PX,
                              config.CLIP_MIN_H_PX, config.BORDER_PX)
    else:
        m = g.measure(b, cls, config.BEARING_SIGMA_PX, config.AREA_SIGMA_K, config.BORDER_PX)
    print("none" if m is None else " ".join([binascii.hexlify(struct.pack("<d", x)).decode() for x in m]))
