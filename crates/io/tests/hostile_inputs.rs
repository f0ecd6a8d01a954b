//! Hostile and corrupt inputs (issue 11): every count and size read from a file is checked
//! against the file and `Limits` before anything is allocated, and no input hangs or aborts
//! the process. Each input is built here, small, in a temporary folder; a test that ends at
//! all shows nothing huge was allocated (the refused sizes would take gigabytes or never
//! finish).

use std::path::{Path, PathBuf};

use sslf_io::mesh::{UpAxis, load_gltf, load_gltf_with, load_mesh, load_obj_with};
use sslf_io::scene::{SceneFile, load_scene_file, load_scene_file_with};
use sslf_io::sidecar::{SIDECAR_FILE, Sidecar, read_image_set};
use sslf_io::{IoError, Limits};

/// The `name` and `value` of a limit error, or a failure showing what came instead.
fn limit_of<T: std::fmt::Debug>(r: sslf_io::Result<T>) -> (&'static str, u64, String) {
    match r {
        Err(e @ IoError::Limit { .. }) => {
            let msg = e.to_string();
            let IoError::Limit { name, value, .. } = e else {
                unreachable!()
            };
            (name, value, msg)
        }
        other => panic!("expected a limit error, got {other:?}"),
    }
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A file of `len` bytes starting with `head`, the rest a hole (no disk, no time).
fn sparse(dir: &Path, name: &str, head: &[u8], len: u64) -> PathBuf {
    use std::io::Write;
    let p = dir.join(name);
    let mut f = std::fs::File::create(&p).unwrap();
    f.write_all(head).unwrap();
    f.set_len(len).unwrap();
    p
}

// ---- HDR images ----

/// Offset of the value of the header attribute `name` of a single-part OpenEXR file (if
/// present), and the end of the header.
fn exr_attribute(data: &[u8], name: &str) -> (Option<usize>, usize) {
    let mut pos = 8; // magic and version
    let mut found = None;
    while data[pos] != 0 {
        let end = |p: usize| p + data[p..].iter().position(|&b| b == 0).unwrap();
        let name_end = end(pos);
        let type_end = end(name_end + 1);
        let size = i32::from_le_bytes(data[type_end + 1..type_end + 5].try_into().unwrap());
        let value = type_end + 5;
        if &data[pos..name_end] == name.as_bytes() {
            found = Some(value);
        }
        pos = value + size as usize;
    }
    (found, pos + 1)
}

/// A small valid OpenEXR file whose data window is patched to `w × h`, with a chunk count
/// and an offset table of `chunks` entries (so the old reader went on to allocate the
/// pixels).
fn exr_claiming(dir: &Path, w: i32, h: i32, chunks: usize) -> PathBuf {
    let p = dir.join("big.exr");
    sslf_io::hdr::write_exr(&p, 4, 3, &[[0.5; 3]; 12]).unwrap();
    let mut data = std::fs::read(&p).unwrap();
    let (window, header_end) = exr_attribute(&data, "dataWindow");
    let window = window.unwrap();
    data[window + 8..window + 12].copy_from_slice(&(w - 1).to_le_bytes());
    data[window + 12..window + 16].copy_from_slice(&(h - 1).to_le_bytes());
    if let (Some(count), _) = exr_attribute(&data, "chunkCount") {
        data[count..count + 4].copy_from_slice(&(chunks as i32).to_le_bytes());
    }
    let first: [u8; 8] = data[header_end..header_end + 8].try_into().unwrap();
    let extra: Vec<u8> = (1..chunks).flat_map(|_| first).collect();
    data.splice(header_end + 8..header_end + 8, extra);
    std::fs::write(&p, data).unwrap();
    p
}

#[test]
fn exr_header_of_65536_squared_pixels_is_refused_before_allocating() {
    // 65536 × 65536 f32 RGB is 51.5 GB: the old reader allocated it and aborted.
    let dir = tempfile::tempdir().unwrap();
    let p = exr_claiming(dir.path(), 65536, 65536, 65536 / 16);
    let (name, value, msg) = limit_of(sslf_io::hdr::read_exr(&p));
    assert_eq!((name, value), ("max_pixels", 1 << 32));
    assert!(
        msg.contains("big.exr: layer 0 dataWindow 65536 × 65536 = 4294967296 pixels")
            && msg.ends_with("exceeds the limit of 268435456 (Limits::max_pixels)"),
        "{msg}"
    );
    // The same through the extension dispatch.
    let (name, ..) = limit_of(sslf_io::hdr::read_hdr_image(&p));
    assert_eq!(name, "max_pixels");
}

#[test]
fn exr_within_the_pixel_limit_but_over_the_budget_is_refused() {
    // 16384 × 16384 = 2^28 pixels is allowed as pixels, but 3 GiB as f32 RGB.
    let dir = tempfile::tempdir().unwrap();
    let p = exr_claiming(dir.path(), 16384, 16384, 16384 / 16);
    let (name, value, msg) = limit_of(sslf_io::hdr::read_exr(&p));
    assert_eq!(name, "max_alloc_bytes", "{msg}");
    assert!(value >= 3 << 30, "{msg}");
    // A file whose offset tables cannot be in it is refused as truncated.
    let p = exr_claiming(dir.path(), 64, 16 * 1000, 1);
    let e = sslf_io::hdr::read_exr(&p).unwrap_err().to_string();
    assert!(e.contains("offset tables of 1000 chunks"), "{e}");
}

#[test]
fn radiance_resolutions_are_checked_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let head = |res: &str| format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n{res}\n\x02\x02\x40\x00");
    let p = write(dir.path(), "a.hdr", head("-Y 65535 +X 65535"));
    let (name, value, msg) = limit_of(sslf_io::hdr::read_radiance_hdr(&p));
    assert_eq!((name, value), ("max_pixels", 65535 * 65535), "{msg}");
    assert!(msg.contains("resolution 65535 × 65535"), "{msg}");
    // 2^28 pixels are allowed, but a 4-byte body cannot hold them (1044 bytes a
    // run-length encoded scanline at the least): the old reader reserved 3 GiB first.
    let p = write(dir.path(), "b.hdr", head("-Y 16384 +X 16384"));
    let e = sslf_io::hdr::read_radiance_hdr(&p).unwrap_err().to_string();
    assert!(
        e.contains("need at least 17104896 bytes of pixel data, the file has 4"),
        "{e}"
    );
    // And the decoded size against the budget.
    let p = dir.path().join("c.hdr");
    sslf_io::hdr::write_radiance_hdr(&p, 8, 8, &[[1.0; 3]; 64]).unwrap();
    let mut l = Limits::default();
    l.max_alloc_bytes = 100;
    let (name, value, _) = limit_of(sslf_io::hdr::read_radiance_hdr_with(&p, &l));
    assert_eq!((name, value), ("max_alloc_bytes", 64 * 12 + 32));
    assert!(sslf_io::hdr::read_radiance_hdr(&p).is_ok());
}

