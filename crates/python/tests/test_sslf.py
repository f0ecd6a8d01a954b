"""The `sslf` Python module against the CLI's view of the sample and against itself."""

import gc
import threading

import numpy as np
import pytest

import sslf


def section(info, kind):
    (s,) = [s for s in info["sections"] if s["kind"] == kind]
    return s


def raw_section(path, info, kind, dtype):
    """A mesh section read straight from the file's bytes at the offset the CLI reports."""
    s = section(info, kind)
    assert s["codec"] == "raw" and not s["shuffle"]
    shape = (s["rows"], s["components"]) if s["components"] > 1 else (s["rows"],)
    count = int(np.prod(shape))
    return np.fromfile(path, dtype=dtype, count=count, offset=s["offset"]).reshape(shape)


# -- counts and metadata: the module's against `sslf info --json` --------------------------


def test_counts_and_metadata_match_the_cli(sample, cli_info):
    c = cli_info["counts"]
    assert sample.vertex_count == c["vertices"]
    assert sample.triangle_count == c["triangles"]
    assert sample.probe_count == c["probes"]
    assert sample.table_count == c["tables"]
    assert sample.light_triangle_count == c["light_source_triangles"]
    assert sample.format_version == cli_info["format_version"]
    # The same metadata, but for d, which the CLI prints as an f64 and the module as an f32.
    mine, cli = dict(sample.metadata), dict(cli_info["metadata"])
    mine_rec, rec = mine.pop("reconstruction"), cli.pop("reconstruction")
    assert mine == cli
    assert mine_rec["idw_k"] == rec["idw_k"]
    assert np.float32(mine_rec["idw_max_distance"]) == np.float32(rec["idw_max_distance"])
    assert sample.k == rec["idw_k"]
    assert sample.max_distance == pytest.approx(rec["idw_max_distance"], rel=1e-7)


# -- the mesh: read-only views on the file --------------------------------------------------

MESH = [
    ("positions", "mesh.positions", np.float32, 3),
    ("normals", "mesh.normals", np.float32, 3),
    ("triangles", "mesh.triangles", np.uint32, 3),
    ("triangle_flags", "mesh.triangle_flags", np.uint8, 1),
]


@pytest.mark.parametrize("name,kind,dtype,width", MESH)
def test_mesh_arrays_are_the_files_bytes(sample, sample_path, cli_info, name, kind, dtype, width):
    a = getattr(sample, name)
    assert a.dtype == dtype
    rows = sample.vertex_count if kind in ("mesh.positions", "mesh.normals") else sample.triangle_count
    assert a.shape == ((rows, width) if width > 1 else (rows,))
    assert a.flags.c_contiguous
    np.testing.assert_array_equal(a, raw_section(sample_path, cli_info, kind, dtype))


@pytest.mark.parametrize("name", [m[0] for m in MESH])
def test_mesh_arrays_are_read_only_views_without_a_copy(sample, name):
    a = getattr(sample, name)
    b = getattr(sample, name)
    assert not a.flags.writeable
    assert not a.flags.owndata
    assert a.base is sample
    # Two calls give two views of the same memory: nothing was copied.
    assert a.ctypes.data == b.ctypes.data
    assert np.shares_memory(a, b)
    assert sample.mesh_in_mapping[name]
    with pytest.raises(ValueError):
        a[0] = 0
    with pytest.raises(ValueError):
        a.flags.writeable = True


def test_a_view_keeps_the_file_alive(sample_path):
    f = sslf.open(str(sample_path))
    expect = np.array(f.positions)  # a copy, to compare with
    p = f.positions
    del f
    gc.collect()
    assert isinstance(p.base, sslf.File)
    np.testing.assert_array_equal(p, expect)
    p.base.probe_image(0)  # the file is still usable through its view


# -- probes -----------------------------------------------------------------------------


def test_probe_records_and_images(sample):
    pos = sample.probe_positions()
    assert pos.shape == (sample.probe_count, 3) and pos.dtype == np.float32
    for i in [0, sample.probe_count // 2, sample.probe_count - 1]:
        rec = sample.probe(i)
        np.testing.assert_array_equal(np.float32(rec["position"]), pos[i])
        r = np.array(rec["rotation"])
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-5)
        img = sample.probe_image(i)
        assert img.shape == (rec["height"], rec["width"], 3)
        assert img.dtype == np.float32 and img.flags.writeable and img.flags.owndata
        assert np.isfinite(img).all() and (img >= 0).all() and img.max() > 0
    # Images differ from probe to probe.
    assert not np.array_equal(sample.probe_image(0), sample.probe_image(sample.probe_count - 1))


