#!/usr/bin/env python3
"""A smooth random warp of a phantom and its truth: jaws shaped unlike the phantoms the network
was trained on, with known landmarks (the same warp moves the surface and its landmarks).

    python3 bench/warp_scan.py SCAN.stl TRUTH.json SEED OUT.stl OUT.json

The warp acts in the jaw's canonical frame (the truth's pose): anisotropic scale (0.8-1.25
across and front to back, 0.75-1.3 in height), a bend of the arch (the front moves up or down
and back or forth with the square of the distance from the midline), and a smooth undulation of
1 mm at 15-25 mm wavelength. Binary STL in and out; the truth keeps its cleft and its pose.
"""
import json
import math
import random
import struct
import sys


def matmul(m, v):
    return [sum(m[r][c] * v[c] for c in range(3)) for r in range(3)]


def main():
    scan, truth_path, seed, out_scan, out_truth = sys.argv[1:6]
    rng = random.Random(int(seed))
    truth = json.load(open(truth_path))
    pose = truth["pose"]
    rotation = [row[:3] for row in pose[:3]]
    translation = [row[3] for row in pose[:3]]
    inverse = [[rotation[c][r] for c in range(3)] for r in range(3)]
    scale = [rng.uniform(0.8, 1.25), rng.uniform(0.8, 1.25), rng.uniform(0.75, 1.3)]
    bend_z, bend_y = rng.uniform(-0.012, 0.012), rng.uniform(-0.012, 0.012)
    waves = [(rng.uniform(2 * math.pi / 25, 2 * math.pi / 15), rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi), axis)
             for axis in range(3)]

    def warp(p):
        q = matmul(inverse, [p[k] - translation[k] for k in range(3)])  # canonical
        x, y, z = q
        w = [scale[0] * x, scale[1] * y + bend_y * x * x, scale[2] * z + bend_z * x * x]
        for k, phase, angle, axis in waves:
            w[axis] += 1.0 * math.sin(k * (math.cos(angle) * x + math.sin(angle) * y) + phase)
        back = matmul(rotation, w)
        return [back[k] + translation[k] for k in range(3)]

    data = open(scan, "rb").read()
    count = struct.unpack_from("<I", data, 80)[0]
    if len(data) != 84 + 50 * count:
        sys.exit("error: %s is not a binary STL" % scan)
    out = bytearray(data[:84])
    for i in range(count):
        f = struct.unpack_from("<12f", data, 84 + 50 * i)
        corners = [warp(f[3 + 3 * k:6 + 3 * k]) for k in range(3)]
        u = [corners[1][k] - corners[0][k] for k in range(3)]
        v = [corners[2][k] - corners[0][k] for k in range(3)]
        n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
        length = math.sqrt(sum(c * c for c in n)) or 1.0
        out += struct.pack("<12f", *[c / length for c in n], *corners[0], *corners[1], *corners[2])
        out += data[84 + 50 * i + 48:84 + 50 * i + 50]
    open(out_scan, "wb").write(out)
    warped = {"landmarks": {name: warp(p) for name, p in truth["landmarks"].items()}, "cleft": truth["cleft"]}
    json.dump(warped, open(out_truth, "w"))


if __name__ == "__main__":
    main()
