#!/usr/bin/env python3
"""Second judge: render an sslf scene file's probe capture with Mitsuba 3.

    python render.py SCENE.json -o OUTDIR [--spp N] [--held-out-spp N] [--seed S] [--half]

Writes what `sslf simulate` writes for the stage and held-out probes of the scene's capture
plan (format-spec/sidecar.md): OUTDIR/probes/<group>_<kk>.exr, OUTDIR/held-out/held_<kk>.exr
and a sidecar.json in each folder, so the same capture manifest reads either capture.

What this implements of format-spec/scene.md: OBJ meshes (`o`/`g` names, or `usemtl` names
when the MTL library exists), mesh `up` and `transform`, per-mesh `material`, `materials`
and `default_material` (albedo -> two-sided Lambertian, emission -> one-sided area emitter on
the front face), `render` (tolerance, max_bounces, spp, seed) and the capture's stage groups
and held-out probes in the `lat-long` projection with a missing cone. Not implemented (the
script stops with an error): `sun`, `environment`, glTF meshes, other projections. Brackets,
slabs, ILF planes and object views are skipped with a note.

Every convention bridged between Mitsuba and our spec is listed in CONVENTIONS.md.
Mitsuba is used only to trace paths: the rays (our lat-long pixels, box filter, stratified
pixel samples) are generated here and handed to the integrator's `sample` as one batch.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time
import zlib

import numpy as np

MI_VARIANT = "llvm_ad_rgb"
# Samples per Mitsuba wavefront (one `integrator.sample` call); bounds memory.
WAVEFRONT = 1 << 22
# Russian roulette starts at this depth: larger than any max_depth here, so there is none.
RR_DEPTH = 1000

SIDECAR_FORMAT = "sslf-capture-sidecar"
LUMA = np.array([0.2126, 0.7152, 0.0722])


class SceneError(Exception):
    pass


# --------------------------------------------------------------------------------------------
# Small numeric helpers


def f32(x):
    """A number as the shortest decimal that reads back as the same f32 (how the Rust sim's
    serde_json prints its f32 fields)."""
    return float(np.format_float_scientific(np.float32(x), unique=True))


def fnv1a(s):
    """FNV-1a of a string, as the simulator's `key_of` (used here only to seed streams)."""
    h = 0xCBF29CE484222325
    for b in s.encode():
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def rot_z(deg):
    """Rz(deg) in f32, world-from-probe, as glam's Mat3::from_rotation_z (row-major)."""
    a = np.float32(math.radians(deg))
    s, c = np.float32(np.sin(a)), np.float32(np.cos(a))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float32)


def luminance(rgb):
    return rgb @ LUMA


# --------------------------------------------------------------------------------------------
# Scene file and meshes


def load_scene_file(path):
    with open(path, encoding="utf-8") as f:
        sc = json.load(f)
    if sc.get("format") != "sslf-scene" or sc.get("version") != 1:
        raise SceneError(f"{path}: not an sslf-scene version 1 file")
    if sc.get("up", "+z") != "+z":
        raise SceneError("scene up must be +z")
    if sc.get("sun") is not None:
        raise SceneError("the scene has a sun: not implemented in this judge")
    if sc.get("environment") is not None:
        raise SceneError("the scene has an environment: not implemented in this judge")
    if "capture" not in sc:
        raise SceneError("the scene file has no capture plan")
    return sc


def load_obj(path):
    """Positions (n, 3) and triangles as fans, each with its group name: the `usemtl` name
    when the `mtllib` file exists, else the current `o`/`g` name (as sslf_io::mesh)."""
    base = os.path.dirname(path)
    verts, tris, names = [], [], []
    obj_name, mtl_name, mtl_loaded = "", None, False
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            parts = line.split()
            if not parts or parts[0].startswith("#"):
                continue
            tag = parts[0]
            if tag == "v":
                verts.append([float(x) for x in parts[1:4]])
            elif tag in ("o", "g"):
                obj_name = " ".join(parts[1:])
                mtl_name = None
            elif tag == "mtllib":
                mtl_loaded = os.path.exists(os.path.join(base, " ".join(parts[1:])))
            elif tag == "usemtl":
                mtl_name = " ".join(parts[1:])
            elif tag == "f":
                idx = []
                for p in parts[1:]:
                    i = int(p.split("/")[0])
                    idx.append(i - 1 if i > 0 else len(verts) + i)
                name = mtl_name if (mtl_loaded and mtl_name is not None) else obj_name
                for k in range(1, len(idx) - 1):
                    tris.append([idx[0], idx[k], idx[k + 1]])
                    names.append(name)
    return np.array(verts, dtype=np.float64), np.array(tris, dtype=np.int64), names


