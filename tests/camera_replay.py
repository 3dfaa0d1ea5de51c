# Replays recorded camera inputs through firmware/openmv/pipeline.py and prints, per frame,
# the bytes it sends (hex). Runs unchanged under CPython and under MicroPython (the
# WebAssembly port, via tools/mpy_wasm.mjs, which puts the modules on sys.path and the
# input at /input).
#
#   python tests/camera_replay.py INPUT.json firmware/openmv
#   node tools/mpy_wasm.mjs firmware/openmv tests/camera_replay.py INPUT.json
#
# INPUT.json: {"frames": [[camera_ms, rx_hex, [[x, y, w, h, pixels, cxf, cyf, code], ...]], ...]}
# The first line is "impl NAME" (sys.implementation.name), the last "cost_us N FRAMES": the
# time spent in feed + step (track + pack).
# Or INPUT.json: {"blobs": [[x, y, w, h, pixels, cxf, cyf, code], ...]}: each blob measured by
# the pipeline's Camera.measure (camgeom measure, or measure_clipped when truncated) for the first
# colour class, a line each: "none" or the result's numbers as the hex of their IEEE doubles
# (a comparison bit for bit).
import sys
import json
import binascii
import struct

try:
    import time
    ticks = time.ticks_us
    def elapsed(a, b):
        return time.ticks_diff(b, a)
except AttributeError:  # CPython
    import time
    def ticks():
        return int(time.perf_counter() * 1e6)
    def elapsed(a, b):
        return b - a

if len(sys.argv) > 2:
    path = sys.argv[1]
    sys.path.insert(0, sys.argv[2])
else:
    path = "/input"

import config
import pipeline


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


def measure_blobs(blobs):
    cls = config.CLASSES[0]
    for v in blobs:
        m = cam.measure(Blob(v), cls)
        print("none" if m is None else " ".join([binascii.hexlify(struct.pack("<d", x)).decode() for x in m]))


def replay_frames(frames):
    cost = 0
    n = 0
    for t_ms, rx, blobs in frames:
        bl = [Blob(b) for b in blobs]
        t0 = ticks()
        if rx:
            cam.feed(binascii.unhexlify(rx), t_ms)
        out = cam.step(bl, t_ms)
        cost += elapsed(t0, ticks())
        n += 1
        print(binascii.hexlify(out).decode())
    print("cost_us", cost, n)


print("impl", sys.implementation.name)
with open(path) as f:
    doc = json.load(f)
cam = pipeline.Camera(config)
if "blobs" in doc:
    measure_blobs(doc["blobs"])
else:
    replay_frames(doc["frames"])
