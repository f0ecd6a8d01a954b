#!/usr/bin/env python3
"""Compare two probe captures of one scene image by image (e.g. Mitsuba vs `sslf simulate`).

    python compare.py SCENE.json A_DIR B_DIR [--labels mi sim] [--sigma-a DIR]

For every image of A's probes/ and held-out/ sidecars that B also has (same file name):

- `mean L`: Rec. 709 luminance averaged over the valid pixels (the sidecar's `mean`), with
  its standard error `noise_rms / sqrt(n_valid)` from each sidecar; `z` = difference over the
  two errors combined.
- lamp pixels, found by casting 5 x 5 rays per pixel (corners, edge midpoints and inner
  points) in Mitsuba and keeping those that hit the front of an emitting triangle: `core` =
  pixels all 25 of whose rays hit it (their mean
  luminance must equal the emission exactly in both renderers), and `flux` = the sum over
  every pixel touched by a lamp (core and edge) of luminance x the pixel's solid angle, in
  W/m^2 (luminance): how much lamp light each renderer puts into the image, box filter and
  edges included. Its standard error needs per-pixel errors: A's from --sigma-a (render.py
  --sigma-dir); B's are taken as A's scaled by B/A of the sidecar noise_rms (an
  approximation: both are next-event path tracers with the same pixel sampling). Without
  --sigma-a the flux has no z.
- `rest`: mean luminance of the pixels no lamp touches (interreflected light), with the
  same approximate errors.
- `rms/nf`: RMS over valid pixels and channels of A - B divided by sqrt(noise_rms_A^2 +
  noise_rms_B^2): about 1 when the images differ by noise only.
"""

import argparse
import json
import math
import os
import sys

import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ beside the committed scripts
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import render as R  # noqa: E402


def read_exr(path):
    import OpenEXR
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64)
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], axis=-1)


def pixel_solid_angles(width, height):
    t0 = math.pi * np.arange(height) / height
    t1 = math.pi * (np.arange(height) + 1) / height
    om = 2 * math.pi / width * (np.cos(t0) - np.cos(t1))
    return np.repeat(om[:, None], width, axis=1)


def lamp_coverage(mi, dr, scene, pos, Rm, width, height, cone, n=5):
    """Fraction of each pixel's n x n rays (a grid from corner to corner, borders included)
    that hit the front of an emitter: 1 = the pixel lies on the lamp, 0 = no lamp in it."""
    jj, ii = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    off = np.arange(n) / (n - 1)
    fx, fy = np.meshgrid(off, off, indexing="xy")
    px = ii[..., None, None] + fx
    py = jj[..., None, None] + fy
    d = R.latlong_dir(px, py, width, height).reshape(-1, 3).astype(np.float32) @ Rm.T
    ray = mi.Ray3f(mi.Point3f(*[float(x) for x in pos]), mi.Vector3f(d[:, 0], d[:, 1], d[:, 2]))
    si = scene.ray_intersect(ray)
    hit_emitter = si.is_valid() & si.shape.is_emitter() & (dr.dot(si.n, ray.d) < 0)
    h = np.array(hit_emitter, dtype=bool).reshape(height, width, n * n)
    return h.mean(axis=-1)


