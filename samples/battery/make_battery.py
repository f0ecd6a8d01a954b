#!/usr/bin/env python3
"""Writes the light-extraction battery: one folder per scene, each a mesh (`mesh.obj`) and a
scene file (`scene.json`, format-spec/scene.md) with its capture plan. Run from this folder;
the output is committed. Python 3, no dependencies.

The scenes are the hard cases of issue 10 for telling light sources from lit surfaces (the
bundled sample room, with its sun patch, is the battery's sixth member):

- open-box:     closed white box, one small ceiling lamp, one side open onto black; every
                surface two triangles (a coarse mesh: a wall in two triangles);
- night-room:   a room whose two windows look onto black; a lamp flush under a white ceiling;
- three-lamps:  three lamps whose radiances span 100 : 1, one of them a wall sconce lighting the
                ceiling beside it at a grazing angle;
- dense:        the night room meshed in 5 cm cells (about 24 000 triangles), as a depth-camera
                reconstruction gives, the lamp a grid of small triangles;
- panel:        a light panel made of two long triangles whose radiance varies across it (two
                materials, one per triangle), over a lit table.

Every emitter is a material with `emission`; the test reads the truth from the materials.
Probes are 128 x 64 lat-long at 16 spp (noisy on purpose), on four straight stage lines.
"""

import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


class Mesh:
    def __init__(self):
        self.verts = []
        self.objs = {}

    def v(self, p):
        self.verts.append(tuple(float(c) for c in p))
        return len(self.verts)

    def quad(self, obj, a, b, c, d, cells=1):
        """Quad a-b-c-d (counter-clockwise seen from its front), as cells x cells sub-quads."""
        def lerp(p, q, t):
            return tuple(p[i] + (q[i] - p[i]) * t for i in range(3))

        grid = []
        for j in range(cells + 1):
            row = []
            left = lerp(a, d, j / cells)
            right = lerp(b, c, j / cells)
            for i in range(cells + 1):
                row.append(self.v(lerp(left, right, i / cells)))
            grid.append(row)
        for j in range(cells):
            for i in range(cells):
                self.objs.setdefault(obj, []).append(
                    [grid[j][i], grid[j][i + 1], grid[j + 1][i + 1], grid[j + 1][i]]
                )

    def write(self, path):
        with open(path, "w") as f:
            f.write("# written by make_battery.py\n")
            for p in self.verts:
                f.write("v %.6g %.6g %.6g\n" % p)
            for name, quads in self.objs.items():
                f.write("o %s\n" % name)
                for q in quads:
                    # Two triangles per quad; a quad whose last corner is None is a triangle.
                    f.write("f %d %d %d\n" % (q[0], q[1], q[2]))
                    if q[3] is not None:
                        f.write("f %d %d %d\n" % (q[0], q[2], q[3]))


def cells_for(length, cell):
    return max(1, round(length / cell)) if cell else 1


def room(m, X, Y, Z, cell=None, open_side=None, windows=()):
    """Floor, ceiling and walls of an X x Y x Z room facing inwards. `open_side` ('+x') leaves
    that wall out; `windows` are openings (y0, y1, z0, z1) in the +x wall, meshed as the
    cells of a 3 x 3 grid around the opening so no edge has a T-junction."""
    def q(obj, a, b, c, d, size):
        m.quad(obj, a, b, c, d, cells_for(size, cell))

    q("floor", (0, 0, 0), (X, 0, 0), (X, Y, 0), (0, Y, 0), max(X, Y))
    q("ceiling", (0, 0, Z), (0, Y, Z), (X, Y, Z), (X, 0, Z), max(X, Y))
    q("walls", (0, 0, 0), (0, Y, 0), (0, Y, Z), (0, 0, Z), max(Y, Z))
    q("walls", (0, 0, 0), (0, 0, Z), (X, 0, Z), (X, 0, 0), max(X, Z))
    q("walls", (0, Y, 0), (X, Y, 0), (X, Y, Z), (0, Y, Z), max(X, Z))
    if open_side == "+x":
        return
    if not windows:
        q("walls", (X, 0, 0), (X, 0, Z), (X, Y, Z), (X, Y, 0), max(Y, Z))
        return
    (y0, y1, z0, z1) = windows[0]
    ys = [0.0, y0, y1, Y]
    zs = [0.0, z0, z1, Z]
    for a in range(3):
        for b in range(3):
            if (a, b) == (1, 1):
                continue
            ya, yb, za, zb = ys[a], ys[a + 1], zs[b], zs[b + 1]
            q("walls", (X, ya, za), (X, ya, zb), (X, yb, zb), (X, yb, za), max(yb - ya, zb - za))