#[test]
fn an_input_over_max_file_bytes_is_not_read() {
    // A valid 1 × 1 Radiance file padded to 1 GiB + 1: the old reader read it whole.
    let dir = tempfile::tempdir().unwrap();
    let head = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1\n\x80\x80\x80\x81";
    let p = sparse(dir.path(), "huge.hdr", head, (1 << 30) + 1);
    let (name, value, msg) = limit_of(sslf_io::hdr::read_radiance_hdr(&p));
    assert_eq!((name, value), ("max_file_bytes", (1 << 30) + 1));
    assert!(
        msg.contains("huge.hdr: file size = 1073741825 bytes"),
        "{msg}"
    );
    // The same file within a larger limit decodes (only the bytes it needs are read).
    let mut l = Limits::default();
    l.max_file_bytes = 2 << 30;
    let (w, h, px) = sslf_io::hdr::read_radiance_hdr_with(&p, &l).unwrap();
    assert_eq!((w, h, px), (1, 1, vec![[1.0; 3]]));
}

#[test]
fn ppm_header_claiming_2_64_pixels_is_refused() {
    // The old reader overflowed computing 3 · w · h.
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "a.ppm",
        b"P6\n4294967295 4294967295\n255\n\x00\x00\x00",
    );
    let (name, value, _) = limit_of(sslf_io::ldr::read_ppm(&p));
    assert_eq!((name, value), ("max_pixels", 4294967295u64 * 4294967295));
    let p = write(dir.path(), "b.ppm", b"P6\n10000 10000\n255\n\x00\x00\x00");
    let e = sslf_io::ldr::read_ppm(&p).unwrap_err().to_string();
    assert!(e.contains("needs 300000000 bytes, the file has 3"), "{e}");
}

// ---- meshes ----

/// A glTF file of one triangle (buffer `t.bin`) with the given `nodes` and scene roots.
fn gltf_with_nodes(dir: &Path, nodes: &str, roots: &str) -> PathBuf {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    write(dir, "t.bin", &bin);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{roots}}}],
          "nodes":{nodes},
          "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
          "buffers":[{{"uri":"t.bin","byteLength":36}}],
          "bufferViews":[{{"buffer":0,"byteLength":36}}],
          "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
             "min":[0,0,0],"max":[1,1,0]}}]}}"#
    );
    write(dir, "t.gltf", json)
}

