"""The Embree peer of the model bench's ray-casting rows (run by `cargo bench -p sslf-model
--bench model -- --peers`, which writes the inputs; not meant to be run alone).

Reads the mesh and the rays the Rust bench wrote into `dir` (little-endian: positions f32 n x 3,
triangles u32 m x 3, origins and directions f32 r x 3), builds an Embree scene through
`embreex` (pip install embreex) and times, best of `rounds` passes on one thread, the closest
hit of every ray within `t_closest` and the occlusion of every ray within `t_occluded`. Prints
`build_ns closest_ns_per_ray occluded_ns_per_ray` and writes the closest hit's distance
(f32, infinity for a miss) and the occlusion flags (u8) for the bench to compare.
"""

import os
import sys
import time

import numpy as np
from embreex import rtcore_scene as rtcs
from embreex.mesh_construction import TriangleMesh


def main():
    folder, t_closest, t_occluded, rounds = sys.argv[1:5]
    t_closest, t_occluded, rounds = float(t_closest), float(t_occluded), int(rounds)

    def read(name, dtype):
        return np.fromfile(os.path.join(folder, name), dtype=dtype).reshape(-1, 3)

    pos = read("positions.f32", "<f4")
    tris = read("triangles.u32", "<u4").astype(np.int32)
    origins = read("origins.f32", "<f4")
    dirs = read("dirs.f32", "<f4")
    t = time.perf_counter()
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, pos, tris)
    # The first query commits the scene (builds the BVH): count it in the build.
    scene.run(origins[:1], dirs[:1])
    build_ns = (time.perf_counter() - t) * 1e9
    near = np.full(len(origins), t_closest, dtype=np.float32)
    short = np.full(len(origins), t_occluded, dtype=np.float32)

    def best(query, dists):
        out, seconds = None, float("inf")
        for _ in range(rounds):
            t = time.perf_counter()
            out = scene.run(origins, dirs, dists=dists, query=query)
            seconds = min(seconds, time.perf_counter() - t)
        return out, seconds * 1e9 / len(origins)

    dist, closest_ns = best("DISTANCE", near)
    occluded, occluded_ns = best("OCCLUDED", short)
    dist = np.where(dist >= t_closest, np.inf, dist).astype("<f4")
    dist.tofile(os.path.join(folder, "embree_t.f32"))
    (occluded != -1).astype(np.uint8).tofile(os.path.join(folder, "embree_occluded.u8"))
    print(f"{build_ns:.0f} {closest_ns:.3f} {occluded_ns:.3f}")


if __name__ == "__main__":
    main()
