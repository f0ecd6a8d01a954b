"""The scipy peer of the model bench's kd-tree row (run by `cargo bench -p sslf-model --bench
model -- --peers`, which writes the inputs; not meant to be run alone).

Reads the probe positions and the queries the Rust bench wrote (little-endian f32, n x 3), builds
a scipy cKDTree, answers `reps` 3-NN queries (the queries repeated) on one thread and prints one
line: `build_ns query_ns_per_query`. Best of `rounds` timed passes. Writes the 3 neighbours of
each distinct query (uint32, n_queries x 3) to `out` so the bench can check the answers agree.
"""

import sys
import time

import numpy as np
from scipy.spatial import cKDTree


def main():
    points_path, queries_path, out_path, reps, rounds = sys.argv[1:6]
    reps, rounds = int(reps), int(rounds)
    pts = np.fromfile(points_path, dtype="<f4").reshape(-1, 3).astype(np.float64)
    qs = np.fromfile(queries_path, dtype="<f4").reshape(-1, 3).astype(np.float64)
    t = time.perf_counter()
    tree = cKDTree(pts)
    build_ns = (time.perf_counter() - t) * 1e9
    batch = np.tile(qs, (reps // len(qs) + 1, 1))[:reps]
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        tree.query(batch, k=3, workers=1)
        best = min(best, time.perf_counter() - t)
    _, idx = tree.query(qs, k=3, workers=1)
    idx.astype("<u4").tofile(out_path)
    print(f"{build_ns:.0f} {best * 1e9 / reps:.3f}")


if __name__ == "__main__":
    main()