#[test]
fn gltf_node_cycle_is_an_error_naming_the_node() {
    // The old traversal looped forever, its stack growing by 100 MB/s.
    let dir = tempfile::tempdir().unwrap();
    let p = gltf_with_nodes(dir.path(), r#"[{"mesh":0,"children":[0]}]"#, "[0]");
    let e = load_mesh(&p, UpAxis::Y).unwrap_err();
    assert!(matches!(e, IoError::Gltf { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("node 0 is its own descendant (a cycle in the node hierarchy)"),
        "{msg}"
    );
    // A longer cycle below the root names the node that closes it.
    let p = gltf_with_nodes(
        dir.path(),
        r#"[{"children":[1]},{"children":[2]},{"mesh":0,"children":[1]}]"#,
        "[0]",
    );
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(msg.contains("node 1 is its own descendant"), "{msg}");
}

#[test]
fn gltf_node_reached_twice_is_an_error_naming_it() {
    // A diamond (node 3 under nodes 1 and 2); chained diamonds double the work at each
    // level, so the old traversal ran without end on a file of a few hundred bytes.
    let dir = tempfile::tempdir().unwrap();
    let p = gltf_with_nodes(
        dir.path(),
        r#"[{"children":[1,2]},{"children":[3]},{"children":[3]},{"mesh":0}]"#,
        "[0]",
    );
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(
        msg.contains("node 3 is reached twice in scene 0 (a second parent, or listed twice)"),
        "{msg}"
    );
    let p = gltf_with_nodes(dir.path(), r#"[{"mesh":0}]"#, "[0,0]");
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(msg.contains("node 0 is reached twice"), "{msg}");
    // Instancing a mesh from distinct nodes is fine.
    let p = gltf_with_nodes(dir.path(), r#"[{"mesh":0},{"mesh":0}]"#, "[0,1]");
    assert_eq!(load_gltf(&p).unwrap().triangles.len(), 2);
}

#[test]
fn gltf_triangles_of_every_instance_count_against_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let p = gltf_with_nodes(
        dir.path(),
        r#"[{"mesh":0,"children":[1,2]},{"mesh":0},{"mesh":0}]"#,
        "[0]",
    );
    assert_eq!(load_gltf(&p).unwrap().triangles.len(), 3);
    let mut l = Limits::default();
    l.max_triangles = 2;
    let (name, value, _) = limit_of(load_gltf_with(&p, &l));
    assert_eq!((name, value), ("max_triangles", 3));
    let mut l = Limits::default();
    l.max_vertices = 8;
    let (name, value, _) = limit_of(load_gltf_with(&p, &l));
    assert_eq!((name, value), ("max_vertices", 9));
}

#[test]
fn gltf_accessors_and_buffers_must_lie_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    // 2^31 vertices claimed from a 36-byte buffer.
    let p = gltf_with_nodes(dir.path(), r#"[{"mesh":0}]"#, "[0]");
    let text = std::fs::read_to_string(&p).unwrap();
    write(
        dir.path(),
        "t.gltf",
        text.replace(r#""count":3"#, r#""count":2147483648"#),
    );
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(
        msg.contains("2147483648 elements of 12 bytes (stride 12) from offset 0 do not fit in buffer view 0 of 36 bytes"),
        "{msg}"
    );
    // A buffer longer than its file.
    write(
        dir.path(),
        "t.gltf",
        text.replace(r#""byteLength":36}]"#, r#""byteLength":4000000000}]"#),
    );
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(
        msg.contains("buffer 0: 36 bytes, 4000000000 declared"),
        "{msg}"
    );
    // A URI that is not valid percent-encoded UTF-8 (the gltf crate's importer panicked).
    write(
        dir.path(),
        "t.gltf",
        text.replace(r#""uri":"t.bin""#, r#""uri":"%FF.bin""#),
    );
    let msg = load_gltf(&p).unwrap_err().to_string();
    assert!(msg.contains("buffer 0: malformed URI"), "{msg}");
    // A buffer that is a device, not a file (the old reader read /dev/zero without end).
    if Path::new("/dev/zero").exists() {
        write(
            dir.path(),
            "t.gltf",
            text.replace(r#""uri":"t.bin""#, r#""uri":"file:///dev/zero""#),
        );
        let msg = load_gltf(&p).unwrap_err().to_string();
        assert!(msg.contains("/dev/zero: not a regular file"), "{msg}");
    }
}

#[test]
fn glb_headers_are_checked_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let glb = |total: u32| {
        let mut d = b"glTF".to_vec();
        d.extend_from_slice(&2u32.to_le_bytes());
        d.extend_from_slice(&total.to_le_bytes());
        d.extend_from_slice(&[2, 0, 0, 0]);
        d.extend_from_slice(b"JSON{}  ");
        d
    };
    // A length below the header's own 12 bytes made the gltf crate's reader underflow
    // (a panic, or a 4 GiB buffer); one of 4 GiB in a 24-byte file was allocated as given.
    for total in [4, u32::MAX] {
        let p = write(dir.path(), "a.glb", glb(total));
        let e = load_gltf(&p).unwrap_err();
        assert!(matches!(e, IoError::Gltf { .. }), "{e:?}");
        assert!(
            e.to_string()
                .contains(&format!("GLB: header length {total} is not in 20 … 24")),
            "{e}"
        );
    }
}

#[test]
fn obj_counts_are_checked_before_parsing() {
    let dir = tempfile::tempdir().unwrap();
    // A 100-corner polygon: 98 triangles once triangulated as a fan.
    let mut obj: String = (0..100).map(|k| format!("v {k} 0 0\n")).collect();
    obj += "f";
    for k in 1..=100 {
        obj += &format!(" {k}");
    }
    obj += "\n";
    let p = write(dir.path(), "fan.obj", &obj);
    assert_eq!(
        load_obj_with(&p, &Limits::default())
            .unwrap()
            .triangles
            .len(),
        98
    );
    let mut l = Limits::default();
    l.max_triangles = 97;
    let (name, value, msg) = limit_of(load_obj_with(&p, &l));
    assert_eq!((name, value), ("max_triangles", 98));
    assert!(msg.contains("fan.obj: triangles of the f lines"), "{msg}");
    let mut l = Limits::default();
    l.max_vertices = 99;
    let (name, value, _) = limit_of(load_obj_with(&p, &l));
    assert_eq!((name, value), ("max_vertices", 100));
    let mut l = Limits::default();
    l.max_alloc_bytes = 10_000;
    let (name, ..) = limit_of(load_obj_with(&p, &l));
    assert_eq!(name, "max_alloc_bytes");
}

#[test]
fn obj_material_libraries_are_bounded_inputs() {
    let dir = tempfile::tempdir().unwrap();
    // tobj's own loader read an endless /dev/zero line by line until memory ran out; a
    // library that is not a regular file (a device, a folder) is skipped like a missing one.
    if Path::new("/dev/zero").exists() {
        let p = write(
            dir.path(),
            "a.obj",
            "mtllib /dev/zero\nmtllib\no lamp\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        );
        assert_eq!(load_mesh(&p, UpAxis::Z).unwrap().groups, vec!["lamp"]);
    }
    // A library named many times is read once; its materials still name the groups.
    write(dir.path(), "m.mtl", "newmtl paint\nKd 0.5 0.5 0.5\n");
    let obj = "mtllib m.mtl\n".repeat(1000) + "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\n";
    let p = write(dir.path(), "b.obj", obj);
    assert_eq!(load_mesh(&p, UpAxis::Z).unwrap().groups, vec!["paint"]);
    // A library over the text limit.
    let mut l = Limits::default();
    l.max_text_bytes = 10;
    let (name, value, msg) = limit_of(load_obj_with(&p, &l));
    assert_eq!((name, value), ("max_text_bytes", 28));
    assert!(msg.contains("m.mtl: file size"), "{msg}");
}

// ---- scene files and sidecars ----

const SCENE_HEAD: &str = r#"{"format":"sslf-scene","version":1,"meshes":[{"path":"a.obj"}],"#;

fn scene_error(dir: &Path, rest: &str, limits: &Limits) -> (&'static str, u64, String) {
    let p = write(dir, "scene.json", format!("{SCENE_HEAD}{rest}}}"));
    limit_of(load_scene_file_with(&p, limits))
}

#[test]
fn scene_counts_and_sizes_over_the_limits_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = Limits::default();
    let group =
        |count: u64| format!(r#"{{"name":"a","start":[0,0,0],"end":[1,0,0],"count":{count}}}"#);
    let slab = |n: u32, w: u32| {
        format!(
            r#"{{"name":"s","uv_origin":[0,0,0],"uv_u":[1,0,0],"uv_v":[0,1,0],"n_u":{n},"n_v":{n},
               "st_origin":[0,0,1],"st_s":[1,0,0],"st_t":[0,1,0],"width":{w},"height":{w}}}"#
        )
    };
    let view = |w: u32, spp: u32| {
        format!(
            r#"{{"name":"v","objects":[{{"mesh":{{"path":"b.obj"}},"albedo":[0.5,0.5,0.5]}}],"spp":{spp},
               "camera":{{"position":[0,0,0],"look_at":[1,0,0],"vfov_deg":40,"width":{w},"height":{w}}}}}"#
        )
    };
    let cases: Vec<(String, &str, &str, u64)> = vec![
        (
            format!(r#""capture":{{"groups":[{}]}}"#, group(4_000_000_000)),
            "capture.groups[0].count",
            "max_count",
            4_000_000_000,
        ),
        (
            format!(r#""capture":{{"groups":[{},{}]}}"#, group(1 << 20), group(1).replace("\"a\"", "\"b\"")),
            "capture.groups: probes of all groups",
            "max_count",
            (1 << 20) + 1,
        ),
        (
            format!(r#""capture":{{"groups":[],"slabs":[{}]}}"#, slab(65536, 8)),
            "capture.slabs[0].n_u × n_v",
            "max_count",
            1 << 32,
        ),
        (
            format!(r#""capture":{{"groups":[],"slabs":[{}]}}"#, slab(1, 1 << 16)),
            "capture.slabs[0].width × height",
            "max_pixels",
            1 << 32,
        ),
        (
            format!(r#""capture":{{"groups":[],"slabs":[{}]}}"#, slab(64, 1024)),
            "capture.slabs[0]: 4096 images of 1048576 pixels as f32 RGB",
            "max_alloc_bytes",
            4096 * (1 << 20) * 12,
        ),
        (
            r#""capture":{"groups":[],"ilf_planes":[{"name":"i","origin":[0,0,0],"u_edge":[1,0,0],"v_edge":[0,1,0],"n_u":100000,"n_v":100000}]}"#.into(),
            "capture.ilf_planes[0].n_u × n_v",
            "max_count",
            10_000_000_000,
        ),
        (
            format!(r#""capture":{{"groups":[],"object_views":[{}]}}"#, view(100_000, 4)),
            "capture.object_views[0].camera.width × height",
            "max_pixels",
            10_000_000_000,
        ),
        (
            format!(r#""capture":{{"groups":[],"object_views":[{}]}}"#, view(64, 1 << 30)),
            "capture.object_views[0].spp",
            "max_spp",
            1 << 30,
        ),
        (
            r#""render":{"spp":4000000000}"#.into(),
            "render.spp",
            "max_spp",
            4_000_000_000,
        ),
        (
            format!(
                r#""capture":{{"probes":{{"width":8192,"height":8192}},"groups":[{}]}}"#,
                group(20)
            ),
            "capture.groups: 20 probes of 67108864 pixels as f32 RGB",
            "max_alloc_bytes",
            20 * (1 << 26) * 12,
        ),
    ];
    for (rest, field, limit, value) in cases {
        let (name, got, msg) = scene_error(dir.path(), &rest, &d);
        assert_eq!((name, got), (limit, value), "{msg}");
        assert!(
            msg.contains(&format!("scene.json: {field} = {value} ")),
            "{msg}"
        );
        assert!(msg.ends_with(&format!("(Limits::{limit})")), "{msg}");
    }
    // Lists within a smaller limit.
    let mut l = Limits::default();
    l.max_count = 2;
    let (name, value, msg) = scene_error(
        dir.path(),
        r#""capture":{"groups":[],"held_out":[[0,0,0],[1,0,0],[2,0,0]]}"#,
        &l,
    );
    assert_eq!((name, value), ("max_count", 3));
    assert!(
        msg.contains("capture.held_out = 3 entries exceeds the limit of 2"),
        "{msg}"
    );
    // The same checks guard a plan built in code (the simulator validates it first).
    let p = write(
        dir.path(),
        "scene.json",
        format!("{SCENE_HEAD}\"capture\":{{\"groups\":[{}]}}}}", group(4)),
    );
    let mut scene: SceneFile = load_scene_file(&p).unwrap();
    let capture = scene.capture.as_mut().unwrap();
    capture.groups[0].count = u32::MAX;
    let (name, ..) = limit_of(capture.validate(&p));
    assert_eq!(name, "max_count");
}

#[test]
fn scene_file_over_the_text_limit_is_not_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = sparse(
        dir.path(),
        "scene.json",
        SCENE_HEAD.as_bytes(),
        (64 << 20) + 1,
    );
    let (name, value, _) = limit_of(load_scene_file(&p));
    assert_eq!((name, value), ("max_text_bytes", (64 << 20) + 1));
}

#[test]
fn scene_meshes_together_count_against_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "a.obj",
        "o floor\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n",
    );
    let p = write(
        dir.path(),
        "scene.json",
        r#"{"format":"sslf-scene","version":1,"meshes":[{"path":"a.obj"},{"path":"a.obj"}],
            "materials":{"floor":{"albedo":[0.5,0.5,0.5]}}}"#,
    );
    let scene = load_scene_file(&p).unwrap();
    assert_eq!(
        scene.load_geometry(&p).unwrap().triangle_materials,
        vec![0; 4]
    );
    let mut l = Limits::default();
    l.max_triangles = 3;
    let (name, value, msg) = limit_of(scene.load_geometry_with(&p, &l));
    assert_eq!((name, value), ("max_triangles", 4), "{msg}");
    assert!(
        msg.contains("with the 2 triangles of the scene's meshes before it"),
        "{msg}"
    );
    assert!(
        msg.contains("exceeds the limit of 3 (Limits::max_triangles)"),
        "{msg}"
    );
}

fn sidecar_json(width: u32, height: u32, images: usize) -> String {
    let image = r#"{"file":"x.exr","position":[0,0,0],"rotation":[1,0,0,0,1,0,0,0,1],"noise_rms":0,"mean":[0,0,0]}"#;
    let list = vec![image; images].join(",");
    format!(
        r#"{{"format":"sslf-capture-sidecar","version":1,"kind":"probes","name":"probes",
           "scene":"s.json","units":"m","seed":0,"spp":16,
           "effects":{{"emission":true,"area_lights":true,"sun":false,"environment":false,"bounces":1,"reasons":[]}},
           "projection":"lat-long","width":{width},"height":{height},"missing_cone":0,"images":[{list}]}}"#
    )
}

#[test]
fn sidecar_sizes_and_counts_are_checked_before_reading_images() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), SIDECAR_FILE, sidecar_json(1 << 16, 1 << 16, 1));
    let (name, value, msg) = limit_of(Sidecar::read(&p));
    assert_eq!((name, value), ("max_pixels", 1 << 32));
    assert!(msg.contains("width × height (65536 × 65536)"), "{msg}");
    // 2000 images of 4096 × 4096 (375 GiB as f32): refused before the first is opened
    // (none exists here).
    write(dir.path(), SIDECAR_FILE, sidecar_json(4096, 4096, 2000));
    let (name, value, msg) = limit_of(read_image_set(dir.path()));
    assert_eq!((name, value), ("max_alloc_bytes", 2000 * 4096 * 4096 * 12));
    assert!(
        msg.contains("sidecar.json: images × width × height (2000 × 4096 × 4096)"),
        "{msg}"
    );
    let mut l = Limits::default();
    l.max_count = 1999;
    let (name, value, _) = limit_of(Sidecar::read_with(&p, &l));
    assert_eq!((name, value), ("max_count", 2000));
    l = Limits::default();
    l.max_text_bytes = 100;
    let (name, ..) = limit_of(Sidecar::read_with(&p, &l));
    assert_eq!(name, "max_text_bytes");
}

// ---- the defaults accept what the project ships ----

fn files_named(dir: &Path, name: &str, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            files_named(&p, name, out);
        } else if p.file_name().is_some_and(|n| n == name) {
            out.push(p);
        }
    }
}

