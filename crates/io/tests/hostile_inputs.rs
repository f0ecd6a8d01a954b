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
            r#"{{"name":"v","object":{{"path":"b.obj"}},"albedo":[0.5,0.5,0.5],"spp":{spp},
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
            let file = SceneFile::resolve(p, &v.object.path);
            sslf_io::scene::load_mesh_ref(&file, &v.object).unwrap();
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