def down_lamp(m, obj, x0, y0, x1, y1, z, cell=None):
    """A rectangle facing down (-z)."""
    m.quad(obj, (x0, y0, z), (x0, y1, z), (x1, y1, z), (x1, y0, z), cells_for(max(x1 - x0, y1 - y0), cell))


def box(m, obj, lo, hi):
    """Closed box facing outwards."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    m.quad(obj, (x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0))
    m.quad(obj, (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1))
    m.quad(obj, (x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1))
    m.quad(obj, (x1, y1, z0), (x0, y1, z0), (x0, y1, z1), (x1, y1, z1))
    m.quad(obj, (x0, y1, z0), (x0, y0, z0), (x0, y0, z1), (x0, y1, z1))
    m.quad(obj, (x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1))


WHITE = {"albedo": [0.8, 0.8, 0.8]}


def scene(materials, groups, held_out, spp=16, seed=10):
    return {
        "format": "sslf-scene",
        "version": 1,
        "units": "m",
        "up": "+z",
        "meshes": [{"path": "mesh.obj"}],
        "materials": materials,
        "render": {"tolerance": 0.1, "max_bounces": 6, "spp": spp, "seed": seed},
        "capture": {
            "probes": {"projection": "lat-long", "width": 128, "height": 64, "missing_cone_deg": 20.0},
            "groups": [
                {"name": n, "start": s, "end": e, "count": c} for (n, s, e, c) in groups
            ],
            "held_out": held_out,
        },
    }


def lines(X, Y, z0, z1, count=10):
    """Four straight stage lines across an X x Y room at two heights."""
    return [
        ("low-x", [0.2 * X, 0.3 * Y, z0], [0.8 * X, 0.3 * Y, z0], count),
        ("low-y", [0.7 * X, 0.15 * Y, z0], [0.7 * X, 0.85 * Y, z0], count),
        ("high-x", [0.15 * X, 0.65 * Y, z1], [0.85 * X, 0.65 * Y, z1], count),
        ("high-y", [0.35 * X, 0.2 * Y, z1], [0.35 * X, 0.8 * Y, z1], count),
    ]


def manifest(sc, images="capture/probes"):
    """The probe converter's manifest (format-spec/manifest.md) for the capture that
    `sslf simulate scene.json -o capture` writes beside it (`images`: where its probes are;
    `probes` for a scene whose probes are committed)."""
    cap = sc["capture"]
    p = cap["probes"]
    return {
        "format": "sslf-capture-manifest",
        "version": 1,
        "units": "m",
        "radiance_units": "W/(sr m^2)",
        "mesh": {"path": "mesh.obj", "up": "+z"},
        "image": {"projection": p["projection"], "width": p["width"], "height": p["height"],
                  "missing_cone_deg": p["missing_cone_deg"]},
        "stages": [
            {"name": g["name"], "start": g["start"], "end": g["end"], "count": g["count"],
             "images": "%s/%s_{k:02}.exr" % (images, g["name"])}
            for g in cap["groups"]
        ],
    }


def write_json(path, value):
    with open(path, "w") as f:
        json.dump(value, f, indent=1)
        f.write("\n")


def save(name, mesh, sc, doc=None, images="capture/probes"):
    d = os.path.join(HERE, name)
    os.makedirs(d, exist_ok=True)
    mesh.write(os.path.join(d, "mesh.obj"))
    write_json(os.path.join(d, "scene.json"), sc)
    write_json(os.path.join(d, "manifest.json"), manifest(sc, images))


def main():
    # open-box: 3 x 3 x 2.5, the +x side open onto black, a 0.3 m lamp.
    m = Mesh()
    room(m, 3.0, 3.0, 2.5, open_side="+x")
    down_lamp(m, "lamp", 1.2, 1.35, 1.5, 1.65, 2.49)
    save(
        "open-box",
        m,
        scene(
            {"floor": WHITE, "ceiling": WHITE, "walls": WHITE,
             "lamp": {"albedo": [0, 0, 0], "emission": [40.0, 38.0, 34.0]}},
            lines(3.0, 3.0, 0.6, 1.5),
            [[1.0, 1.0, 1.0], [2.2, 2.0, 1.6], [0.6, 2.4, 0.5], [2.6, 0.7, 1.2]],
        ),
        "closed white box, one small lamp, one side open to black; coarse mesh",
    )

    # night-room: 4 x 3 x 2.5 with a window onto black in +x; lamp flush under the ceiling.
    for name, cell in (("night-room", None), ("dense", 0.05)):
        m = Mesh()
        X, Y, Z = (4.0, 3.0, 2.5) if cell is None else (2.5, 2.0, 2.2)
        room(m, X, Y, Z, cell=cell, windows=[(0.3 * Y, 0.7 * Y, 0.9, 0.8 * Z)])
        cx, cy = 0.4 * X, 0.5 * Y
        down_lamp(m, "lamp", cx - 0.25, cy - 0.25, cx + 0.25, cy + 0.25, Z - 0.005, cell)
        box(m, "table", (0.6 * X, 0.2 * Y, 0.0), (0.6 * X + 0.8, 0.2 * Y + 0.5, 0.7))
        save(
            name,
            m,
            scene(
                {"floor": {"albedo": [0.5, 0.45, 0.4]}, "ceiling": WHITE, "walls": {"albedo": [0.7, 0.7, 0.65]},
                 "table": {"albedo": [0.6, 0.4, 0.3]},
                 "lamp": {"albedo": [0, 0, 0], "emission": [20.0, 19.0, 16.0]}},
                lines(X, Y, 0.5, 1.4),
                [[0.3 * X, 0.3 * Y, 1.0], [0.8 * X, 0.7 * Y, 1.5], [0.5 * X, 0.8 * Y, 0.6]],
            ),
            "a room at night, its window onto black, a lamp flush under a white ceiling"
            + ("; meshed in 5 cm cells" if cell else ""),
        )

    # three-lamps: radiances 50, 5, 0.5 (100 : 1); the dim one a wall sconce facing +x just
    # under the ceiling, so the ceiling beside it is lit at a grazing angle.
    m = Mesh()
    X, Y, Z = 5.0, 3.5, 2.6
    room(m, X, Y, Z)
    down_lamp(m, "lamp-bright", 1.0, 1.0, 1.3, 1.3, Z - 0.05)
    down_lamp(m, "lamp-mid", 3.6, 2.2, 4.0, 2.6, Z - 0.05)
    # Sconce on the west wall (x = 0), facing +x, 0.4 x 0.3 m, 2 cm off the wall.
    m.quad("lamp-dim", (0.02, 2.2, Z - 0.4), (0.02, 2.6, Z - 0.4), (0.02, 2.6, Z - 0.1), (0.02, 2.2, Z - 0.1))
    box(m, "table", (2.0, 1.2, 0.0), (3.0, 1.9, 0.75))
    save(
        "three-lamps",
        m,
        scene(
            {"floor": {"albedo": [0.5, 0.45, 0.4]}, "ceiling": WHITE, "walls": {"albedo": [0.75, 0.75, 0.7]},
             "table": {"albedo": [0.6, 0.4, 0.3]},
             "lamp-bright": {"albedo": [0, 0, 0], "emission": [50.0, 48.0, 44.0]},
             "lamp-mid": {"albedo": [0, 0, 0], "emission": [5.0, 5.0, 5.0]},
             "lamp-dim": {"albedo": [0, 0, 0], "emission": [0.5, 0.48, 0.45]}},
            lines(X, Y, 0.6, 1.6),
            [[1.5, 1.5, 1.2], [4.0, 1.0, 0.8], [0.8, 2.8, 1.8]],
        ),
        "three lamps spanning 100 : 1, the dimmest a sconce under the ceiling",
    )

    # panel: a 1.2 x 0.3 m panel of two long triangles, one at radiance 12, one at 6.
    m = Mesh()
    X, Y, Z = 4.0, 3.0, 2.5
    room(m, X, Y, Z)
    z = Z - 0.3
    a, b, c, d = (1.4, 1.35, z), (1.4, 1.65, z), (2.6, 1.65, z), (2.6, 1.35, z)
    m.v(a), m.v(b), m.v(c), m.v(d)
    n = len(m.verts)
    # Triangles a-b-c and a-c-d face down (-z) with this winding.
    m.objs["panel-hi"] = [[n - 3, n - 2, n - 1, None]]
    m.objs["panel-lo"] = [[n - 3, n - 1, n, None]]
    box(m, "table", (1.5, 1.0, 0.0), (2.5, 2.0, 0.75))
    path_scene = scene(
        {"floor": {"albedo": [0.5, 0.45, 0.4]}, "ceiling": WHITE, "walls": {"albedo": [0.7, 0.7, 0.65]},
         "table": {"albedo": [0.7, 0.7, 0.7]},
         "panel-hi": {"albedo": [0, 0, 0], "emission": [12.0, 12.0, 12.0]},
         "panel-lo": {"albedo": [0, 0, 0], "emission": [6.0, 6.0, 6.0]}},
        lines(X, Y, 0.9, 1.6),
        [[1.0, 1.0, 1.2], [3.0, 2.2, 1.0], [2.0, 0.5, 1.8]],
    )
    save("panel", m, path_scene)

    # sunset-room: daylight the reader was not tuned on (the sample room is the only other
    # daylight scene). A 5 x 3.5 x 2.7 room, its window in +x onto a sunset (sunset.exr,
    # rotated so its own sun stands 10 degrees left of +x, 3.3 degrees above the horizon), the
    # low sun cast across the room onto the west wall, a partition and a shelf in its way, a
    # lamp under the ceiling. Stage lines as for the other scenes, and the capture guidance's
    # rule for openings (format-spec/manifest.md): 4 probes 15 cm in front of the window,
    # across its width at its mid-height.
    m = Mesh()
    X, Y, Z = 5.0, 3.5, 2.7
    wy0, wy1, wz0, wz1 = 1.0, 2.6, 0.8, 2.0
    room(m, X, Y, Z, windows=[(wy0, wy1, wz0, wz1)])
    down_lamp(m, "lamp", 1.3, 2.3, 1.7, 2.7, Z - 0.04)
    box(m, "partition", (2.6, 1.6, 0.0), (2.7, 2.6, 1.6))
    box(m, "shelf", (0.0, 0.4, 0.0), (0.4, 1.4, 1.1))
    sc = scene(
        {"floor": {"albedo": [0.55, 0.5, 0.42]}, "ceiling": WHITE, "walls": {"albedo": [0.72, 0.66, 0.58]},
         "partition": {"albedo": [0.3, 0.45, 0.35]}, "shelf": {"albedo": [0.5, 0.32, 0.2]},
         "lamp": {"albedo": [0, 0, 0], "emission": [15.0, 14.0, 12.0]}},
        lines(X, Y, 0.5, 1.5)
        + [("window", [X - 0.15, wy0 + 0.2, 0.5 * (wz0 + wz1)], [X - 0.15, wy1 + 0.2, 0.5 * (wz0 + wz1)], 4)],
        [[1.0, 1.0, 1.2], [3.5, 2.8, 0.6], [4.4, 0.6, 1.8], [0.6, 1.8, 1.0]],
        seed=11,
    )
    sc["sun"] = {
        "direction": [0.9832, 0.1734, 0.0576],
        "radiance": [150000.0, 95000.0, 45000.0],
        "angular_radius": 0.004653,
    }
    sc["environment"] = {
        "path": "sunset.exr", "projection": "lat-long", "scale": 1.0, "rotate_z_deg": 46.0, "clamp": 20.0,
    }
    # Its probes are committed at 256 spp (`probes/`): at the battery's 16 spp the light of a
    # room lit by a sun patch on a wall is found only by paths that happen to reach the patch,
    # and the probes' noise was most of the held-out error.
    save("sunset-room", m, sc, images="probes")

    # corridor: a scene made after the reader's last change, to judge it (never tuned on). A
    # 7 x 2.2 x 2.6 corridor split by a partition with a 0.85 m doorway, a lamp in its west
    # half, a window at its east end onto a courtyard (courtyard.exr) with the sun 28 degrees
    # up casting a patch on the floor and a bench, probes on five stage lines (two of them on
    # either side of the partition, one through the doorway) and the rule for openings.
    m = Mesh()
    X, Y, Z = 7.0, 2.2, 2.6
    wy0, wy1, wz0, wz1 = 0.5, 1.7, 0.9, 2.1
    room(m, X, Y, Z, windows=[(wy0, wy1, wz0, wz1)])
    down_lamp(m, "lamp", 1.2, 0.8, 1.6, 1.4, Z - 0.04)
    box(m, "partition", (3.4, 0.0, 0.0), (3.5, 1.35, Z))
    box(m, "bench", (5.0, 1.6, 0.0), (6.0, 2.2, 0.45))
    sc = scene(
        {"floor": {"albedo": [0.45, 0.42, 0.4]}, "ceiling": WHITE, "walls": {"albedo": [0.75, 0.74, 0.7]},
         "partition": {"albedo": [0.6, 0.55, 0.45]}, "bench": {"albedo": [0.35, 0.22, 0.12]},
         "lamp": {"albedo": [0, 0, 0], "emission": [20.0, 19.0, 16.0]}},
        [("west-low", [0.4, 0.5, 0.8], [3.0, 0.5, 0.8], 8),
         ("west-high", [0.5, 1.7, 1.7], [3.1, 1.7, 1.7], 8),
         ("door", [2.4, 1.8, 1.2], [4.6, 1.8, 1.2], 8),
         ("east-low", [3.9, 0.6, 0.6], [6.6, 0.6, 0.6], 8),
         ("east-high", [4.0, 1.5, 1.9], [6.5, 1.5, 1.9], 8),
         ("window", [X - 0.15, wy0 + 0.2, 0.5 * (wz0 + wz1)], [X - 0.15, wy1 + 0.2, 0.5 * (wz0 + wz1)], 4)],
        [[1.0, 0.4, 1.0], [3.0, 1.95, 1.8], [5.2, 0.4, 0.5], [6.4, 1.9, 2.2]],
        seed=12,
    )
    sc["sun"] = {
        "direction": [0.8529, -0.2285, 0.4695],
        "radiance": [100000.0, 96000.0, 88000.0],
        "angular_radius": 0.004653,
    }
    sc["environment"] = {
        "path": "courtyard.exr", "projection": "lat-long", "scale": 1.0, "rotate_z_deg": 0.0, "clamp": 10.0,
    }
    # Daylight: probes committed at 256 spp, like the sunset room's.
    save("corridor", m, sc, images="probes")


if __name__ == "__main__":
    main()