#[test]
fn every_sample_loads_within_the_default_limits() {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples");
    let mut scenes = Vec::new();
    files_named(&samples, "scene.json", &mut scenes);
    assert!(scenes.len() >= 5, "{scenes:?}");
    for p in &scenes {
        let scene = load_scene_file(p).unwrap();
        assert!(
            !scene
                .load_geometry(p)
                .unwrap()
                .triangle_materials
                .is_empty()
        );
        if let Some(env) = &scene.environment {
            sslf_io::hdr::read_hdr_image(&SceneFile::resolve(p, &env.path)).unwrap();
        }
        for v in scene.capture.iter().flat_map(|c| &c.object_views) {
            for o in &v.objects {
                let file = SceneFile::resolve(p, &o.mesh.path);
                sslf_io::scene::load_mesh_ref(&file, &o.mesh).unwrap();
            }
        }
    }
    let mut sidecars = Vec::new();
    files_named(&samples, SIDECAR_FILE, &mut sidecars);
    // The committed references (the sample's and the five battery scenes'); the captures,
    // which git ignores, as well where they have been simulated.
    assert!(sidecars.len() >= 6, "{sidecars:?}");
    for p in &sidecars {
        let sc = Sidecar::read(p).unwrap();
        let dir = p.parent().unwrap();
        if sc.kind == sslf_io::sidecar::OutputKind::Brackets {
            for rec in &sc.images {
                sslf_io::ldr::read_ppm(&dir.join(&rec.file)).unwrap();
            }
        } else {
            let (_, images) = read_image_set(dir).unwrap();
            assert_eq!(images.len(), sc.images.len());
        }
    }
}