def test_nearest_probes_match_a_brute_force_knn(sample):
    pos = sample.probe_positions().astype(np.float64)
    rng = np.random.default_rng(1)
    lo, hi = sample.positions.min(0), sample.positions.max(0)
    pts = (lo + (hi - lo) * rng.uniform(0.05, 0.95, size=(200, 3))).astype(np.float32)
    k = 5
    probe, dist, count = sample.nearest_probes(pts, k=k)
    assert probe.shape == (200, k) and probe.dtype == np.uint32
    assert dist.shape == (200, k) and dist.dtype == np.float32
    assert (count == k).all()
    d = np.linalg.norm(pts[:, None, :].astype(np.float64) - pos[None], axis=2)
    want = np.sort(d, axis=1)[:, :k]
    np.testing.assert_allclose(dist, want, rtol=1e-5, atol=1e-6)
    # The returned probes are at the returned distances.
    got = np.take_along_axis(d, probe.astype(np.int64), axis=1)
    np.testing.assert_allclose(got, dist, rtol=1e-5, atol=1e-6)
    # Within a distance: rows padded with 0xFFFFFFFF and inf past `count`.
    r = float(np.median(want[:, 2]))
    probe, dist, count = sample.nearest_probes(pts, k=k, max_distance=r)
    np.testing.assert_array_equal(count, np.minimum((d <= r).sum(axis=1), k))
    for i in range(len(pts)):
        assert (probe[i, count[i]:] == 0xFFFFFFFF).all()
        assert np.isinf(dist[i, count[i]:]).all()
    # The default k is the file's.
    assert sample.nearest_probes(pts[:3])[0].shape == (3, sample.k)


# -- radiance: batched against single, and the sources --------------------------------------


