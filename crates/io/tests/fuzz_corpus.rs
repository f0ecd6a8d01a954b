//! Replays every fuzz corpus and crash file of this crate's targets (`fuzz/corpus/<target>/`,
//! `fuzz/artifacts/<target>/`) through its entry point in `sslf_io::fuzzing` on stable, so CI
//! runs what the fuzzer found; checks every folder there belongs to a target of this crate
//! or the container's; and (ignored, run by hand) writes the seed files of the corpus.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::path::PathBuf;

use sslf_io::fuzzing::{TARGETS, corpus_files, run_target};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

thread_local! {
    /// The message of the last panic on this thread, caught or not.
    static PANIC: Cell<Option<String>> = const { Cell::new(None) };
}

#[test]
fn every_corpus_and_artifact_file_runs_without_panicking() {
    // A panic a reader catches (a third-party decoder's, turned into an error) still fails
    // the file, as libFuzzer's panic hook makes it fail the fuzzer.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANIC.with(|p| p.set(Some(info.to_string())));
        default_hook(info);
    }));
    let mut ran: BTreeMap<&str, usize> = BTreeMap::new();
    for area in ["corpus", "artifacts"] {
        for name in TARGETS {
            for path in corpus_files(&root().join(area).join(name)) {
                let data = std::fs::read(&path).unwrap();
                PANIC.with(|p| p.set(None));
                assert!(run_target(name, &data), "no fuzz target {name}");
                if let Some(msg) = PANIC.with(|p| p.take()) {
                    panic!("{}: panicked (caught): {msg}", path.display());
                }
                *ran.entry(name).or_default() += 1;
            }
        }
    }
    // Every target has its seeds (at least 5 each); fewer means the corpus went missing.
    for name in TARGETS {
        let n = ran.get(name).copied().unwrap_or(0);
        assert!(
            n >= 5,
            "only {n} corpus files for {name} under {}",
            root().display()
        );
    }
}

#[test]
fn every_corpus_folder_belongs_to_a_target_with_a_fuzz_target_file() {
    // The converter's manifest target is replayed by sslf-convert-probes's own test (this
    // crate is below it and cannot name it).
    let ours: Vec<&str> = TARGETS
        .iter()
        .chain(&sslf_container::fuzzing::TARGETS)
        .chain(&["manifest"])
        .copied()
        .collect();
    for area in ["corpus", "artifacts"] {
        let Ok(entries) = std::fs::read_dir(root().join(area)) else {
            continue;
        };
        for e in entries {
            let e = e.unwrap();
            if e.path().is_dir() {
                let name = e.file_name().into_string().unwrap();
                assert!(
                    ours.contains(&name.as_str()),
                    "fuzz/{area}/{name} is no fuzz target's (a replay would skip it)"
                );
            }
        }
    }
    for name in ours {
        let target = root().join("fuzz_targets").join(format!("{name}.rs"));
        assert!(target.is_file(), "no {}", target.display());
    }
    assert!(!run_target("open_and_read", b""), "a container target");
}