def scene_geometry(sc, scene_path):
    """World positions (f32), triangles, and each triangle's material (dict)."""
    base = os.path.dirname(os.path.abspath(scene_path))
    mats = sc.get("materials", {})
    default = sc.get("default_material")
    all_v, all_t, all_m = [], [], []
    for m in sc["meshes"]:
        p = m["path"] if os.path.isabs(m["path"]) else os.path.join(base, m["path"])
        if not p.lower().endswith(".obj"):
            raise SceneError(f"{p}: only OBJ meshes are implemented in this judge")
        v, t, names = load_obj(p)
        if m.get("up", "+z") == "+y":  # file (x, y, z) -> world (x, -z, y)
            v = np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)
        tr = m.get("transform", {})
        s = tr.get("scale", 1.0)
        a = math.radians(tr.get("rotate_z_deg", 0.0))
        rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
        v = (rz @ (s * v).T).T + np.array(tr.get("translate", [0, 0, 0]), dtype=np.float64)
        for n in names:
            key = m.get("material", n)
            mat = mats.get(key, default)
            if mat is None:
                raise SceneError(f"triangle material {key!r} is not in materials and there is no default_material")
            all_m.append(mat)
        all_t.append(t + sum(len(x) for x in all_v))
        all_v.append(v)
    return (np.concatenate(all_v).astype(np.float32), np.concatenate(all_t), all_m)


def tri_geometry(V, F):
    a, b, c = V[F[:, 0]].astype(np.float64), V[F[:, 1]].astype(np.float64), V[F[:, 2]].astype(np.float64)
    cr = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    n = cr / np.maximum(np.linalg.norm(cr, axis=1, keepdims=True), 1e-300)
    return a, n, area


def is_convex(V, F):
    """Every vertex on or behind every triangle's plane (tolerance 1e-5 of the diagonal)."""
    if len(F) > 20000:
        return False
    diag = max(float(np.linalg.norm(V.max(0) - V.min(0))), 1e-12)
    a, n, area = tri_geometry(V, F)
    Vd = V.astype(np.float64)
    for k in range(len(F)):
        if area[k] == 0:
            continue
        if np.any((Vd - a[k]) @ n[k] > 1e-5 * diag):
            return False
    return True


def effect_plan(sc, V, F, tri_mat):
    """The sidecar's `effects` and the reflection budget K (scene.md, "Bounce count"),
    with the simulator's wording of each decision."""
    r = sc.get("render", {})
    tol = float(r.get("tolerance", 0.05))
    max_b = int(r.get("max_bounces", 16))
    _, _, area = tri_geometry(V, F)
    power, n_emit = 0.0, 0
    for k, m in enumerate(tri_mat):
        le = np.array(m.get("emission", [0, 0, 0]), dtype=np.float64)
        p = math.pi * max(float(luminance(le)), le.max() * 1e-3) * area[k]
        if le.max() > 0 and area[k] > 0 and p > 0:
            n_emit += 1
            power += p
    reasons = []
    area_lights = n_emit > 0
    reasons.append(f"area lights on: {n_emit} emitting triangles, power {power:.3f} W (luminance)"
                   if area_lights else "area lights off: no triangle emits")
    reasons.append("sun off: the scene has none")
    reasons.append("environment off: the scene has none")
    a_max = max(max(m["albedo"]) for m in tri_mat)
    if not area_lights:
        k, why = 0, "no light reaches the cameras: emission only"
    elif a_max <= 0:
        k, why = 1, "all albedos are 0: direct lighting only"
    elif is_convex(V, F):
        k, why = 1, "the mesh is convex (no surface sees another): direct lighting only"
    else:
        t = min(max(tol, 1e-9), 0.999999)
        k = 2**32 - 1 if a_max >= 1 else 1 + int(max(math.floor(math.log(t) / math.log(a_max)), 0))
        why = (f"max albedo {a_max:.3f}: reflection k carries at most {a_max:.3f}^(k−1) of the direct "
               f"power; tolerance {t:g} keeps k ≤ {k}")
    if k > max_b:
        reasons.append(f"bounces: {why}; capped at max_bounces = {max_b}")
        k = max_b
    else:
        reasons.append(f"bounces {k}: {why}")
    return {"emission": area_lights, "area_lights": area_lights, "sun": False,
            "environment": False, "bounces": k, "reasons": reasons}


