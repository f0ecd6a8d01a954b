#!/usr/bin/env python3
"""Writes sphere.obj: a unit sphere about the origin, an icosahedron whose faces are split
in four `LEVELS` times with the new vertices pushed out onto the sphere (20 · 4^LEVELS
triangles, wound outwards). The object views place it with their `transform` (scale =
radius). Run from anywhere: `python3 samples/room/make_sphere.py`; the output is the same
bytes every time."""
import math
import os

LEVELS = 4


def main():
    t = (1.0 + math.sqrt(5.0)) / 2.0
    verts = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
             (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
             (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    verts = [unit(v) for v in verts]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
             (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
             (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
             (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(LEVELS):
        mid = {}

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                verts.append(unit(tuple((x + y) / 2 for x, y in zip(verts[a], verts[b]))))
                mid[key] = len(verts) - 1
            return mid[key]

        split = []
        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            split += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = split
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sphere.obj")
    with open(out, "w", newline="\n") as f:
        f.write(f"# unit icosphere, {LEVELS} subdivisions: {len(verts)} vertices, "
                f"{len(faces)} triangles (samples/room/make_sphere.py)\n")
        for v in verts:
            f.write("v {:.6f} {:.6f} {:.6f}\n".format(*v))
        for a, b, c in faces:
            f.write(f"f {a + 1} {b + 1} {c + 1}\n")
    print(f"wrote {out}: {len(verts)} vertices, {len(faces)} triangles")


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return tuple(x / n for x in v)


if __name__ == "__main__":
    main()
