"""Batched queries per second through the reader's Rust API, the C ABI and the `sslf` Python
module, the same queries in one run, side by side (issue 13: the C ABI within 5 % and Python
within 20 % of Rust at batches of 10 000).

    python crates/python/bench/bench_queries.py out/sample/sample.sslf [--batch 10000] [--rounds 5]

Needs the module installed (maturin develop --release, or the wheel) and cargo: the Rust side is
`cargo run --release -p sslf-python --example bench_rust` on the inputs this script writes; the
C side is `libsslf.so` (`cargo build --release -p sslf-capi`, which the script runs), called
through ctypes with the same arrays (one foreign call per batch). One thread each; the best of
the rounds; the Python time includes turning the inputs into contiguous arrays and allocating
the answers. The C and Python answers are checked equal before anything is timed.
"""

import argparse
import ctypes
import os
import pathlib
import subprocess
import tempfile
import time

import numpy as np

import sslf

ROOT = pathlib.Path(__file__).resolve().parents[3]


def best(rounds, f):
    t = float("inf")
    for _ in range(rounds):
        s = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - s)
    return t


def load_capi(path):
    """libsslf.so through ctypes, with the batch entry points' C signatures (include/sslf.h)."""
    lib = ctypes.CDLL(str(path))
    P, U32, F32, SZ = ctypes.c_void_p, ctypes.c_uint32, ctypes.c_float, ctypes.c_size_t
    sigs = {
        "sslf_open": [ctypes.c_char_p, ctypes.POINTER(P)],
        "sslf_close": [P],
        "sslf_vertex_radiance_batch": [P, SZ, P, P, P, P],
        "sslf_surface_radiance_batch": [P, SZ, P, P, P, P, P],
        "sslf_hit_radiance_batch": [P, SZ, P, P, P, U32, P, P],
        "sslf_ray_radiance_batch": [P, SZ, P, P, U32, P, P],
        "sslf_nearest_probes_batch": [P, SZ, P, U32, F32, P, P, P],
    }
    for name, args in sigs.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = None if name == "sslf_close" else ctypes.c_int32
    lib.sslf_last_error.restype = ctypes.c_char_p
    return lib


class CFile:
    """One open container through the C ABI; each query a batch call into numpy arrays."""

    def __init__(self, lib, path):
        self.lib, self.h = lib, ctypes.c_void_p()
        self.ok(lib.sslf_open(str(path).encode(), ctypes.byref(self.h)))

    def ok(self, status):
        if status != 0:
            raise RuntimeError(f"C ABI status {status}: {self.lib.sslf_last_error().decode()}")

    def radiance(self, fn, n, *args):
        rgb = np.empty((n, 3), np.float32)
        src = np.empty(n, np.uint8)
        self.ok(fn(self.h, n, *args, rgb.ctypes.data, src.ctypes.data))
        return rgb, src

    def nearest(self, pts, k):
        n = len(pts)
        probe = np.empty((n, k), np.uint32)
        dist = np.empty((n, k), np.float32)
        count = np.empty(n, np.uint32)
        self.ok(self.lib.sslf_nearest_probes_batch(
            self.h, n, pts.ctypes.data, k, float("inf"), probe.ctypes.data, dist.ctypes.data,
            count.ctypes.data))
        return probe, dist, count