/// The LIF seeds are what their names say: the valid ones decode (so the fuzzer starts from
/// reads that succeed and reach the round trip), the broken ones are refused for their fault.
#[test]
fn the_lif_seeds_decode_or_are_refused_as_named() {
    let dir = root().join("corpus/lif");
    let read = |name: &str| {
        let data = std::fs::read(dir.join(format!("seed-{name}"))).unwrap();
        sslf_io::lif::decode_lif(&data, &sslf_io::fuzzing::fuzz_limits())
    };
    for (name, slabs) in [
        ("one-slab", 1),
        ("two-slabs", 2),
        ("uv-at-infinity", 1),
        ("lightpack-style", 1),
        ("padded-header", 1),
    ] {
        let lif = read(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(lif.slabs.len(), slabs, "{name}");
    }
    assert_eq!(
        read("uv-at-infinity").unwrap().slabs[0].geometry_uv[0][3],
        0.0
    );
    for (name, why) in [
        ("no-endheader", "before endheader"),
        (
            "vq-compression",
            "VQ-compressed light fields are not supported",
        ),
        ("vq-segment", "VQ-compressed light fields are not supported"),
        ("size-mismatch", "channel size 215 does not match"),
        ("offset-past-end", "is past the end of the data"),
        ("zero-samples", "a sample count of zero"),
        ("huge-samples", "overflows 64 bits"),
        ("many-images", "Limits::max_count"),
        ("nan-corner", "x = NaN is not a finite number"),
        ("duplicated-keyword", "duplicated keyword 'samples_st'"),
        ("unknown-keyword", "unknown keyword 'exposure'"),
        ("both-at-infinity", "both planes at infinity"),
        ("31-slabs", "more than 30 slab segments"),
        ("one-slab-truncated", "no \\0 ends the header"),
    ] {
        let e = read(name).unwrap_err().to_string();
        assert!(e.contains(why), "{name}: {e}");
    }
}

// ---- The seed corpus ----

/// Writes the seed files `fuzz/corpus/<target>/seed-*`: small valid inputs from the samples
/// and the writers of this crate, and damaged variants of them. Run by hand after a format
/// changes: `cargo test -p sslf-io --test fuzz_corpus -- --ignored`.
#[test]
#[ignore = "writes the seed files of fuzz/corpus; run by hand"]
fn write_seed_corpus() {
    let samples = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../samples");
    let tmp = tempfile::tempdir().unwrap();
    let seed = |target: &str, name: &str, data: &[u8]| {
        let dir = root().join("corpus").join(target);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("seed-{name}")), data).unwrap();
    };
    let damaged = |target: &str, name: &str, data: &[u8]| {
        seed(
            target,
            &format!("{name}-truncated"),
            &data[..data.len() / 2],
        );
        let mut flipped = data.to_vec();
        for k in (flipped.len() / 4..flipped.len()).step_by(flipped.len() / 5 + 1) {
            flipped[k] ^= 0x55;
        }
        seed(target, &format!("{name}-flipped"), &flipped);
    };

    // OpenEXR: this crate's writer, and the exr crate's with every compression.
    let p = tmp.path().join("a.exr");
    let px: Vec<[f32; 3]> = (0..12).map(|k| [k as f32 * 0.5, 1e-3, 3e4]).collect();
    sslf_io::hdr::write_exr(&p, 4, 3, &px).unwrap();
    let zip = std::fs::read(&p).unwrap();
    seed("exr", "zip16-4x3", &zip);
    damaged("exr", "zip16-4x3", &zip);
    {
        use exr::prelude::*;
        let encode = |compression: Compression, blocks: Blocks, half: bool| -> Vec<u8> {
            let mut out = std::io::Cursor::new(Vec::new());
            let size = (9, 5);
            let value = |x: usize, y: usize| (x as f32 * 0.25, y as f32 * 2.0, 0.5);
            let encoding = Encoding {
                compression,
                blocks,
                line_order: LineOrder::Increasing,
            };
            if half {
                let ch = SpecificChannels::rgba(|Vec2(x, y)| {
                    let (r, g, b) = value(x, y);
                    (
                        f16::from_f32(r),
                        f16::from_f32(g),
                        f16::from_f32(b),
                        f16::ONE,
                    )
                });
                let layer = Layer::new(size, LayerAttributes::default(), encoding, ch);
                Image::from_layer(layer)
                    .write()
                    .to_buffered(&mut out)
                    .unwrap();
            } else {
                let ch = SpecificChannels::rgb(|Vec2(x, y)| value(x, y));
                let layer = Layer::new(size, LayerAttributes::default(), encoding, ch);
                Image::from_layer(layer)
                    .write()
                    .to_buffered(&mut out)
                    .unwrap();
            }
            out.into_inner()
        };
        for (name, c) in [
            ("none", Compression::Uncompressed),
            ("rle", Compression::RLE),
            ("zip1", Compression::ZIP1),
            ("piz", Compression::PIZ),
            ("pxr24", Compression::PXR24),
            ("b44", Compression::B44),
        ] {
            seed(
                "exr",
                &format!("{name}-f32"),
                &encode(c, Blocks::ScanLines, false),
            );
            seed(
                "exr",
                &format!("{name}-f16"),
                &encode(c, Blocks::ScanLines, true),
            );
        }
        let tiled = encode(Compression::ZIP16, Blocks::Tiles(Vec2(4, 4)), true);
        seed("exr", "tiled-zip16-f16", &tiled);
        damaged("exr", "tiled-zip16-f16", &tiled);
        let piz = encode(Compression::PIZ, Blocks::ScanLines, true);
        damaged("exr", "piz-f16", &piz);
    }

    // Radiance RGBE: flat, run-length encoded, damaged, oversized.
    let p = tmp.path().join("a.hdr");
    let px: Vec<[f32; 3]> = (0..20).map(|k| [0.1 + k as f32, 2.0, 0.0]).collect();
    sslf_io::hdr::write_radiance_hdr(&p, 5, 4, &px).unwrap();
    let flat = std::fs::read(&p).unwrap();
    seed("radiance_hdr", "flat-5x4", &flat);
    damaged("radiance_hdr", "flat-5x4", &flat);
    let mut rle = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\nEXPOSURE=1\n\n-Y 2 +X 12\n".to_vec();
    for _ in 0..2 {
        rle.extend_from_slice(&[2, 2, 0, 12]);
        // Per channel: a run of 8, then 4 literals.
        for v in [128u8, 64, 0, 129] {
            rle.extend_from_slice(&[128 + 8, v, 4, v, v / 2, v / 3, v / 4]);
        }
    }
    seed("radiance_hdr", "rle-12x2", &rle);
    damaged("radiance_hdr", "rle-12x2", &rle);
    for (name, head) in [
        ("huge", "-Y 65536 +X 65536"),
        ("flipped-axes", "+Y 2 -X 12"),
        ("zero", "-Y 0 +X 12"),
    ] {
        let mut d = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n{head}\n").into_bytes();
        d.extend_from_slice(&rle[rle.len() - 32..]);
        seed("radiance_hdr", name, &d);
    }

    // PPM.
    let p = tmp.path().join("a.ppm");
    let px: Vec<[u8; 3]> = (0..6u8).map(|k| [k, 255 - k, 7]).collect();
    sslf_io::ldr::write_ppm(&p, 3, 2, &px).unwrap();
    let ppm = std::fs::read(&p).unwrap();
    seed("ppm", "3x2", &ppm);
    damaged("ppm", "3x2", &ppm);
    seed(
        "ppm",
        "comments",
        b"P6\n# a comment\n2 # width\n1\n255\n\x01\x02\x03\x04\x05\x06",
    );
    seed("ppm", "huge", b"P6 99999 99999 255\n\x01\x02\x03");
    seed("ppm", "pgm", b"P5\n2 1\n255\n\x00\xff");
    seed(
        "ppm",
        "maxval-65535",
        b"P6\n1 1\n65535\n\x00\x01\x02\x03\x04\x05",
    );

    // OBJ: the sample meshes, faces of every form, damaged.
    for (name, file) in [
        ("room", "room/room.obj"),
        ("panel", "battery/panel/mesh.obj"),
        ("open-box", "battery/open-box/mesh.obj"),
    ] {
        let d = std::fs::read(samples.join(file)).unwrap();
        seed("obj", name, &d);
        damaged("obj", name, &d);
    }
    let obj = "mtllib a.mtl\no floor\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl floor\n\
               f 1 2 3 4\no lamp\nv 0 0 1\nv 0 1 1\nv 1 0 1\nusemtl lamp\nf 5 6 7\n";
    seed("obj", "mtllib", obj.as_bytes());
    seed(
        "obj",
        "face-forms",
        b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\nv -0.5 0.5 0\n\
          vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\ng hexagon\nf 1 2 3 4 5 6\n\
          g slashes\nf 1/1/1 2/2/1 3/3/1\nf 1//1 3//1 4//1\nf -3 -2 -1\nl 1 2 3\np 4\n",
    );
    seed("obj", "index-past-end", b"v 0 0 0\nv 1 0 0\nf 1 2 9\n");
    seed("obj", "no-vertices", b"o empty\nf 1 2 3\nusemtl nothing\n");
    seed(
        "obj",
        "mtllib-device",
        b"mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );

    // glTF: JSON with a buffer file, a data URI, binary; node cycles and second parents.
    let bin: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let doc = |nodes: &str, buffer: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
  "nodes":{nodes},
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"material":0}}]}}],
  "materials":[{{"name":"floor"}}],
  "buffers":[{buffer}],
  "bufferViews":[{{"buffer":0,"byteLength":36}}],
  "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
     "min":[0,0,0],"max":[1,1,0]}}]}}"#
        )
    };
    let file_buffer = r#"{"uri":"t.bin","byteLength":36}"#;
    let one_node = r#"[{"mesh":0,"translation":[0,2,0]}]"#;
    let gltf = doc(one_node, file_buffer);
    seed("gltf", "buffer-file", gltf.as_bytes());
    damaged("gltf", "buffer-file", gltf.as_bytes());
    let b64 = base64(&bin);
    let data_buffer =
        format!(r#"{{"uri":"data:application/octet-stream;base64,{b64}","byteLength":36}}"#);
    seed("gltf", "data-uri", doc(one_node, &data_buffer).as_bytes());
    seed(
        "gltf",
        "node-cycle",
        doc(r#"[{"mesh":0,"children":[0]}]"#, file_buffer).as_bytes(),
    );
    seed(
        "gltf",
        "second-parent",
        doc(
            r#"[{"children":[1,2]},{"children":[2]},{"mesh":0,"matrix":[1,0,0,0,0,1,0,0,0,0,-1,0,0,0,0,1]}]"#,
            file_buffer,
        )
        .as_bytes(),
    );
    let mut json = doc(one_node, r#"{"byteLength":36}"#).into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut glb = b"glTF".to_vec();
    for n in [2, total as u32, json.len() as u32] {
        glb.extend_from_slice(&n.to_le_bytes());
    }
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&bin);
    seed("gltf", "glb", &glb);
    damaged("gltf", "glb", &glb);
    // Indices (u16) and a sparse accessor, all in one data URI: 36 bytes of positions, then
    // 6 bytes of indices and 2 of padding, then 2 bytes of sparse index and 2 of padding,
    // then 12 bytes of sparse value.
    let mut buf = bin.clone();
    buf.extend_from_slice(&[0, 0, 1, 0, 2, 0, 0, 0, 1, 0, 0, 0]);
    buf.extend([0.0f32, 0.0, 1.0].iter().flat_map(|v| v.to_le_bytes()));
    let b64 = base64(&buf);
    let sparse = format!(
        r#"{{"asset":{{"version":"2.0"}},
  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
  "buffers":[{{"uri":"data:application/octet-stream;base64,{b64}","byteLength":{}}}],
  "bufferViews":[{{"buffer":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}},
    {{"buffer":0,"byteOffset":44,"byteLength":2}},{{"buffer":0,"byteOffset":48,"byteLength":12}}],
  "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
     "min":[0,0,0],"max":[1,1,1],
     "sparse":{{"count":1,"indices":{{"bufferView":2,"componentType":5123}},
       "values":{{"bufferView":3}}}}}},
    {{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        buf.len()
    );
    seed("gltf", "indices-sparse-no-scene", sparse.as_bytes());

    // Scene files: the samples with their meshes and images pointed at the companion files.
    for (k, entry) in [
        "room",
        "battery/panel",
        "battery/open-box",
        "battery/three-lamps",
        "battery/night-room",
        "battery/dense",
    ]
    .iter()
    .enumerate()
    {
        let text = std::fs::read_to_string(samples.join(entry).join("scene.json")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for m in v["meshes"].as_array_mut().unwrap() {
            m["path"] = "a.obj".into();
        }
        v["meshes"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"path": "t.gltf", "material": "floor"}));
        if v.get("default_material").is_none() {
            v["default_material"] = serde_json::json!({"albedo": [0.5, 0.5, 0.5]});
        }
        if v.get("environment").is_some() {
            v["environment"]["path"] = "held_00.exr".into();
        }
        if let Some(views) = v
            .pointer_mut("/capture/object_views")
            .and_then(|o| o.as_array_mut())
        {
            for o in views
                .iter_mut()
                .filter_map(|v| v["objects"].as_array_mut())
                .flatten()
            {
                o["mesh"]["path"] = "t.gltf".into();
            }
        }
        let name = entry.rsplit('/').next().unwrap();
        let out = serde_json::to_vec_pretty(&v).unwrap();
        seed("scene", name, &out);
        if k < 2 {
            damaged("scene", name, &out);
        }
    }
    seed(
        "scene",
        "huge-counts",
        br#"{"format":"sslf-scene","version":1,"meshes":[{"path":"a.obj"}],
  "default_material":{"albedo":[0.5,0.5,0.5]},"render":{"spp":4294967295},
  "capture":{"probes":{"width":8192,"height":8192},
    "groups":[{"name":"a","start":[0,0,0],"end":[1,0,0],"count":4294967295}],
    "slabs":[{"name":"s","uv_origin":[0,0,0],"uv_u":[1,0,0],"uv_v":[0,1,0],"n_u":65536,
      "n_v":65536,"st_origin":[0,0,1],"st_s":[1,0,0],"st_t":[0,1,0],"width":1,"height":1}]}}"#,
    );

    // Sidecars: the samples' held-out sets, their images the companion files.
    for (k, entry) in [
        "room",
        "battery/panel",
        "battery/open-box",
        "battery/three-lamps",
    ]
    .iter()
    .enumerate()
    {
        let path = samples.join(entry).join("reference/held-out/sidecar.json");
        let text = std::fs::read_to_string(path).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["width"] = 2.into();
        v["height"] = 1.into();
        let file = if k % 2 == 0 {
            "held_00.exr"
        } else {
            "held_00.hdr"
        };
        let images = v["images"].as_array_mut().unwrap();
        images.truncate(2);
        for im in images {
            im["file"] = file.into();
        }
        let name = entry.rsplit('/').next().unwrap();
        let out = serde_json::to_vec_pretty(&v).unwrap();
        seed("sidecar", name, &out);
        if k == 0 {
            damaged("sidecar", name, &out);
            v["width"] = 4294967295u32.into();
            v["height"] = 4294967295u32.into();
            seed("sidecar", "huge-size", &serde_json::to_vec(&v).unwrap());
            v["width"] = 1.into();
            v["height"] = 1.into();
            v["kind"] = "brackets".into();
            seed("sidecar", "brackets", &serde_json::to_vec(&v).unwrap());
            v["kind"] = "probes".into();
            v["images"][0]["file"] = "/dev/zero".into();
            seed("sidecar", "device-image", &serde_json::to_vec(&v).unwrap());
        }
    }

    // bundle.out: cameras registered and not, points with views, damaged and oversized.
    let bundle = "# Bundle file v0.3\n3 2\n500 -0.1 0.01\n1 0 0\n0 1 0\n0 0 1\n0 0 -2\n\
                  0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n600 0 0\n0 -1 0\n1 0 0\n0 0 1\n1 2 3\n\
                  0.5 0.25 -1\n255 128 0\n2 0 7 10.5 -3.25 2 9 1 2\n1 1 1\n10 20 30\n0\n";
    seed("bundle_out", "three-cameras", bundle.as_bytes());
    damaged("bundle_out", "three-cameras", bundle.as_bytes());
    seed("bundle_out", "empty-counts", b"0 0\n");
    seed(
        "bundle_out",
        "huge-cameras",
        b"# Bundle file v0.3\n4294967295 0\n",
    );
    seed(
        "bundle_out",
        "huge-points",
        b"# Bundle file v0.3\n0 18446744073709551615\n",
    );
    seed(
        "bundle_out",
        "view-count-overflow",
        b"0 1\n1 2 3\n255 0 0\n4611686018427387904\n",
    );
    seed("bundle_out", "other-version", b"# Bundle file v0.2\n0 0\n");

    // LIF light fields: this crate's writer (one slab; two slabs, rgb and rgba; a uv plane at
    // infinity), a lightpack-style header, damaged and hostile variants.
    use sslf_io::lif::{LifFile, LifFormat, LifSlab, write_lif};
    let slab = |id: u32, uv_w: f64, st_w: f64, uv: [u32; 2], st: [u32; 2], format: LifFormat| {
        let n = (uv[0] * uv[1] * st[0] * st[1]) as usize * format.bytes_per_sample();
        let quad =
            |z: f64, w: f64, r: f64| [[-r, -r, z, w], [r, -r, z, w], [r, r, z, w], [-r, r, z, w]];
        LifSlab {
            id,
            geometry_uv: quad(2.0, uv_w, 1.5),
            geometry_st: quad(-0.25, st_w, 0.5),
            samples_uv: uv,
            samples_st: st,
            format,
            pixels: (0..n).map(|k| (k * 37 % 256) as u8).collect(),
        }
    };
    let lif_bytes = |name: &str, lif: &LifFile| {
        let p = tmp.path().join(name);
        write_lif(&p, lif).unwrap();
        std::fs::read(&p).unwrap()
    };
    let one = lif_bytes(
        "one.lif",
        &LifFile {
            lightfield: 1,
            slabs: vec![slab(0, 1.0, 1.0, [3, 2], [4, 3], LifFormat::Rgb8)],
        },
    );
    seed("lif", "one-slab", &one);
    damaged("lif", "one-slab", &one);
    let two = lif_bytes(
        "two.lif",
        &LifFile {
            lightfield: 1,
            slabs: vec![
                slab(0, 1.0, 1.0, [2, 2], [3, 1], LifFormat::Rgb8),
                slab(5, 1.0, 1.0, [1, 3], [2, 2], LifFormat::Rgba8),
            ],
        },
    );
    seed("lif", "two-slabs", &two);
    damaged("lif", "two-slabs", &two);
    let infinity = lif_bytes(
        "infinity.lif",
        &LifFile {
            lightfield: 1,
            slabs: vec![slab(2, 0.0, 1.0, [5, 1], [3, 3], LifFormat::Rgb8)],
        },
    );
    seed("lif", "uv-at-infinity", &infinity);
    damaged("lif", "uv-at-infinity", &infinity);
    let text = |data: &[u8]| {
        let nul = data.iter().position(|&b| b == 0).unwrap();
        (
            String::from_utf8(data[..nul].to_vec()).unwrap(),
            data[nul..].to_vec(),
        )
    };
    let variant = |name: &str, from: &str, to: &str| {
        let (head, rest) = text(&one);
        assert!(head.contains(from), "{from}");
        let mut d = head.replacen(from, to, 1).into_bytes();
        d.extend_from_slice(&rest);
        seed("lif", name, &d);
    };
    variant(
        "lightpack-style",
        "LIF1.0\n",
        "LIF1.0\n# Plastic Lion Lightfield\n\t# tabs\n",
    );
    variant(
        "padded-header",
        "endheader\n",
        &format!("endheader\n{}", " ".repeat(300)),
    );
    variant("no-endheader", "endheader\n", "");
    variant("vq-compression", "compression none", "compression vq 0");
    variant(
        "vq-segment",
        "endlightfield",
        "bgnsegment vq 0 format rgb tiles 4 tilesize 2 2 2 2 endsegment endlightfield",
    );
    variant("size-mismatch", "\tsize 216", "\tsize 215");
    variant("offset-past-end", "offset 0", "offset 9");
    variant("zero-samples", "samples_uv 3 2", "samples_uv 0 2");
    variant(
        "huge-samples",
        "samples_uv 3 2",
        "samples_uv 4294967295 4294967295",
    );
    variant("many-images", "samples_uv 3 2", "samples_uv 65536 65536");
    variant("nan-corner", "-1.5 -1.5 2.0 1.0", "NaN -1.5 2.0 1.0");
    variant(
        "duplicated-keyword",
        "samples_st 4 3",
        "samples_st 4 3 samples_st 4 3",
    );
    variant(
        "unknown-keyword",
        "samples_st 4 3",
        "samples_st 4 3 exposure 1",
    );
    let (head, rest) = text(&infinity);
    let mut d = head.replace("-0.25 1.0", "-0.25 0.0").into_bytes();
    d.extend_from_slice(&rest);
    seed("lif", "both-at-infinity", &d);
    let many: String = (0..31)
        .map(|id| {
            let (head, _) = text(&one);
            let seg = &head[head.find("bgnsegment").unwrap()..head.find("endlightfield").unwrap()];
            seg.replacen("bgnsegment slab 0", &format!("bgnsegment slab {id}"), 1)
        })
        .collect();
    let mut d = format!("LIF1.0\ndatasize 216\nbgnlightfield 1\n{many}endlightfield\nendheader\n")
        .into_bytes();
    d.push(0);
    d.extend_from_slice(&text(&one).1[1..]);
    seed("lif", "31-slabs", &d);
}

/// Standard base64 of `bytes`, whose length is a multiple of 3 (no padding needed): the
/// data URIs of the glTF seeds.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    assert_eq!(bytes.len() % 3, 0, "{} bytes", bytes.len());
    bytes
        .chunks(3)
        .flat_map(|c| {
            let n = (c[0] as u32) << 16 | (c[1] as u32) << 8 | c[2] as u32;
            (0..4).map(move |k| ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char)
        })
        .collect()
}