def capture_probes(cap):
    """(set, group, index, position f32[3], rotation f32[3,3]) in the simulator's order:
    stage groups (Eq. 2 in f32, as sslf_model::stage_positions), then held-out probes."""
    out = []
    for g in cap["groups"]:
        s = np.array(g["start"], dtype=np.float32)
        e = np.array(g["end"], dtype=np.float32)
        n = int(g.get("count", 20))
        R = rot_z(g.get("yaw_deg", 0.0))
        for k in range(n):
            p = s + (e - s) * (np.float32(k) / np.float32(n))
            out.append(("probes", g["name"], k, p.astype(np.float32), R))
    for k, p in enumerate(cap.get("held_out", [])):
        out.append(("held-out", "held-out", k, np.array(p, dtype=np.float32), np.eye(3, dtype=np.float32)))
    return out


# --------------------------------------------------------------------------------------------
# Our lat-long camera (conventions.md §3-4)


def latlong_dir(px, py, width, height):
    """Probe-frame unit directions of continuous pixel coordinates: u = px/W, v = py/H,
    phi = pi - 2 pi u, theta = pi v."""
    u = px / width
    v = py / height
    phi = math.pi - 2 * math.pi * u
    theta = math.pi * v
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def in_missing_cone(d, alpha):
    """theta > pi - alpha, theta = acos(clamp(z)) of a probe-frame direction."""
    if alpha <= 0:
        return np.zeros(d.shape[:-1], dtype=bool)
    return np.arccos(np.clip(d[..., 2], -1, 1)) > math.pi - alpha


def strata_offsets(s, spp):
    """Sub-pixel stratum (col, row) and grid size of sample s: a sqrt(spp) grid visited in
    serpentine order when spp is a perfect square (as sslf-sim), else None."""
    m = math.isqrt(spp)
    if m * m != spp:
        return None
    row = s // m
    col = np.where(row % 2 == 0, s % m, m - 1 - s % m)
    return col, row, m


# --------------------------------------------------------------------------------------------
# Mitsuba


def import_mitsuba(threads=None):
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for cand in ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
                     "/usr/lib/llvm-19/lib/libLLVM.so"):
            if os.path.exists(cand):
                os.environ["DRJIT_LIBLLVM_PATH"] = cand
                break
    import drjit as dr
    import mitsuba as mi
    mi.set_variant(MI_VARIANT)
    if threads:
        dr.set_thread_count(threads)
    return mi, dr


def write_ply(path, V, F):
    V = np.ascontiguousarray(V, dtype="<f4")
    hdr = ("ply\nformat binary_little_endian 1.0\n"
           f"element vertex {len(V)}\nproperty float x\nproperty float y\nproperty float z\n"
           f"element face {len(F)}\nproperty list uchar uint vertex_indices\nend_header\n").encode()
    faces = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<u4", (3,))])
    faces["n"] = 3
    faces["i"] = F
    with open(path, "wb") as f:
        f.write(hdr + V.tobytes() + faces.tobytes())


def build_mitsuba_scene(mi, V, F, tri_mat, tmpdir):
    """One Mitsuba shape per distinct material, flat face normals from our winding.
    Returns the scene and, per shape id, whether it emits."""
    groups = {}
    for k, m in enumerate(tri_mat):
        key = json.dumps(m, sort_keys=True)
        groups.setdefault(key, (m, []))[1].append(k)
    d = {"type": "scene"}
    emits = {}
    for g, (key, (m, ks)) in enumerate(sorted(groups.items())):
        tris = F[ks]
        used, inv = np.unique(tris.ravel(), return_inverse=True)
        path = os.path.join(tmpdir, f"m{g}.ply")
        write_ply(path, V[used], inv.reshape(-1, 3))
        sid = f"m{g}"
        shape = {
            "type": "ply",
            "filename": path,
            "face_normals": True,  # shading normal = geometric normal of our winding
            "bsdf": {"type": "twosided",  # our Lambertian reflects on both sides
                     "bsdf": {"type": "diffuse",
                              "reflectance": {"type": "rgb", "value": [float(x) for x in m["albedo"]]}}},
        }
        le = [float(x) for x in m.get("emission", [0, 0, 0])]
        if max(le) > 0:
            # Mitsuba's area emitter is one-sided: it emits on the side its normal faces,
            # which is our front side (counter-clockwise winding).
            shape["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": le}}
        emits[sid] = max(le) > 0
        d[sid] = shape
    return mi.load_dict(d), emits


# --------------------------------------------------------------------------------------------
# Rendering one probe