/// A projection is an enum read with the file: an unknown name is refused naming the names it
/// may be, where the simulator once read an unknown environment projection as lat-long.
#[test]
fn an_unknown_projection_is_refused_as_the_scene_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "scene.json",
        format!(r#"{SCENE_HEAD}"environment":{{"path":"sky.exr","projection":"latlong"}}}}"#),
    );
    let e = load_scene_file(&p).unwrap_err().to_string();
    assert!(
        e.contains("latlong") && e.contains("lat-long") && e.contains("mirror-ball"),
        "{e}"
    );
}

/// A sidecar's projection is typed too: an unknown name is refused as it is read, naming the
/// ones it may be (it was a string every reader parsed for itself).
#[test]
fn an_unknown_sidecar_projection_is_refused_as_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "sidecar.json",
        r#"{"format":"sslf-capture-sidecar","version":1,"kind":"held-out-probes","name":"h","scene":"s","units":"m","seed":1,"spp":4,"effects":{"emission":true,"area_lights":true,"sun":false,"environment":false,"bounces":1,"reasons":[]},"projection":"equirect","width":8,"height":4,"missing_cone":0.0,"images":[]}"#,
    );
    let e = sslf_io::sidecar::Sidecar::read(&p).unwrap_err().to_string();
    assert!(e.contains("equirect") && e.contains("light-slab"), "{e}");
}

// ---- LIF light fields ----

/// The body of a valid rgb slab segment of 2 × 1 × 2 × 1 samples (12 bytes at offset 0): the
/// uv plane at z = 0, the st plane at z = 1, corners in texture order.
const LIF_SLAB: &str = "compression none format rgb\n\
    bgnchannel rgb type int8x3 offset 0 size 12 endchannel\n\
    samples_uv 2 1 samples_st 2 1\n\
    geometry_uv 0 0 0 1 0 0  1 0 0 1 1 0  1 1 0 1 1 1  0 1 0 1 0 1\n\
    geometry_st 0 0 1 1 0 0  1 0 1 1 1 0  1 1 1 1 1 1  0 1 1 1 0 1\n";

/// A LIF file: `datasize`, one light field of the slab segments `slabs` (`(id, body)`), the
/// `\0`, then `data`.
fn lif_file(datasize: u64, slabs: &[(u32, &str)], data: &[u8]) -> Vec<u8> {
    let mut text = format!("LIF1.0\ndatasize {datasize}\nbgnlightfield 1\n");
    for (id, body) in slabs {
        text += &format!("bgnsegment slab {id}\n{body}endsegment\n");
    }
    text += "endlightfield\nendheader\n";
    let mut bytes = text.into_bytes();
    bytes.push(0);
    bytes.extend_from_slice(data);
    bytes
}

/// [`LIF_SLAB`] with `from` replaced by `to` (which must occur), as a one-slab file with its
/// 12 bytes of data.
fn lif_with(from: &str, to: &str) -> Vec<u8> {
    assert!(LIF_SLAB.contains(from), "{from}");
    lif_file(12, &[(0, &LIF_SLAB.replace(from, to))], &[7; 12])
}

/// The message of the error decoding `bytes` within the default limits.
fn lif_error(bytes: &[u8]) -> String {
    match sslf_io::lif::decode_lif(bytes, &Limits::default()) {
        Err(e @ IoError::Invalid { .. }) => e.to_string(),
        other => panic!("expected an invalid-file error, got {other:?}"),
    }
}

/// Asserts the error decoding `bytes` is `<memory>: LIF: ` followed by a message containing
/// `want`.
#[track_caller]
fn assert_lif_refused(bytes: &[u8], want: &str) {
    let e = lif_error(bytes);
    assert!(
        e.starts_with("<memory>: LIF: ") && e.contains(want),
        "{e}\nwanted: {want}"
    );
}

#[test]
fn lif_the_valid_base_file_decodes() {
    // The files below are this one damaged in one place each.
    let lif = sslf_io::lif::decode_lif(&lif_with("", ""), &Limits::default()).unwrap();
    assert_eq!(lif.slabs[0].pixel(1, 0, 1, 0), [7, 7, 7]);
}

