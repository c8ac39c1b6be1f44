#!/usr/bin/env python3
"""Compares the outputs of an in-memory and a streamed `pss project` run (binary PLY, with
normals): positions bit for bit, unoriented normals bit for bit (up to sign), and the share
of normals whose sign agrees. Prints one line; exits 1 when positions or normals differ."""
import struct
import sys


def read_ply(path):
    with open(path, 'rb') as f:
        header = b''
        while not header.endswith(b'end_header\n'):
            header += f.readline()
        lines = header.decode().splitlines()
        n = int(next(l for l in lines if l.startswith('element vertex')).split()[2])
        props = [l.split() for l in lines if l.startswith('property')]
        fmt = '<' + ''.join('f' if p[1] == 'float' else 'd' for p in props)
        size = struct.calcsize(fmt)
        body = f.read(n * size)
    rows = [struct.unpack_from(fmt, body, i * size) for i in range(n)]
    return [p[2] for p in props], rows


names_a, a = read_ply(sys.argv[1])
names_b, b = read_ply(sys.argv[2])
assert names_a == names_b, (names_a, names_b)
assert len(a) == len(b), (len(a), len(b))
pos_diff = sum(1 for r, s in zip(a, b) if r[:3] != s[:3])
normal_diff = sum(1 for r, s in zip(a, b)
                  if r[3:6] != s[3:6] and tuple(-x for x in r[3:6]) != s[3:6])
agree = sum(1 for r, s in zip(a, b) if sum(x * y for x, y in zip(r[3:6], s[3:6])) > 0)
print(f"points {len(a)}: positions differing {pos_diff}, unoriented normals differing "
      f"{normal_diff}, orientation agreeing {agree / len(a):.6f}")
sys.exit(1 if pos_diff or normal_diff else 0)