def queries(sample, n=64, seed=2):
    rng = np.random.default_rng(seed)
    lo, hi = sample.positions.min(0), sample.positions.max(0)
    origin = (lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    w = rng.uniform(0.05, 1.0, size=(n, 3))
    w = (w / w.sum(axis=1, keepdims=True)).astype(np.float32)
    tri = rng.integers(0, sample.triangle_count, size=n).astype(np.uint32)
    return origin, d, w, tri


def assert_batch_is_singles(batch, single_calls):
    rgb, src = batch
    assert rgb.dtype == np.float32 and src.dtype == np.uint8
    for i, call in enumerate(single_calls):
        r1, s1 = call()
        assert r1.shape == (1, 3)
        np.testing.assert_array_equal(r1[0], rgb[i])  # to the bit
        assert s1[0] == src[i]


def test_ray_radiance_batched_is_single_and_sees_the_room(sample):
    o, d, _, _ = queries(sample)
    rgb, src = sample.ray_radiance(o, d)
    assert rgb.shape == (len(o), 3)
    assert np.isfinite(rgb).all() and (rgb >= 0).all()
    assert set(np.unique(src)) <= {sslf.SOURCE_NONE, sslf.SOURCE_LIGHT, sslf.SOURCE_PROBES, sslf.SOURCE_LEAVING}
    # Inside the room most rays see surfaces lit through the probes.
    assert (src == sslf.SOURCE_PROBES).mean() > 0.5 and rgb.max() > 0
    assert_batch_is_singles((rgb, src), [lambda i=i: sample.ray_radiance(o[i], d[i]) for i in range(len(o))])
    # skip_lights never adds light.
    rgb_s, _ = sample.ray_radiance(o, d, skip_lights=True)
    assert (rgb_s <= rgb).all()


def test_hit_radiance_batched_is_single(sample):
    o, _, w, tri = queries(sample, seed=3)
    batch = sample.hit_radiance(o, tri, w)
    assert np.isfinite(batch[0]).all()
    assert (batch[1] != sslf.SOURCE_NONE).any()
    assert_batch_is_singles(batch, [lambda i=i: sample.hit_radiance(o[i], tri[i : i + 1], w[i]) for i in range(len(o))])


def light_triangles(sample):
    return np.nonzero(sample.triangle_flags & 1)[0].astype(np.uint32)


def test_surface_and_vertex_radiance_come_from_the_light_sources(sample):
    lights = light_triangles(sample)
    assert len(lights) == sample.light_triangle_count
    verts = np.unique(sample.triangles[lights])
    n = sample.normals
    rgb, src = sample.vertex_radiance(np.arange(sample.vertex_count), n)
    # The table vertices are those of the light-source triangles; the rest have no table.
    np.testing.assert_array_equal(np.nonzero(src == sslf.SOURCE_LIGHT)[0], verts)
    assert len(verts) == sample.table_count
    assert (rgb[verts] > 0).all() and (rgb[src == sslf.SOURCE_NONE] == 0).all()
    assert_batch_is_singles((rgb, src), [lambda i=i: sample.vertex_radiance([i], n[i]) for i in range(sample.vertex_count)])

    o, d, w, _ = queries(sample, n=32, seed=4)
    tri = np.resize(lights, 32)
    rgb, src = sample.surface_radiance(tri, w, n[sample.triangles[tri, 0]])
    assert (src == sslf.SOURCE_LIGHT).all() and (rgb > 0).all()
    assert_batch_is_singles((rgb, src), [lambda i=i: sample.surface_radiance([tri[i]], w[i], n[sample.triangles[tri[i], 0]]) for i in range(32)])
    # A triangle that is not a light source has no surface radiance.
    others = np.setdiff1d(np.arange(sample.triangle_count, dtype=np.uint32), lights)[:5]
    rgb, src = sample.surface_radiance(others, w[:5], d[:5])
    assert (src == sslf.SOURCE_NONE).all() and (rgb == 0).all()


def test_threads_share_one_file(sample):
    o, d, _, _ = queries(sample, n=256, seed=5)
    want = sample.ray_radiance(o, d)[0]
    got = [None] * 4

    def run(j):
        got[j] = sample.ray_radiance(o, d)[0]

    ts = [threading.Thread(target=run, args=(j,)) for j in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for g in got:
        np.testing.assert_array_equal(g, want)


# -- errors name what is wrong ------------------------------------------------------------


def test_errors(sample, tmp_path):
    missing = tmp_path / "missing.sslf"
    with pytest.raises(OSError, match="missing.sslf"):
        sslf.open(str(missing))
    junk = tmp_path / "junk.sslf"
    junk.write_bytes(b"not a container" * 100)
    with pytest.raises(sslf.Error):
        sslf.open(str(junk))
    with pytest.raises(IndexError, match=f"no probe {sample.probe_count}"):
        sample.probe_image(sample.probe_count)
    with pytest.raises(IndexError, match="probe"):
        sample.probe(10**6)
    o, d, _, _ = queries(sample, n=4)
    with pytest.raises(ValueError, match="`dir` has 3 rows, `origin` has 4"):
        sample.ray_radiance(o, d[:3])
    with pytest.raises(ValueError, match="`origin` must have shape"):
        sample.ray_radiance(o[:, :2], d)
    with pytest.raises(ValueError, match="max distance"):
        sample.nearest_probes(o, k=2, max_distance=0.0)
    with pytest.raises(ValueError, match="k = 0"):
        sample.nearest_probes(o, k=0)


def test_a_truncated_file_is_an_error_not_a_crash(sample_path, tmp_path):
    data = sample_path.read_bytes()
    cut = tmp_path / "cut.sslf"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(sslf.Error):
        sslf.open(str(cut))


# -- two-plane probes (format 1.1): the module against the independent reader ----------------


def _frozen_reader():
    """format-spec/tools/sslf_read.py: the spec's own pure-Python reader, written apart from
    the Rust crates."""
    import importlib.util
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[3]
    spec = importlib.util.spec_from_file_location("sslf_read", root / "format-spec/tools/sslf_read.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return root / "format-spec/samples/v1.1/tiny-two-plane.sslf", module


def test_two_plane_window_and_image_match_the_independent_reader():
    path, reader = _frozen_reader()
    s = reader.Sslf(path.read_bytes())
    layout = s.rows(0x0303)  # per probe: projection code, width, height, flags
    windows = s.rows(0x0307)
    scales = s.rows(0x0304)
    offsets = [o[0] for o in s.rows(0x0305)]
    pixels = s.rows(0x0306)
    lf = sslf.open(str(path))
    assert lf.probe_count == len(layout)
    two_plane = [i for i, row in enumerate(layout) if row[0] == 5]
    assert two_plane == [2], layout
    for i, (code, w, h, _) in enumerate(layout):
        rec = lf.probe(i)
        assert (rec["projection"], rec["width"], rec["height"]) == (code, w, h)
        if code == 5:
            np.testing.assert_array_equal(np.float32(rec["window"]).ravel(), np.float32(windows[i]))
        else:
            assert "window" not in rec
        # The image, decoded by the module, equals the stored pixels times the probe's scale.
        img = lf.probe_image(i)
        want = np.float32(pixels[offsets[i] : offsets[i] + w * h]) * np.float32(scales[i][0])
        np.testing.assert_allclose(img.reshape(-1, 3), want, rtol=1e-6)