def render_probe(mi, dr, scene, integrator, position, R, width, height, cone, spp, seed, key):
    """Mean radiance per pixel (H, W, 3) f32, per-pixel standard error (H, W, 3), valid
    mask (H, W), with the simulator's sampling and noise estimate (sidecar.md)."""
    jj, ii = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    centre_dir = latlong_dir(ii + 0.5, jj + 0.5, width, height)
    valid = ~in_missing_cone(centre_dir, cone)
    pix_i, pix_j = ii[valid], jj[valid]
    cdir = centre_dir[valid]
    n_pix = len(pix_i)
    strata = strata_offsets(0, spp)
    chunk = max(2, (WAVEFRONT // max(n_pix, 1)) // 2 * 2)
    sum_ = np.zeros((n_pix, 3))
    sum2 = np.zeros((n_pix, 3))
    dsum = np.zeros((n_pix, 3))
    sampler = mi.load_dict({"type": "independent"})
    origin = mi.Point3f(*[float(x) for x in position])
    for n_pass, s0 in enumerate(range(0, spp, chunk)):
        s = np.arange(s0, min(spp, s0 + chunk))
        S = len(s)
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, key & 0xFFFFFFFF, key >> 32, n_pass])))
        jx = rng.random((n_pix, S))
        jy = rng.random((n_pix, S))
        st = strata_offsets(s, spp)
        if st is not None:
            col, row, m = st
            fx, fy = (col + jx) / m, (row + jy) / m
        else:
            fx, fy = jx, jy
        d = latlong_dir(pix_i[:, None] + fx, pix_j[:, None] + fy, width, height)
        # A sample whose direction falls in the missing cone takes the pixel centre's ray.
        bad = in_missing_cone(d, cone)
        if bad.any():
            d[bad] = np.broadcast_to(cdir[:, None, :], d.shape)[bad]
        dw = d.reshape(-1, 3).astype(np.float32) @ R.T  # world = R . probe
        dw /= np.linalg.norm(dw, axis=1, keepdims=True)
        ray = mi.Ray3f(origin, mi.Vector3f(dw[:, 0], dw[:, 1], dw[:, 2]))
        sampler.seed(int(zlib.crc32(np.array([seed, key & 0xFFFFFFFF, key >> 32, n_pass], np.uint64).tobytes())),
                      len(dw))
        L, _, _ = integrator.sample(scene, sampler, ray)
        x = np.array(L, dtype=np.float64).T.reshape(n_pix, S, 3)
        x[~np.isfinite(x)] = 0.0
        sum_ += x.sum(axis=1)
        sum2 += (x * x).sum(axis=1)
        # Collapsed strata: pairs (2k, 2k+1); chunks start at even s, so pairs never straddle.
        dsum += ((x[:, 1::2] - x[:, 0:(S // 2) * 2:2]) ** 2).sum(axis=1)
        del x, L, ray
    n = float(spp)
    mean = sum_ / n
    if spp < 2:
        se = np.zeros_like(mean)
    elif strata is not None:
        se = np.sqrt(dsum / (2.0 * (spp // 2) * n))
    else:
        var = np.maximum(sum2 / n - mean * mean, 0) * n / (n - 1)
        se = np.sqrt(var / n)
    img = np.zeros((height, width, 3), dtype=np.float32)
    sig = np.zeros((height, width, 3), dtype=np.float32)
    img[pix_j, pix_i] = mean
    sig[pix_j, pix_i] = se
    return img, sig, valid


# --------------------------------------------------------------------------------------------
# Output


def write_exr(path, img, half=False):
    """RGB scanline EXR, ZIP compression, rows top first; 32-bit float like the simulator,
    or half float with --half. Written atomically."""
    import OpenEXR
    data = np.ascontiguousarray(img.astype(np.float16 if half else np.float32))
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    tmp = path + ".tmp"
    with OpenEXR.File(header, {"RGB": data}) as f:
        f.write(tmp)
    os.replace(tmp, path)


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=2, ensure_ascii=False)
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", help="sslf scene file (format-spec/scene.md)")
    ap.add_argument("-o", "--out", required=True, help="output folder (probes/, held-out/)")
    ap.add_argument("--spp", type=int, help="stage-probe samples per pixel (default: the scene's render.spp)")
    ap.add_argument("--held-out-spp", type=int, help="held-out samples per pixel (default: --spp)")
    ap.add_argument("--seed", type=int, help="seed (default: the scene's render.seed)")
    ap.add_argument("--half", action="store_true", help="write half-float EXR (smaller files)")
    ap.add_argument("--threads", type=int, help="Dr.Jit worker threads (default: all cores)")
    ap.add_argument("--sigma-dir", help="also write each image's per-pixel standard error here (EXR)")
    ap.add_argument("--only", choices=["probes", "held-out"], help="render one set only")
    args = ap.parse_args(argv)

    t_start = time.time()
    sc = load_scene_file(args.scene)
    cap = sc["capture"]
    pf = cap.get("probes", {})
    proj = pf.get("projection", "lat-long")
    if proj != "lat-long":
        raise SceneError(f"projection {proj!r}: only lat-long is implemented in this judge")
    width, height = int(pf.get("width", 64)), int(pf.get("height", 32))
    cone = float(np.float32(math.radians(pf.get("missing_cone_deg", 0.0))))
    for k in ("brackets", "slabs", "ilf_planes", "object_views"):
        if cap.get(k):
            print(f"note: capture.{k} is not rendered by this judge", file=sys.stderr)
    rset = sc.get("render", {})
    spp = args.spp or int(rset.get("spp", 16))
    spp_held = args.held_out_spp or spp
    seed = args.seed if args.seed is not None else int(rset.get("seed", 0))

    V, F, tri_mat = scene_geometry(sc, args.scene)
    effects = effect_plan(sc, V, F, tri_mat)
    K = effects["bounces"]
    mi, dr = import_mitsuba(args.threads)
    max_depth = K + 1  # Mitsuba counts path vertices: 1 = emitters seen directly, 2 = one reflection
    effects["reasons"].append(
        f"renderer: Mitsuba {mi.__version__} ({MI_VARIANT}), integrator path, max_depth = bounces + 1 = "
        f"{max_depth}, rr_depth = {RR_DEPTH} (no Russian roulette), emitter and BSDF sampling with MIS")
    print("effects: bounces", K, "| max_depth", max_depth)
    for r in effects["reasons"]:
        print("  -", r)
    integrator = mi.load_dict({"type": "path", "max_depth": max_depth, "rr_depth": RR_DEPTH,
                               "hide_emitters": False})
    with tempfile.TemporaryDirectory() as tmp:
        scene, _ = build_mitsuba_scene(mi, V, F, tri_mat, tmp)

    probes = capture_probes(cap)
    units = sc.get("units", "m")
    for set_name, kind, set_spp in (("probes", "probes", spp), ("held-out", "held-out-probes", spp_held)):
        members = [p for p in probes if p[0] == set_name]
        if not members or (args.only and args.only != set_name):
            continue
        out_dir = os.path.join(args.out, set_name)
        os.makedirs(out_dir, exist_ok=True)
        if args.sigma_dir:
            os.makedirs(os.path.join(args.sigma_dir, set_name), exist_ok=True)
        sidecar = {
            "format": SIDECAR_FORMAT, "version": 1, "kind": kind, "name": set_name,
            "scene": args.scene, "units": units, "seed": seed, "spp": set_spp,
            "effects": effects, "projection": proj, "width": width, "height": height,
            "missing_cone": f32(cone), "images": [],
        }
        t0 = time.time()
        for (_, group, index, pos, R) in members:
            key = fnv1a(f"{set_name}/{group}/{index}")
            img, sig, valid = render_probe(mi, dr, scene, integrator, pos, R, width, height, cone,
                                           set_spp, seed, key)
            file = f"{group}_{index:02d}.exr" if set_name == "probes" else f"held_{index:02d}.exr"
            write_exr(os.path.join(out_dir, file), img, args.half)
            if args.sigma_dir:
                write_exr(os.path.join(args.sigma_dir, set_name, file), sig, False)
            nv = int(valid.sum())
            noise_rms = math.sqrt(float((sig[valid].astype(np.float64) ** 2).sum()) / (3 * nv)) if nv else 0.0
            stored = img.astype(np.float16) if args.half else img  # the mean of what the file holds
            mean = stored[valid].astype(np.float64).mean(axis=0) if nv else np.zeros(3)
            sidecar["images"].append({
                "file": file,
                "position": [f32(x) for x in pos],
                "rotation": [f32(x) for x in R.ravel()],
                "group": group, "index": index,
                "noise_rms": f32(noise_rms),
                "mean": [f32(x) for x in mean],
            })
            print(f"{set_name}/{file}: mean {mean[0]:.5f} {mean[1]:.5f} {mean[2]:.5f}  noise_rms {noise_rms:.5f}",
                  flush=True)
        write_json(os.path.join(out_dir, "sidecar.json"), sidecar)
        print(f"{set_name}: {len(members)} images at {set_spp} spp in {time.time() - t0:.1f} s")
    print(f"total {time.time() - t_start:.1f} s")


if __name__ == "__main__":
    try:
        main()
    except SceneError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
