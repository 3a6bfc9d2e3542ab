"""Writes a binary STL with every coordinate multiplied by FACTOR: a scan in other units.

    python3 scale_stl.py IN.stl FACTOR OUT.stl
"""
import struct
import sys

source, factor, target = sys.argv[1], float(sys.argv[2]), sys.argv[3]
data = bytearray(open(source, "rb").read())
count = struct.unpack_from("<I", data, 80)[0]
if len(data) != 84 + 50 * count:
    sys.exit(f"{source}: not a binary STL")
for t in range(count):
    offset = 84 + 50 * t + 12  # the three corners after the normal
    struct.pack_into("<9f", data, offset, *(c * factor for c in struct.unpack_from("<9f", data, offset)))
open(target, "wb").write(data)