def fmt(x, w=9, p=4):
    return f"{x:{w}.{p}f}" if np.isfinite(x) else " " * (w - 3) + "n/a"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--labels", nargs=2, default=["A", "B"])
    ap.add_argument("--sigma-a", help="per-pixel standard errors of A (render.py --sigma-dir)")
    args = ap.parse_args()
    la, lb = args.labels

    sc = R.load_scene_file(args.scene)
    V, F, tri_mat = R.scene_geometry(sc, args.scene)
    mi, dr = R.import_mitsuba()
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        scene, _ = R.build_mitsuba_scene(mi, V, F, tri_mat, tmp)
    emissions = [m.get("emission", [0, 0, 0]) for m in tri_mat if max(m.get("emission", [0, 0, 0])) > 0]
    lamp_lum = sorted({float(R.luminance(np.array(e))) for e in emissions})
    print(f"emitter luminance(s): {', '.join(f'{x:.4f}' for x in lamp_lum)}")

    all_z = {"mean": [], "flux": [], "rest": []}
    all_rel = {"mean": [], "flux": [], "rest": []}
    for set_name in ("probes", "held-out"):
        pa = os.path.join(args.a, set_name, "sidecar.json")
        pb = os.path.join(args.b, set_name, "sidecar.json")
        if not (os.path.exists(pa) and os.path.exists(pb)):
            continue
        A = json.load(open(pa, encoding="utf-8"))
        B = json.load(open(pb, encoding="utf-8"))
        b_by = {im["file"]: im for im in B["images"]}
        W, H, cone = A["width"], A["height"], A["missing_cone"]
        om = pixel_solid_angles(W, H)
        jj, ii = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
        valid = ~R.in_missing_cone(R.latlong_dir(ii + 0.5, jj + 0.5, W, H), cone)
        nv = int(valid.sum())
        print(f"\n{set_name}: {la} {A['spp']} spp (seed {A['seed']}) vs {lb} {B['spp']} spp (seed {B['seed']}); "
              f"{nv} valid pixels")
        print(f"{'image':<14} {'mean L ' + la:>10} {'mean L ' + lb:>10} {'diff %':>7} {'z':>6} | "
              f"{'core ' + la:>9} {'core ' + lb:>9} {'#core':>5} {'#edge':>5} | "
              f"{'flux ' + la:>9} {'flux ' + lb:>9} {'diff %':>7} {'z':>6} | "
              f"{'rest ' + la:>8} {'rest ' + lb:>8} {'z':>6} | {'rms/nf':>6}")
        for ima in A["images"]:
            imb = b_by.get(ima["file"])
            if imb is None:
                continue
            xa = read_exr(os.path.join(args.a, set_name, ima["file"]))
            xb = read_exr(os.path.join(args.b, set_name, imb["file"]))
            la_img, lb_img = R.luminance(xa), R.luminance(xb)
            ma, mb = la_img[valid].mean(), lb_img[valid].mean()
            sa, sb = ima["noise_rms"] / math.sqrt(nv), imb["noise_rms"] / math.sqrt(nv)
            z_mean = (ma - mb) / math.hypot(sa, sb)
            Rm = np.array(ima["rotation"], dtype=np.float32).reshape(3, 3)
            cov = lamp_coverage(mi, dr, scene, ima["position"], Rm, W, H, cone) * valid
            core = cov >= 1.0
            touched = cov > 0
            rest = valid & ~touched
            ca = la_img[core].mean() if core.any() else float("nan")
            cb = lb_img[core].mean() if core.any() else float("nan")
            fa = float((la_img * om)[touched].sum())
            fb = float((lb_img * om)[touched].sum())
            ra, rb = la_img[rest].mean(), lb_img[rest].mean()
            z_flux = z_rest = float("nan")
            if args.sigma_a:
                sig = read_exr(os.path.join(args.sigma_a, set_name, ima["file"]))
                sl = R.luminance(sig)  # channels move together: luminance of the errors
                k = imb["noise_rms"] / max(ima["noise_rms"], 1e-30)
                se_fa = math.sqrt(float(((sl * om) ** 2)[touched].sum()))
                if se_fa > 0:
                    z_flux = (fa - fb) / (se_fa * math.hypot(1.0, k))
                se_ra = math.sqrt(float((sl[rest] ** 2).sum())) / max(int(rest.sum()), 1)
                if se_ra > 0:
                    z_rest = (ra - rb) / (se_ra * math.hypot(1.0, k))
            d = (xa - xb)[valid]
            rms_nf = math.sqrt(float((d ** 2).mean())) / math.hypot(ima["noise_rms"], imb["noise_rms"])
            all_z["mean"].append(z_mean)
            all_rel["mean"].append((ma - mb) / mb)
            all_rel["rest"].append((ra - rb) / rb)
            if touched.any():
                all_rel["flux"].append((fa - fb) / fb)
            for key, z in (("flux", z_flux), ("rest", z_rest)):
                if np.isfinite(z):
                    all_z[key].append(z)
            print(f"{ima['file']:<14} {ma:10.5f} {mb:10.5f} {100 * (ma - mb) / mb:+7.2f} {z_mean:+6.2f} | "
                  f"{fmt(ca, 9, 3)} {fmt(cb, 9, 3)} {int(core.sum()):5d} {int((touched & ~core).sum()):5d} | "
                  f"{fa:9.4f} {fb:9.4f} {100 * (fa - fb) / fb if fb else float('nan'):+7.2f} {z_flux:+6.2f} | "
                  f"{ra:8.4f} {rb:8.4f} {z_rest:+6.2f} | {rms_nf:6.3f}")
    print("\nsummary over all images:")
    for key in ("mean", "flux", "rest"):
        z = np.array(all_z[key])
        if len(z):
            print(f"  z({key}): n = {len(z)}, mean {z.mean():+.3f}, rms {math.sqrt((z ** 2).mean()):.3f}, "
                  f"max |z| {np.abs(z).max():.2f}   (noise only: mean ~0 +- {1 / math.sqrt(len(z)):.2f}, rms ~1)")
    for key in ("mean", "flux", "rest"):
        r = np.array(all_rel[key])
        if len(r):
            print(f"  relative difference of {key} ({la} - {lb}) / {lb}: mean {100 * r.mean():+.3f} %, "
                  f"min {100 * r.min():+.3f} %, max {100 * r.max():+.3f} %")


if __name__ == "__main__":
    main()