#[test]
fn lif_header_must_start_with_lif1_and_end_with_endheader_and_its_nul() {
    let good = lif_with("", "");
    let nul = good.iter().position(|&b| b == 0).unwrap();
    // No \0 anywhere: the header never ends.
    assert_lif_refused(&good[..nul], "no \\0 ends the header");
    // A \0 but no endheader before it.
    let text = String::from_utf8(good[..nul].to_vec()).unwrap();
    let mut no_end = text.replace("endheader\n", "").into_bytes();
    no_end.push(0);
    assert_lif_refused(&no_end, "the header ends (at its \\0) before endheader");
    // The \0 in the middle of a segment.
    let cut = text.find("samples_st").unwrap();
    let mut mid = text.as_bytes()[..cut].to_vec();
    mid.push(0);
    assert_lif_refused(&mid, "inside bgnsegment slab 0, before its end keyword");
    // Something after endheader; whitespace and comments are fine.
    let mut after = text.clone().into_bytes();
    after.extend_from_slice(b"   # padding\n \0");
    after.extend_from_slice(&[7; 12]);
    assert!(sslf_io::lif::decode_lif(&after, &Limits::default()).is_ok());
    let mut after = text.clone().into_bytes();
    after.extend_from_slice(b"endheader\0");
    assert_lif_refused(&after, "header line 13: 'endheader' after endheader");
    // Not a LIF file, or another version.
    assert_lif_refused(b"P6\n1 1\n255\n\0\0\0", "not a LIF 1.0 file");
    assert_lif_refused(
        &text.replace("LIF1.0", "LIF1.01").into_bytes(),
        "not a LIF 1.0",
    );
    assert_lif_refused(b"", "not a LIF 1.0 file");
    // Bytes outside comments must be printable ASCII.
    let bin = lif_with("format rgb", "format r\u{e9}b");
    assert_lif_refused(&bin, "header line 5: byte 0xc3 is not printable ASCII");
    let long = lif_with("offset 0", &format!("offset {}", "0".repeat(65)));
    assert_lif_refused(&long, "a token longer than 64 bytes");
    let no_datasize = text.replace("datasize 12\n", "").into_bytes();
    let mut no_datasize = no_datasize;
    no_datasize.push(0);
    assert_lif_refused(&no_datasize, "no datasize in the header");
}

#[test]
fn lif_unknown_and_duplicated_keywords_are_refused_naming_them() {
    // Unknown keywords, at every level.
    assert_lif_refused(
        &lif_with("samples_uv 2 1", "samples_uv 2 1 exposure 2"),
        "header line 7: unknown keyword 'exposure' in bgnsegment slab 0",
    );
    assert_lif_refused(
        &lif_with("offset 0", "offset 0 stride 3"),
        "unknown keyword 'stride' in bgnchannel rgb of slab 0",
    );
    let mut top = lif_with("", "");
    top.splice(7..7, b"author levoy\n".iter().copied());
    assert_lif_refused(&top, "unknown keyword 'author' in the header (top level)");
    let lf = lif_file(12, &[(0, LIF_SLAB)], &[7; 12]);
    let lf = String::from_utf8_lossy(&lf).replace("bgnlightfield 1\n", "bgnlightfield 1\nname x\n");
    assert_lif_refused(lf.as_bytes(), "unknown keyword 'name' in bgnlightfield");
    assert_lif_refused(
        &lif_with("compression none", "compression zstd"),
        "slab 0: unknown compression 'zstd' (none is supported)",
    );
    assert_lif_refused(
        &lif_with("format rgb", "format luminance"),
        "unknown format 'luminance'",
    );
    assert_lif_refused(
        &lif_with("type int8x3", "type float32"),
        "unknown type 'float32'",
    );
    // A keyword twice in one block is refused (no last-one-wins).
    assert_lif_refused(
        &lif_with("samples_st 2 1", "samples_st 2 1 samples_st 1 2"),
        "header line 7: duplicated keyword 'samples_st' in bgnsegment slab 0",
    );
    assert_lif_refused(
        &lif_with("size 12", "size 12 size 12"),
        "duplicated keyword 'size' in bgnchannel rgb of slab 0",
    );
    assert_lif_refused(
        &lif_with("format rgb\n", "format rgb\nformat rgb\n"),
        "duplicated keyword 'format'",
    );
    let twice = String::from_utf8_lossy(&lif_with("", ""))
        .replace("datasize 12", "datasize 12 datasize 12");
    assert_lif_refused(
        twice.as_bytes(),
        "duplicated keyword 'datasize' in the header",
    );
    assert_lif_refused(
        &lif_with(
            "endchannel",
            "endchannel bgnchannel rgb type int8x3 offset 0 size 12 endchannel",
        ),
        "a second bgnchannel (one channel a slab is supported)",
    );
    // Required fields.
    assert_lif_refused(&lif_with("samples_uv 2 1", ""), "slab 0: no samples_uv");
    assert_lif_refused(&lif_with("compression none", ""), "slab 0: no compression");
    assert_lif_refused(
        &lif_with("offset 0", ""),
        "bgnchannel rgb of slab 0: no offset",
    );
    // The channel agrees with the format.
    assert_lif_refused(
        &lif_with("type int8x3", "type int8x4"),
        "channel 'rgb' of type int8x4 in a slab of format rgb",
    );
    // Numbers are numbers.
    assert_lif_refused(
        &lif_with("offset 0", "offset -1"),
        "offset: '-1' is not a decimal",
    );
    assert_lif_refused(
        &lif_with("offset 0", "offset 18446744073709551616"),
        "offset: 18446744073709551616 is not an integer in 0 … 18446744073709551615",
    );
    assert_lif_refused(
        &lif_with("samples_uv 2 1", "samples_uv 4294967296 1"),
        "samples_uv: 4294967296 is not in 0 … 4294967295",
    );
    assert_lif_refused(
        &lif_with("geometry_uv 0 0 0 1", "geometry_uv 0 0 zero 1"),
        "geometry_uv: 'zero' is not a number",
    );
}

