//! glTF 2.0 loading (`.gltf` with its buffers, or `.glb`): the GLB header, the JSON's size
//! and object count, every buffer and accessor checked against the file and the limits
//! before the `gltf` crate reads them, and the node hierarchy walked as disjoint trees.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

use super::{MeshSoup, group_in};
use crate::input::{guard, open_input, read_all};
use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// Loads the triangles of a glTF 2.0 file (`.gltf` with its buffers, or `.glb`) as it is
/// (still +Y up), with node transforms of the default scene applied (all meshes untransformed
/// when the file has no scene). Non-triangle primitives are skipped. Within
/// [`Limits::default()`]; see [`load_gltf_with`].
pub fn load_gltf(path: &Path) -> Result<MeshSoup> {
    load_gltf_with(path, &Limits::default())
}

/// Bytes a parsed glTF document may take per JSON object (every `gltf-json` structure is at
/// most 480 bytes, the root; a node is 224; twice that for vector growth).
const GLTF_BYTES_PER_OBJECT: u64 = 1024;
/// Bytes a parsed glTF document may take per array element or object member (a `String` or
/// a map entry, twice for growth).
const GLTF_BYTES_PER_ELEMENT: u64 = 64;

/// [`load_gltf`] within `limits`. Before anything is parsed into structures, the file must
/// be a regular file within [`Limits::max_file_bytes`], its JSON within
/// [`Limits::max_text_bytes`], and the document its JSON objects make within
/// [`Limits::max_alloc_bytes`]; each buffer must be a regular file (or data URI) holding its
/// declared length. Every accessor read must lie inside its buffer view and buffer; vertices
/// and triangles (each mesh instance counted) are checked against [`Limits::max_vertices`],
/// [`Limits::max_triangles`] and the budget before they are read. The node hierarchy must be
/// disjoint trees, as the glTF specification requires: a node reached twice (a cycle, or a
/// node with two parents) is an error naming it.
pub fn load_gltf_with(path: &Path, limits: &Limits) -> Result<MeshSoup> {
    let gltf_err = |message: String| IoError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let data = {
        let (file, len) = open_input(path, limits, Cap::FileBytes)?;
        read_all(path, file, len)?
    };
    let json: &[u8] = if data.starts_with(b"glTF") {
        glb_json_chunk(&data).map_err(gltf_err)?
    } else {
        &data
    };
    limits.check(path, Cap::TextBytes, "JSON", json.len() as u64)?;
    let (objects, elements) = count_json(json).map_err(|source| IoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    // The file, the BIN chunk's copy, and the document.
    let mut used = (2 * data.len() as u64)
        .saturating_add(objects.saturating_mul(GLTF_BYTES_PER_OBJECT))
        .saturating_add(elements.saturating_mul(GLTF_BYTES_PER_ELEMENT))
        .saturating_add(json.len() as u64);
    limits.check(
        path,
        Cap::AllocBytes,
        format_args!("the document ({objects} JSON objects, {elements} members and elements)"),
        used,
    )?;
    let gltf::Gltf { document, blob } = guard(path, "glTF", || {
        // Validated after the accessor indices its validation trusts are checked.
        let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(&data)
            .map_err(|e| gltf_err(e.to_string()))?;
        check_primitive_accessors(document.as_json()).map_err(gltf_err)?;
        let document =
            gltf::Document::from_json(document.into_json()).map_err(|e| gltf_err(e.to_string()))?;
        let gltf = gltf::Gltf { document, blob };
        Ok(gltf)
    })?;
    drop(data);
    let buffers = load_gltf_buffers(path, &document, blob, limits, &mut used)?;
    guard(path, "glTF", || {
        gltf_triangles(path, &document, &buffers, limits, used)
    })
}

/// Checks that every accessor a mesh primitive names (its attributes and indices) exists:
/// `gltf-json`'s validation looks up the `POSITION` accessor unchecked, and panics on an
/// index past the accessors.
fn check_primitive_accessors(root: &gltf::json::Root) -> std::result::Result<(), String> {
    let n = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let named = prim
                .attributes
                .values()
                .map(|a| ("an attribute", a.value()))
                .chain(prim.indices.iter().map(|a| ("indices", a.value())));
            for (what, k) in named {
                if k >= n {
                    return Err(format!(
                        "mesh {m} primitive {p}: {what} names accessor {k}, the file has {n}"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The JSON chunk of a binary glTF file, after checking the header's lengths (which the
/// `gltf` crate would trust).
fn glb_json_chunk(data: &[u8]) -> std::result::Result<&[u8], String> {
    let u32_at = |k: usize| {
        data.get(k..k + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let total = u32_at(8).ok_or("GLB: truncated header")? as usize;
    if total < 20 || total > data.len() {
        return Err(format!(
            "GLB: header length {total} is not in 20 … {} (the file's size)",
            data.len()
        ));
    }
    let len = u32_at(12).ok_or("GLB: truncated chunk header")? as usize;
    if data.get(16..20) != Some(b"JSON") {
        return Err("GLB: the first chunk is not JSON".into());
    }
    data.get(20..20usize.saturating_add(len))
        .filter(|_| 20 + len <= total)
        .ok_or_else(|| format!("GLB: JSON chunk of {len} bytes overruns the file"))
}

/// Counts the objects, and the object members and array elements, of a JSON text without
/// building it (serde_json's depth limit of 128 applies).
fn count_json(json: &[u8]) -> std::result::Result<(u64, u64), serde_json::Error> {
    use serde::de::{DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
    use std::cell::Cell;
    #[derive(Clone, Copy)]
    struct Counter<'a>(&'a Cell<(u64, u64)>);
    impl<'de> DeserializeSeed<'de> for Counter<'_> {
        type Value = ();
        fn deserialize<D: serde::Deserializer<'de>>(
            self,
            d: D,
        ) -> std::result::Result<(), D::Error> {
            d.deserialize_any(self)
        }
    }
    impl<'de> Visitor<'de> for Counter<'_> {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("any JSON value")
        }
        fn visit_bool<E>(self, _: bool) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_i64<E>(self, _: i64) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_u64<E>(self, _: u64) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_f64<E>(self, _: f64) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_str<E>(self, _: &str) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_unit<E>(self) -> std::result::Result<(), E> {
            Ok(())
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<(), A::Error> {
            while seq.next_element_seed(self)?.is_some() {
                let (o, e) = self.0.get();
                self.0.set((o, e + 1));
            }
            Ok(())
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<(), A::Error> {
            let (o, e) = self.0.get();
            self.0.set((o + 1, e));
            while map.next_key::<IgnoredAny>()?.is_some() {
                map.next_value_seed(self)?;
                let (o, e) = self.0.get();
                self.0.set((o, e + 1));
            }
            Ok(())
        }
    }
    let counts = Cell::new((0, 0));
    let mut de = serde_json::Deserializer::from_slice(json);
    Counter(&counts).deserialize(&mut de)?;
    de.end()?;
    Ok(counts.get())
}

/// Percent-decodes a relative URI (`%20` → space); `None` when the result is not UTF-8 or
/// an escape is malformed.
fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut k = 0;
    while k < b.len() {
        if b[k] == b'%' {
            let hex = std::str::from_utf8(b.get(k + 1..k + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            k += 3;
        } else {
            out.push(b[k]);
            k += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Loads every buffer of a glTF document: the GLB blob, data URIs, and files (regular files
/// within [`Limits::max_file_bytes`] and the budget left, `used` counting what is held).
fn load_gltf_buffers(
    path: &Path,
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    limits: &Limits,
    used: &mut u64,
) -> Result<Vec<gltf::buffer::Data>> {
    let gltf_err = |message: String| IoError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::new();
    for buffer in document.buffers() {
        let k = buffer.index();
        let mut bytes = match buffer.source() {
            gltf::buffer::Source::Bin => blob
                .take()
                .ok_or_else(|| gltf_err(format!("buffer {k}: no BIN chunk")))?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                gltf::buffer::Data::from_source(buffer.source(), None)
                    .map_err(|e| gltf_err(format!("buffer {k}: {e}")))?
                    .0
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = if let Some(rest) =
                    uri.strip_prefix("file://").or(uri.strip_prefix("file:"))
                {
                    PathBuf::from(rest)
                } else if uri.contains(':') {
                    return Err(gltf_err(format!(
                        "buffer {k}: unsupported URI scheme in {uri:?}"
                    )));
                } else {
                    let rel = percent_decode(uri)
                        .ok_or_else(|| gltf_err(format!("buffer {k}: malformed URI {uri:?}")))?;
                    base.join(rel)
                };
                let (f, n) = open_input(&file, limits, Cap::FileBytes)?;
                limits.check(
                    &file,
                    Cap::AllocBytes,
                    format_args!("buffer {k} of {}, with what is loaded", path.display()),
                    used.saturating_add(n),
                )?;
                read_all(&file, f, n)?
            }
        };
        if bytes.len() < buffer.length() {
            return Err(gltf_err(format!(
                "buffer {k}: {} bytes, {} declared",
                bytes.len(),
                buffer.length()
            )));
        }
        *used = used.saturating_add(bytes.len() as u64);
        while bytes.len() % 4 != 0 {
            bytes.push(0);
        }
        buffers.push(gltf::buffer::Data(bytes));
    }
    Ok(buffers)
}

/// Checks that `count` elements of `elem` bytes from `offset` in `view` lie inside the view,
/// and the view inside its buffer.
fn check_view(
    what: &str,
    view: &gltf::buffer::View<'_>,
    offset: usize,
    count: usize,
    elem: usize,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(), String> {
    let v = view.index();
    let stride = view.stride().unwrap_or(elem);
    if count == 0 || stride < elem {
        return Err(format!(
            "{what}: count {count}, stride {stride} (need ≥ 1 and ≥ {elem})"
        ));
    }
    let need = (count - 1)
        .checked_mul(stride)
        .and_then(|n| n.checked_add(elem))
        .and_then(|n| n.checked_add(offset));
    if need.is_none_or(|n| n > view.length()) {
        return Err(format!(
            "{what}: {count} elements of {elem} bytes (stride {stride}) from offset {offset} \
             do not fit in buffer view {v} of {} bytes",
            view.length()
        ));
    }
    let b = view.buffer().index();
    let held = buffers.get(b).map_or(0, |d| d.0.len());
    if view
        .offset()
        .checked_add(view.length())
        .is_none_or(|end| end > held)
    {
        return Err(format!(
            "buffer view {v} ({} bytes from {}) does not fit in buffer {b} of {held} bytes",
            view.length(),
            view.offset()
        ));
    }
    Ok(())
}

/// Checks an accessor a primitive reads as `elem`-byte elements (including its sparse
/// parts) lies in its buffers; `false` when it has no data to read (no view, no sparse).
fn check_accessor(
    what: &str,
    acc: &gltf::Accessor<'_>,
    elem: usize,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<bool, String> {
    let what = format!("{what} (accessor {})", acc.index());
    if let Some(view) = acc.view() {
        check_view(&what, &view, acc.offset(), acc.count(), elem, buffers)?;
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        if n > acc.count() {
            return Err(format!(
                "{what}: {n} sparse values for {} elements",
                acc.count()
            ));
        }
        let idx = sparse.indices();
        let idx_size = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        check_view(&what, &idx.view(), idx.offset(), n, idx_size, buffers)?;
        let val = sparse.values();
        check_view(&what, &val.view(), val.offset(), n, elem, buffers)?;
        return Ok(true);
    }
    Ok(acc.view().is_some())
}

/// The triangles of a loaded glTF document (see [`load_gltf_with`]); `used` bytes are
/// already held.
fn gltf_triangles(
    path: &Path,
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    limits: &Limits,
    used: u64,
) -> Result<MeshSoup> {
    use gltf::accessor::{DataType, Dimensions};
    let gltf_err = |message: String| IoError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let mut out = MeshSoup::default();
    let mut groups = HashMap::new();
    let (mut vertices, mut triangles) = (0u64, 0u64);
    let mut add_mesh = |mesh: gltf::Mesh<'_>, m: Mat4, out: &mut MeshSoup| -> Result<()> {
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let what = format!("mesh {} primitive {}", mesh.index(), prim.index());
            let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
                continue;
            };
            if pos_acc.dimensions() != Dimensions::Vec3 || pos_acc.data_type() != DataType::F32 {
                return Err(gltf_err(format!("{what}: POSITION is not float VEC3")));
            }
            if !check_accessor(&format!("{what} POSITION"), &pos_acc, 12, buffers)
                .map_err(gltf_err)?
            {
                continue;
            }
            let idx_acc = prim.indices();
            if let Some(a) = &idx_acc {
                let size = match (a.dimensions(), a.data_type()) {
                    (Dimensions::Scalar, DataType::U8) => 1,
                    (Dimensions::Scalar, DataType::U16) => 2,
                    (Dimensions::Scalar, DataType::U32) => 4,
                    _ => {
                        return Err(gltf_err(format!(
                            "{what}: indices are not unsigned scalars"
                        )));
                    }
                };
                if !check_accessor(&format!("{what} indices"), a, size, buffers)
                    .map_err(gltf_err)?
                {
                    return Err(gltf_err(format!("{what}: indices have no data")));
                }
            }
            let n_pos = pos_acc.count() as u64;
            let n_idx = idx_acc.as_ref().map_or(n_pos, |a| a.count() as u64);
            vertices += n_pos;
            triangles += n_idx / 3;
            limits.check(
                path,
                Cap::Vertices,
                "vertices (mesh instances counted)",
                vertices,
            )?;
            limits.check(
                path,
                Cap::Triangles,
                "triangles (mesh instances counted)",
                triangles,
            )?;
            limits.check(
                path,
                Cap::AllocBytes,
                format_args!("{vertices} vertices and {triangles} triangles, with the buffers"),
                used.saturating_add(MeshSoup::bytes_for(vertices, triangles))
                    .saturating_add(4 * n_idx),
            )?;
            let mat = prim.material();
            let name = match (mat.name(), mat.index()) {
                (Some(n), _) => n.to_string(),
                (None, Some(k)) => format!("material{k}"),
                (None, None) => "default".to_string(),
            };
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(pos) = reader.read_positions() else {
                continue;
            };
            let base = out.positions.len() as u32;
            out.positions
                .extend(pos.map(|p| m.transform_point3(Vec3::from_array(p))));
            let n = out.positions.len() as u32 - base;
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n).collect(),
            };
            if idx.iter().any(|&i| i >= n) {
                return Err(IoError::invalid(path, "glTF index out of range"));
            }
            let g = group_in(out, &mut groups, &name);
            let flip = m.determinant() < 0.0;
            for t in idx.chunks_exact(3) {
                let tri = if flip {
                    [t[0] + base, t[2] + base, t[1] + base]
                } else {
                    [t[0] + base, t[1] + base, t[2] + base]
                };
                out.triangles.push(tri);
                out.triangle_groups.push(g);
            }
        }
        Ok(())
    };
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next());
    match scene {
        Some(scene) => {
            // Depth first, children after their parent in the order of the old stack walk;
            // `state` marks each node unvisited (0), on the current path (1) or done (2).
            enum Step<'a> {
                Enter(gltf::Node<'a>, Mat4),
                Exit(usize),
            }
            let mut state = vec![0u8; document.nodes().len()];
            let mut stack: Vec<Step<'_>> = scene
                .nodes()
                .map(|n| Step::Enter(n, Mat4::IDENTITY))
                .collect();
            while let Some(step) = stack.pop() {
                let (node, parent) = match step {
                    Step::Exit(k) => {
                        state[k] = 2;
                        continue;
                    }
                    Step::Enter(node, parent) => (node, parent),
                };
                let k = node.index();
                match state[k] {
                    1 => {
                        return Err(gltf_err(format!(
                            "node {k} is its own descendant (a cycle in the node hierarchy)"
                        )));
                    }
                    2 => {
                        return Err(gltf_err(format!(
                            "node {k} is reached twice in scene {} (a second parent, or listed \
                             twice): node hierarchies must be disjoint trees",
                            scene.index()
                        )));
                    }
                    _ => state[k] = 1,
                }
                let m = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
                if let Some(mesh) = node.mesh() {
                    add_mesh(mesh, m, &mut out)?;
                }
                stack.push(Step::Exit(k));
                stack.extend(node.children().map(|c| Step::Enter(c, m)));
            }
        }
        None => {
            for mesh in document.meshes() {
                add_mesh(mesh, Mat4::IDENTITY, &mut out)?;
            }
        }
    }
    out.validate(path)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{UpAxis, load_mesh};

    #[test]
    fn gltf_triangle_with_node_translation_is_rotated_to_z_up() {
        let dir = tempfile::tempdir().unwrap();
        // One triangle (0,0,0) (1,0,0) (0,1,0), node translated by (0, 2, 0) in glTF's +Y-up frame.
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(dir.path().join("t.bin"), &bin).unwrap();
        let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
          "nodes":[{"mesh":0,"translation":[0,2,0]}],
          "meshes":[{"primitives":[{"attributes":{"POSITION":0},"material":0}]}],
          "materials":[{"name":"paint"}],
          "buffers":[{"uri":"t.bin","byteLength":36}],
          "bufferViews":[{"buffer":0,"byteLength":36}],
          "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
             "min":[0,0,0],"max":[1,1,0]}]}"#;
        let p = dir.path().join("t.gltf");
        std::fs::write(&p, json).unwrap();
        let m = load_mesh(&p, UpAxis::Y).unwrap();
        assert_eq!(m.groups, vec!["paint"]);
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        // glTF (0,2,0) is 2 m up: world (0,0,2); glTF (0,3,0) → (0,0,3).
        assert_eq!(m.positions[0], Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(m.positions[2], Vec3::new(0.0, 0.0, 3.0));
    }

    #[test]
    fn gltf_document_structures_fit_the_per_object_estimate() {
        use gltf::json;
        let sizes = [
            std::mem::size_of::<json::Node>(),
            std::mem::size_of::<json::Accessor>(),
            std::mem::size_of::<json::Mesh>(),
            std::mem::size_of::<json::mesh::Primitive>(),
            std::mem::size_of::<json::Material>(),
            std::mem::size_of::<json::Buffer>(),
            std::mem::size_of::<json::buffer::View>(),
            std::mem::size_of::<json::Scene>(),
            std::mem::size_of::<json::Texture>(),
            std::mem::size_of::<json::Image>(),
            std::mem::size_of::<json::Camera>(),
            std::mem::size_of::<json::Animation>(),
            std::mem::size_of::<json::Skin>(),
            std::mem::size_of::<json::Root>(),
        ];
        // Twice the largest (a vector's spare capacity) within the per-object charge.
        let largest = *sizes.iter().max().unwrap() as u64;
        assert!(2 * largest <= GLTF_BYTES_PER_OBJECT, "{sizes:?}");
        assert_eq!(
            count_json(br#"{"a":[1,{"b":"x"},[]],"c":{}}"#).unwrap(),
            (3, 6)
        );
    }

    /// A primitive naming an accessor the file does not have is an error naming it (the
    /// `gltf` crate's validation panicked on it: a crash under the fuzzer, and before only
    /// "decoder failed" through the guard).
    #[test]
    fn a_primitive_naming_a_missing_accessor_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.gltf");
        for (json, named) in [
            (
                r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#,
                "an attribute names accessor 0, the file has 0",
            ),
            (
                r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":3}]}],
                "accessors":[{"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}]}"#,
                "indices names accessor 3, the file has 1",
            ),
        ] {
            std::fs::write(&p, json).unwrap();
            let e = load_gltf(&p).unwrap_err().to_string();
            assert!(
                e.ends_with(&format!("glTF: mesh 0 primitive 0: {named}")),
                "{e}"
            );
        }
    }

    #[test]
    fn glb_with_its_bin_chunk_loads() {
        let dir = tempfile::tempdir().unwrap();
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let mut json =
            br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
          "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
          "buffers":[{"byteLength":36}],"bufferViews":[{"buffer":0,"byteLength":36}],
          "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
             "min":[0,0,0],"max":[1,1,0]}]}"#
                .to_vec();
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
        let p = dir.path().join("t.glb");
        std::fs::write(&p, &glb).unwrap();
        let m = load_mesh(&p, UpAxis::Y).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.groups, vec!["default"]);
        assert_eq!(m.positions[2], Vec3::new(0.0, 0.0, 1.0));
        // Truncated: the header's length overruns the file.
        std::fs::write(&p, &glb[..glb.len() - 4]).unwrap();
        let e = load_mesh(&p, UpAxis::Y).unwrap_err().to_string();
        assert!(e.contains("GLB: header length"), "{e}");
    }

    #[test]
    fn gltf_buffers_from_data_uris_and_percent_encoded_names() {
        let dir = tempfile::tempdir().unwrap();
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let json = |uri: &str| {
            format!(
                r#"{{"asset":{{"version":"2.0"}},
                  "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
                  "buffers":[{{"uri":"{uri}","byteLength":36}}],
                  "bufferViews":[{{"buffer":0,"byteLength":36}}],
                  "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                     "min":[0,0,0],"max":[1,1,0]}}]}}"#
            )
        };
        // Standard base64 of the 36 bytes.
        const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let b64: String = bin
            .chunks(3)
            .flat_map(|c| {
                let n = (c[0] as u32) << 16 | (c[1] as u32) << 8 | c[2] as u32;
                (0..4).map(move |k| ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char)
            })
            .collect();
        let p = dir.path().join("t.gltf");
        std::fs::write(
            &p,
            json(&format!("data:application/octet-stream;base64,{b64}")),
        )
        .unwrap();
        assert_eq!(load_gltf(&p).unwrap().triangles, vec![[0, 1, 2]]);
        std::fs::write(dir.path().join("a b.bin"), &bin).unwrap();
        std::fs::write(&p, json("a%20b.bin")).unwrap();
        assert_eq!(load_gltf(&p).unwrap().triangles, vec![[0, 1, 2]]);
        assert_eq!(
            percent_decode("a%20b%2Fc.bin").as_deref(),
            Some("a b/c.bin")
        );
        assert_eq!(percent_decode("%FF"), None);
        assert_eq!(percent_decode("%2"), None);
        std::fs::write(&p, json("http://example.invalid/t.bin")).unwrap();
        let e = load_gltf(&p).unwrap_err().to_string();
        assert!(e.contains("unsupported URI scheme"), "{e}");
    }
}