def build_capi():
    """Builds libsslf.so (release) and returns its path."""
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "sslf-capi"], cwd=ROOT, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return (target if target.is_absolute() else ROOT / target) / "release" / "libsslf.so"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file", nargs="?", default=str(ROOT / "out" / "sample" / "sample.sslf"))
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--passes", type=int, default=5)
    a = ap.parse_args()

    f = sslf.open(a.file)
    n = a.batch
    rng = np.random.default_rng(42)
    lo, hi = f.positions.min(0), f.positions.max(0)
    origin = (lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    w = rng.uniform(0.05, 1.0, size=(n, 3))
    w = (w / w.sum(axis=1, keepdims=True)).astype(np.float32)
    tri = rng.integers(0, f.triangle_count, size=n).astype(np.uint32)
    lights = np.nonzero(f.triangle_flags & 1)[0].astype(np.uint32)
    light_tri = np.resize(lights, n).astype(np.uint32)
    vert = rng.integers(0, f.vertex_count, size=n).astype(np.uint32)
    k = f.k

    with tempfile.TemporaryDirectory() as tmp:
        for name, arr in [
            ("origin.f32", origin), ("dir.f32", d), ("weights.f32", w), ("triangle.u32", tri),
            ("light_triangle.u32", light_tri), ("vertex.u32", vert),
            ("k.u32", np.array([k], dtype=np.uint32)),
        ]:
            arr.astype(arr.dtype.newbyteorder("<")).tofile(os.path.join(tmp, name))
        f.ray_radiance(origin, d)  # warm up, as the Rust side does
        cases = {
            "vertex_radiance": lambda: f.vertex_radiance(vert, d),
            "surface_radiance": lambda: f.surface_radiance(light_tri, w, d),
            "hit_radiance": lambda: f.hit_radiance(origin, tri, w),
            "ray_radiance": lambda: f.ray_radiance(origin, d),
            "nearest_probes": lambda: f.nearest_probes(origin, k=k),
        }
        lib = load_capi(build_capi())
        c = CFile(lib, a.file)
        c_cases = {
            "vertex_radiance": lambda: c.radiance(
                lib.sslf_vertex_radiance_batch, n, vert.ctypes.data, d.ctypes.data),
            "surface_radiance": lambda: c.radiance(
                lib.sslf_surface_radiance_batch, n, light_tri.ctypes.data, w.ctypes.data,
                d.ctypes.data),
            "hit_radiance": lambda: c.radiance(
                lib.sslf_hit_radiance_batch, n, origin.ctypes.data, tri.ctypes.data,
                w.ctypes.data, 0),
            "ray_radiance": lambda: c.radiance(
                lib.sslf_ray_radiance_batch, n, origin.ctypes.data, d.ctypes.data, 0),
            "nearest_probes": lambda: c.nearest(origin, k),
        }
        # The same answers through both bindings, to the bit.
        for name, call in cases.items():
            for x, y in zip(call(), c_cases[name]()):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=name)
        cmd = ["cargo", "run", "--release", "-q", "-p", "sslf-python", "--example", "bench_rust",
               "--", a.file, tmp, "--rounds", str(a.rounds)]
        # Python and Rust in turn, `--passes` times, the best of each: a machine busy with
        # something else for a while slows both sides alike.
        py = {name: float("inf") for name in cases}
        rust, cabi = dict(py), dict(py)
        for _ in range(a.passes):
            for name, call in cases.items():
                py[name] = min(py[name], best(a.rounds, call))
                cabi[name] = min(cabi[name], best(a.rounds, c_cases[name]))
            out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
            for line in out.splitlines():
                name, t = line.split()
                rust[name] = min(rust[name], float(t))

    print(f"{a.file}: batches of {n}, best of {a.rounds} x {a.passes} passes, one thread")
    print(f"{'query':<18}{'Rust q/s':>12}{'C ABI q/s':>12}{'Python q/s':>12}"
          f"{'C/Rust time':>13}{'Python/Rust':>13}")
    worst_c = worst_py = 0.0
    for name, tp in py.items():
        tr, tc = rust[name], cabi[name]
        worst_c, worst_py = max(worst_c, tc / tr), max(worst_py, tp / tr)
        print(f"{name:<18}{n / tr:>12.0f}{n / tc:>12.0f}{n / tp:>12.0f}"
              f"{tc / tr:>12.3f}x{tp / tr:>12.3f}x")
    print(f"worst overhead: C ABI {100 * (worst_c - 1):+.1f} % (issue 13 asks under 5 %), "
          f"Python {100 * (worst_py - 1):+.1f} % (under 20 %)")

if __name__ == "__main__":
    main()