#[test]
fn lif_vq_files_are_refused_as_unsupported() {
    for (from, to, what) in [
        ("compression none", "compression vq 0", "compression vq"),
        ("format rgb", "format index", "format index (VQ indices)"),
        ("type int8x3", "type int16", "type int16 (VQ indices)"),
    ] {
        assert_lif_refused(
            &lif_with(from, to),
            &format!(
                "{what}: VQ-compressed light fields are not supported (only compression none)"
            ),
        );
    }
    let vq = lif_file(12, &[(0, LIF_SLAB)], &[7; 12]);
    let vq = String::from_utf8_lossy(&vq).replace(
        "endlightfield",
        "bgnsegment vq 0 format rgb bgnchannel rgb type int8x3 offset 12 size 48 endchannel \
         tiles 1 tilesize 2 2 2 2 endsegment\nendlightfield",
    );
    assert_lif_refused(
        vq.as_bytes(),
        "bgnsegment vq (a VQ codebook): VQ-compressed light fields are not supported",
    );
    assert_lif_refused(
        &String::from_utf8_lossy(&lif_file(12, &[(0, LIF_SLAB)], &[7; 12]))
            .replace("bgnsegment slab 0", "bgnsegment mesh 0")
            .into_bytes(),
        "unknown segment type 'bgnsegment mesh'",
    );
}

#[test]
fn lif_sizes_and_offsets_must_match_the_counts_and_lie_in_the_file() {
    assert_lif_refused(
        &lif_with("size 12", "size 13"),
        "slab 0: channel size 13 does not match samples_uv 2 × 1 × samples_st 2 × 1 × 3 bytes \
         = 12",
    );
    assert_lif_refused(
        &lif_with("offset 0", "offset 1"),
        "slab 0: channel offset 1 + size 12 = 13 is past the end of the data (12 bytes after \
         the header's \\0)",
    );
    assert_lif_refused(
        &lif_with("offset 0", "offset 18446744073709551610"),
        "slab 0: channel offset 18446744073709551610 + size 12 overflows 64 bits",
    );
    // The data section shorter than datasize: a truncated file.
    let short = lif_file(13, &[(0, LIF_SLAB)], &[7; 12]);
    assert_lif_refused(
        &short,
        "datasize 13 but only 12 bytes follow the header's \\0",
    );
}

#[test]
fn lif_counts_of_zero_and_products_past_64_bits_are_refused() {
    assert_lif_refused(
        &lif_with("samples_uv 2 1", "samples_uv 2 0"),
        "slab 0: samples_uv 2 × 0: a sample count of zero",
    );
    assert_lif_refused(
        &lif_with("samples_st 2 1", "samples_st 0 1"),
        "slab 0: samples_st 0 × 1: a sample count of zero",
    );
    // (2^32 − 1)^4 · 3 bytes: the size field cannot even hold it.
    let m = u32::MAX;
    assert_lif_refused(
        &lif_with(
            "samples_uv 2 1 samples_st 2 1",
            &format!("samples_uv {m} {m} samples_st {m} {m}"),
        ),
        "slab 0: samples_uv 4294967295 × 4294967295 × samples_st 4294967295 × 4294967295 × \
         3 bytes overflows 64 bits",
    );
}

#[test]
fn lif_counts_and_sizes_are_checked_against_the_limits_before_allocating() {
    let l = Limits::default();
    // 2048 × 1024 images: over max_count (2^20) as images.
    let (name, value, msg) = limit_of(sslf_io::lif::decode_lif(
        &lif_with("samples_uv 2 1", "samples_uv 2048 1024"),
        &l,
    ));
    assert_eq!((name, value), ("max_count", 2048 * 1024), "{msg}");
    assert!(
        msg.contains("<memory>: slab 0 samples_uv 2048 × 1024 = 2097152 entries"),
        "{msg}"
    );
    // 32768 × 16384 pixels an image: over max_pixels (2^28).
    let (name, value, msg) = limit_of(sslf_io::lif::decode_lif(
        &lif_with("samples_st 2 1", "samples_st 32768 16384"),
        &l,
    ));
    assert_eq!((name, value), ("max_pixels", 1 << 29), "{msg}");
    // 30 slabs sharing one 80 MiB channel of a sparse file: 2.34 GiB of samples in all, over
    // max_alloc_bytes (2 GiB), refused before any is read.
    let slab = LIF_SLAB
        .replace("format rgb", "format rgba")
        .replace("bgnchannel rgb type int8x3", "bgnchannel rgba type int8x4")
        .replace("size 12", "size 83886080")
        .replace(
            "samples_uv 2 1 samples_st 2 1",
            "samples_uv 1024 20 samples_st 32 32",
        );
    let slabs: Vec<(u32, &str)> = (0..30).map(|id| (id, slab.as_str())).collect();
    let head = lif_file(80 << 20, &slabs, &[]);
    let dir = tempfile::tempdir().unwrap();
    let p = sparse(
        dir.path(),
        "shared.lif",
        &head,
        head.len() as u64 + (80 << 20),
    );
    let (name, value, msg) = limit_of(sslf_io::lif::read_lif(&p));
    assert_eq!((name, value), ("max_alloc_bytes", 30 * (80 << 20)), "{msg}");
    assert!(
        msg.contains("shared.lif: samples of 30 slabs = 2516582400 bytes"),
        "{msg}"
    );
    // One of them alone is within the limits (and reads the hole as zeros).
    let one = lif_file(80 << 20, &slabs[..1], &[]);
    let p1 = sparse(dir.path(), "one.lif", &one, one.len() as u64 + (80 << 20));
    let lif = sslf_io::lif::read_lif(&p1).unwrap();
    assert_eq!(lif.slabs[0].pixel(1023, 19, 31, 31), [0, 0, 0]);
    // The file over max_file_bytes is not read at all.
    let big = sparse(dir.path(), "big.lif", &one, (1 << 30) + 1);
    let (name, value, _) = limit_of(sslf_io::lif::read_lif(&big));
    assert_eq!((name, value), ("max_file_bytes", (1 << 30) + 1));
    let mut small = Limits::default();
    small.max_file_bytes = 100;
    let (name, ..) = limit_of(sslf_io::lif::decode_lif(&lif_with("", ""), &small));
    assert_eq!(name, "max_file_bytes");
    // A header over max_text_bytes, with or without its \0.
    let mut tight = Limits::default();
    tight.max_text_bytes = 100;
    let (name, value, msg) = limit_of(sslf_io::lif::decode_lif(&lif_with("", ""), &tight));
    assert_eq!(name, "max_text_bytes", "{msg}");
    assert!(
        value > 100 && msg.contains("LIF header (bytes before its \\0)"),
        "{msg}"
    );
    let mut spaces = b"LIF1.0\n".to_vec();
    spaces.resize(5000, b' ');
    let endless = write(dir.path(), "endless.lif", &spaces);
    let (name, ..) = limit_of(sslf_io::lif::read_lif_with(&endless, &tight));
    assert_eq!(name, "max_text_bytes");
}

