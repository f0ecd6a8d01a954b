"""The Mitsuba 3 peer of the simulator bench's `--peers` rows (run by `cargo bench -p sslf-sim
--bench sim -- --peers`, which writes the inputs; not meant to be run alone).

Reads `dir/scene.json` (the bench's closed box: positions, triangles, one material per
triangle, six cube-face cameras, the face size and Mitsuba's max_depth), builds the Mitsuba
scene the way judge/mitsuba/render.py does (two-sided Lambertian, one-sided area lights) and
renders the six faces through Mitsuba's own perspective sensor (90 degrees, box filter) with
its `path` integrator and no Russian roulette, once per requested spp, with `variant` on
`threads` threads. For each spp it prints `spp cpu_seconds wall_seconds` on one line and
writes the faces as little-endian f32 (face, row, column, rgb) to `dir/<tag>-<spp>.f32`.

`passes` > 1 renders each spp that many times with different seeds and writes their mean
(the converged reference, rendered in slices that fit in memory). With the LLVM variant every
kernel is compiled by an untimed render before the timed one.
"""

import json
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "../../../../judge/mitsuba"))
import render as judge  # noqa: E402  (the judge's scene building and Mitsuba import)

RR_DEPTH = 1 << 20  # larger than any max_depth: no Russian roulette


def main():
    folder, variant, tag, spps, seed, threads, passes, sampler = sys.argv[1:9]
    spps = [int(s) for s in spps.split(",")]
    seed, threads, passes = int(seed), int(threads), int(passes)
    judge.MI_VARIANT = variant
    mi, dr = judge.import_mitsuba(threads)
    with open(os.path.join(folder, "scene.json")) as f:
        sc = json.load(f)
    V = np.array(sc["positions"], dtype=np.float32).reshape(-1, 3)
    F = np.array(sc["triangles"], dtype=np.int64).reshape(-1, 3)
    tri_mat = [sc["materials"][m] for m in sc["triangle_materials"]]
    size = int(sc["size"])
    integrator = mi.load_dict({"type": "path", "max_depth": int(sc["max_depth"]),
                               "rr_depth": RR_DEPTH, "hide_emitters": False})
    with tempfile.TemporaryDirectory() as tmp:
        scene, _ = judge.build_mitsuba_scene(mi, V, F, tri_mat, tmp)

        def sensor(face, spp):
            return mi.load_dict({
                "type": "perspective",
                "fov": 90.0,
                "fov_axis": "x",
                "to_world": mi.ScalarTransform4f().look_at(
                    origin=face["origin"], target=face["target"], up=face["up"]),
                "film": {"type": "hdrfilm", "width": size, "height": size,
                         "pixel_format": "rgb", "rfilter": {"type": "box"}},
                "sampler": {"type": sampler, "sample_count": spp},
            })

        for spp in spps:
            sensors = [sensor(face, spp) for face in sc["faces"]]
            if variant.startswith("llvm"):
                for s in sensors:
                    np.array(mi.render(scene, sensor=s, integrator=integrator, spp=spp, seed=seed + 999))
            acc = np.zeros((len(sensors), size, size, 3), dtype=np.float64)
            cpu, wall = time.process_time(), time.perf_counter()
            for p in range(passes):
                for k, s in enumerate(sensors):
                    img = mi.render(scene, sensor=s, integrator=integrator, spp=spp,
                                    seed=seed + 7919 * p + k)
                    acc[k] += np.array(img, dtype=np.float64)[:, :, :3]
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            (acc / passes).astype("<f4").tofile(os.path.join(folder, f"{tag}-{spp}.f32"))
            print(spp, cpu, wall, flush=True)


if __name__ == "__main__":
    main()