#[test]
fn lif_plane_corners_must_be_finite_and_leave_one_plane_finite() {
    for (bad, shown) in [
        ("nan", "NaN"),
        ("inf", "inf"),
        ("-infinity", "-inf"),
        ("1e999", "inf"),
    ] {
        assert_lif_refused(
            &lif_with(
                "geometry_st 0 0 1 1 0 0  1 0 1",
                &format!("geometry_st 0 0 1 1 0 0  1 0 {bad}"),
            ),
            &format!("slab 0: geometry_st vertex 1: z = {shown} is not a finite number"),
        );
    }
    // Both planes at infinity: nowhere for the rays to start or end.
    let uv_inf = "geometry_uv 0 0 1 0 0 0  1 0 1 0 1 0  1 1 1 0 1 1  0 1 1 0 0 1";
    let st_inf = "geometry_st 0 0 1 0 0 0  1 0 1 0 1 0  1 1 1 0 1 1  0 1 1 0 0 1";
    let both = LIF_SLAB
        .replace(
            "geometry_uv 0 0 0 1 0 0  1 0 0 1 1 0  1 1 0 1 1 1  0 1 0 1 0 1",
            uv_inf,
        )
        .replace(
            "geometry_st 0 0 1 1 0 0  1 0 1 1 1 0  1 1 1 1 1 1  0 1 1 1 0 1",
            st_inf,
        );
    assert_lif_refused(
        &lif_file(12, &[(0, &both)], &[7; 12]),
        "slab 0: both planes at infinity (w = 0 at every corner of geometry_uv and of \
         geometry_st): no finite plane",
    );
    // Either one at infinity is fine.
    let one = LIF_SLAB.replace(
        "geometry_uv 0 0 0 1 0 0  1 0 0 1 1 0  1 1 0 1 1 1  0 1 0 1 0 1",
        uv_inf,
    );
    let lif = sslf_io::lif::decode_lif(&lif_file(12, &[(0, &one)], &[7; 12]), &Limits::default());
    // One sample along v: its middle, b = ½.
    assert_eq!(lif.unwrap().slabs[0].uv_point(1, 0), [1.0, 0.5, 1.0, 0.0]);
    // A plane partly at infinity, or crossing it.
    assert_lif_refused(
        &lif_with("1 1 0 1 1 1  0 1 0 1 0 1", "1 1 0 0 1 1  0 1 0 0 0 1"),
        "slab 0: geometry_uv: w = 0 at 2 of the four corners",
    );
    assert_lif_refused(
        &lif_with("1 1 0 1 1 1  0 1 0 1 0 1", "1 1 0 -1 1 1  0 1 0 1 0 1"),
        "slab 0: geometry_uv: w changes sign between the corners",
    );
    assert_lif_refused(
        &lif_with("1 1 0 1 1 1  0 1 0 1 0 1", "0 0 0 0 1 1  0 1 0 1 0 1"),
        "slab 0: geometry_uv vertex 2 is (0, 0, 0, 0), neither a point nor a direction",
    );
    // Texture coordinates: the unit square's corners, once each.
    assert_lif_refused(
        &lif_with("1 1 0 1 1 1  0 1 0 1 0 1", "1 1 0 1 0.5 1  0 1 0 1 0 1"),
        "slab 0: geometry_uv vertex 2: texture coordinates 0.5 1 (supported: the unit square's",
    );
    assert_lif_refused(
        &lif_with("1 1 0 1 1 1  0 1 0 1 0 1", "1 1 0 1 0 0  0 1 0 1 0 1"),
        "slab 0: geometry_uv vertex 2: texture coordinates 0 0 a second time",
    );
    // Too few numbers: the next keyword is not a number.
    assert_lif_refused(
        &lif_with("0 1 0 1 0 1\ngeometry_st", "0 1 0 1\ngeometry_st"),
        "geometry_uv: 'geometry_st' is not a number",
    );
}

#[test]
fn lif_slab_counts_and_ids_are_bounded_by_lightpacks_30() {
    let slabs: Vec<(u32, &str)> = (0..31).map(|id| (id, LIF_SLAB)).collect();
    assert_lif_refused(
        &lif_file(12, &slabs, &[7; 12]),
        "more than 30 slab segments (lightpack's LF_MAXSLABS)",
    );
    // 30 slabs (here sharing one channel) are fine.
    let lif = sslf_io::lif::decode_lif(&lif_file(12, &slabs[..30], &[7; 12]), &Limits::default());
    assert_eq!(lif.unwrap().slabs.len(), 30);
    assert_lif_refused(
        &lif_file(12, &[(30, LIF_SLAB)], &[7; 12]),
        "slab id 30 is not below 30",
    );
    assert_lif_refused(
        &lif_file(12, &[(2, LIF_SLAB), (2, LIF_SLAB)], &[7; 12]),
        "two slabs with id 2",
    );
    assert_lif_refused(&lif_file(12, &[], &[7; 12]), "no slab (bgnsegment slab)");
    let declared = |n: &str| {
        String::from_utf8_lossy(&lif_file(12, &[(0, LIF_SLAB)], &[7; 12]))
            .replace(
                "bgnlightfield 1\n",
                &format!("bgnlightfield 1\nslabs {n}\n"),
            )
            .into_bytes()
    };
    assert!(sslf_io::lif::decode_lif(&declared("1"), &Limits::default()).is_ok());
    assert_lif_refused(
        &declared("2"),
        "slabs 2, but the light field has 1 slab segments",
    );
    assert_lif_refused(
        &declared("99999999999"),
        "slabs 99999999999: more than 30 slabs",
    );
    let mut one = Limits::default();
    one.max_count = 1;
    let two = lif_file(12, &[(0, LIF_SLAB), (1, LIF_SLAB)], &[7; 12]);
    let (name, value, _) = limit_of(sslf_io::lif::decode_lif(&two, &one));
    assert_eq!((name, value), ("max_count", 2));
}
