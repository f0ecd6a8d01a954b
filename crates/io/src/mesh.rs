//! Triangle meshes from OBJ (through `tobj`) and glTF 2.0 (through `gltf`), as plain vectors
//! in the +Z-up world frame of conventions.md §1.
//!
//! Each triangle carries a *group*: the name its material is looked up by in the scene file.
//! For OBJ the group is the `usemtl` material name when the MTL library loads, else the
//! `o`/`g` object name; for glTF it is the primitive's material name (or `material<N>`, or
//! `default` without one).

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use crate::input::{ByteReader, guard, open_input, read_all};
use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// The up axis of a mesh file. Version-1 scenes are +Z up; a +Y-up file is rotated by +90°
/// about +X, so that file +Y becomes world +Z and file +Z becomes world −Y (a rotation:
/// handedness and winding are kept).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum UpAxis {
    /// +Z up: used as is.
    #[default]
    #[serde(rename = "+z")]
    Z,
    /// +Y up (glTF, many OBJ exports).
    #[serde(rename = "+y")]
    Y,
}

impl UpAxis {
    /// Maps a point or direction of a file with this up axis into the +Z-up frame.
    pub fn to_z_up(self, p: Vec3) -> Vec3 {
        match self {
            UpAxis::Z => p,
            UpAxis::Y => Vec3::new(p.x, -p.z, p.y),
        }
    }
}

/// A triangle soup with a group (material key) per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions (world frame after [`load_mesh`]'s up-axis rotation).
    pub positions: Vec<Vec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
    /// Index into `groups` for each triangle.
    pub triangle_groups: Vec<u32>,
    /// Group (material) names.
    pub groups: Vec<String>,
}

impl MeshData {
    /// Index of the group named `name`, adding it if new.
    pub fn group_index(&mut self, name: &str) -> u32 {
        if let Some(k) = self.groups.iter().position(|g| g == name) {
            return k as u32;
        }
        self.groups.push(name.to_string());
        (self.groups.len() - 1) as u32
    }

    /// Appends `other`, re-indexing its vertices and merging groups by name.
    pub fn append(&mut self, other: &MeshData) {
        let mut index = group_map(&self.groups);
        self.append_with(other, &mut index);
    }

    /// [`append`](Self::append) with `index` mapping each of `self.groups` to its index, kept
    /// up to date (so appending many meshes does not search the group list each time).
    pub(crate) fn append_with(&mut self, other: &MeshData, index: &mut HashMap<String, u32>) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        let remap: Vec<u32> = other
            .groups
            .iter()
            .map(|g| group_in(self, index, g))
            .collect();
        self.triangles.reserve(other.triangles.len());
        self.triangle_groups.reserve(other.triangles.len());
        for (t, &g) in other.triangles.iter().zip(&other.triangle_groups) {
            self.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            self.triangle_groups.push(remap[g as usize]);
        }
    }

    /// Bytes the vectors of a mesh of `vertices` and `triangles` take, with room for their
    /// growth (at most twice the length).
    pub(crate) fn bytes_for(vertices: u64, triangles: u64) -> u64 {
        2 * (vertices.saturating_mul(12) + triangles.saturating_mul(16))
    }

    /// Applies `p ↦ m · p` to every position (a similarity or any affine map; a map with a
    /// negative determinant flips each triangle's winding back so fronts stay fronts).
    pub fn transform(&mut self, m: Mat4) {
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        if m.determinant() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }

    /// Checks indices are in range and positions finite, naming `path` in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let n = self.positions.len() as u32;
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i >= n)) {
            return Err(IoError::invalid(
                path,
                format!("triangle {t:?} indexes past {n} vertices"),
            ));
        }
        if self.positions.iter().any(|p| !p.is_finite()) {
            return Err(IoError::invalid(path, "non-finite vertex position"));
        }
        if self.triangle_groups.len() != self.triangles.len()
            || self
                .triangle_groups
                .iter()
                .any(|&g| g as usize >= self.groups.len())
        {
            return Err(IoError::invalid(path, "bad triangle groups"));
        }
        Ok(())
    }
}

/// Index of each group name of `groups`.
pub(crate) fn group_map(groups: &[String]) -> HashMap<String, u32> {
    groups
        .iter()
        .enumerate()
        .map(|(k, g)| (g.clone(), k as u32))
        .collect()
}

/// [`MeshData::group_index`] through `index` (the map of `mesh.groups`), in constant time.
fn group_in(mesh: &mut MeshData, index: &mut HashMap<String, u32>, name: &str) -> u32 {
    if let Some(&k) = index.get(name) {
        return k;
    }
    let k = mesh.groups.len() as u32;
    mesh.groups.push(name.to_string());
    index.insert(name.to_string(), k);
    k
}

/// Loads an OBJ (`.obj`) or glTF (`.gltf`, `.glb`) file, chosen by extension, and rotates it
/// from `up` into +Z up. glTF is +Y up by definition: pass [`UpAxis::Y`] for it. Within
/// [`Limits::default()`]; see [`load_mesh_with`].
pub fn load_mesh(path: &Path, up: UpAxis) -> Result<MeshData> {
    load_mesh_with(path, up, &Limits::default())
}

/// [`load_mesh`] within `limits` ([`load_obj_with`], [`load_gltf_with`]).
pub fn load_mesh_with(path: &Path, up: UpAxis, limits: &Limits) -> Result<MeshData> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let mut mesh = match ext.as_str() {
        "obj" => load_obj_with(path, limits)?,
        "gltf" | "glb" => load_gltf_with(path, limits)?,
        _ => {
            return Err(IoError::invalid(
                path,
                "unknown mesh format (expected .obj, .gltf or .glb)",
            ));
        }
    };
    for p in &mut mesh.positions {
        *p = up.to_z_up(*p);
    }
    mesh.validate(path)?;
    Ok(mesh)
}

/// Loads an OBJ file as it is (no axis change); polygons are triangulated as fans. Within
/// [`Limits::default()`]; see [`load_obj_with`].
pub fn load_obj(path: &Path) -> Result<MeshData> {
    load_obj_with(path, &Limits::default())
}

/// Longest OBJ line accepted (a face of tens of thousands of corners).
const OBJ_MAX_LINE: usize = 1 << 20;

/// What a pass over an OBJ file counts before it is parsed.
#[derive(Debug, Default)]
struct ObjCounts {
    /// `v` lines, and those with an RGB colour.
    positions: u64,
    colors: u64,
    /// `vt` and `vn` lines.
    texcoords: u64,
    normals: u64,
    /// `f` and `l` lines and their corners.
    faces: u64,
    corners: u64,
    /// Corners of faces of more than four (stored apart by the parser).
    polygon_corners: u64,
    /// Triangles after fan triangulation (`l` lines of three or more points are
    /// triangulated too by `tobj`).
    triangles: u64,
    /// `o`, `g` and `usemtl` lines: each may start a new model.
    models: u64,
    /// `mtllib` lines.
    mtllibs: u64,
}

impl ObjCounts {
    /// Counts the records of an OBJ file without storing any, in one streaming pass
    /// (lines split as `tobj` splits them).
    fn scan(path: &Path, input: impl Read) -> Result<ObjCounts> {
        let mut r = ByteReader::new(input);
        let mut c = ObjCounts::default();
        let mut line = Vec::new();
        let mut n = 0u64;
        while r
            .read_line(&mut line, OBJ_MAX_LINE)
            .map_err(|e| IoError::Obj {
                path: path.to_path_buf(),
                message: format!("line {}: {e}", n + 1),
            })?
        {
            n += 1;
            let Ok(text) = std::str::from_utf8(&line) else {
                return Err(IoError::Obj {
                    path: path.to_path_buf(),
                    message: format!("line {n} is not UTF-8"),
                });
            };
            let mut words = text.split_whitespace();
            match words.next() {
                Some("v") => {
                    c.positions += 1;
                    if words.count() >= 6 {
                        c.colors += 1;
                    }
                }
                Some("vt") => c.texcoords += 1,
                Some("vn") => c.normals += 1,
                Some("f") | Some("l") => {
                    let k = words.count() as u64;
                    c.faces += 1;
                    c.corners += k;
                    if k > 4 {
                        c.polygon_corners += k;
                    }
                    c.triangles += k.saturating_sub(2);
                }
                Some("o") | Some("g") | Some("usemtl") => c.models += 1,
                Some("mtllib") => c.mtllibs += 1,
                _ => {}
            }
        }
        Ok(c)
    }

    /// Bytes `tobj` and the conversion to [`MeshData`] may hold at once for these records:
    /// while parsing, the attribute arrays, the face list (104 bytes a face, 24 a corner of
    /// a polygon) and the models' index arrays and per-vertex maps; then the models and the
    /// result. Every vector is counted with room for its growth (twice its length), so this
    /// bounds the peak: about 400 bytes a triangle for a smooth mesh, where 190 are measured.
    fn bytes(&self) -> u64 {
        let m = self.models + 1;
        let t = self.triangles;
        // A model's distinct vertices are at most its corners and at most the records.
        let distinct = |records: u64| (3 * t).min(records.saturating_mul(m));
        let attributes =
            12 * self.positions + 12 * self.colors + 8 * self.texcoords + 12 * self.normals;
        let faces = 104 * self.faces + 24 * self.polygon_corners;
        let models = 36 * t
            + (12 + 40) * distinct(self.positions)
            + (8 + 40) * distinct(self.texcoords)
            + (12 + 40) * distinct(self.normals);
        let parsing = 2 * (attributes + faces + models);
        let converting = 2 * models + MeshData::bytes_for(distinct(self.positions), t);
        parsing.max(converting)
    }
}

/// Bytes `tobj` may allocate per byte of an `.mtl` library (a material record of a few
/// bytes becomes a structure of hundreds).
const MTL_BYTES_PER_BYTE: u64 = 64;

/// [`load_obj`] within `limits`. A first streaming pass counts the file's vertices,
/// faces and triangles (after fan triangulation); they are checked against
/// [`Limits::max_vertices`], [`Limits::max_triangles`], [`Limits::max_count`] (`mtllib`
/// lines) and the parse's estimated memory against [`Limits::max_alloc_bytes`] before the
/// parser runs. A material library is loaded once however often it is named, only if it is
/// a regular file (else it is skipped, as a missing one is), and must be within
/// [`Limits::max_text_bytes`] and the budget left.
pub fn load_obj_with(path: &Path, limits: &Limits) -> Result<MeshData> {
    let obj_err = |message: String| IoError::Obj {
        path: path.to_path_buf(),
        message,
    };
    let (file, len) = open_input(path, limits, Cap::FileBytes)?;
    let counts = ObjCounts::scan(path, (&file).take(len))?;
    limits.check(path, Cap::Vertices, "v lines", counts.positions)?;
    limits.check(
        path,
        Cap::Triangles,
        "triangles of the f lines (polygons as fans)",
        counts.triangles,
    )?;
    limits.check(path, Cap::Count, "mtllib lines", counts.mtllibs)?;
    let parse_bytes = counts.bytes();
    limits.check(
        path,
        Cap::AllocBytes,
        format_args!(
            "parsing {} vertices, {} faces and {} triangles",
            counts.positions, counts.faces, counts.triangles
        ),
        parse_bytes,
    )?;
    // Material libraries: each file read once (within the budget left), its error kept.
    let mtl_error: RefCell<Option<IoError>> = RefCell::new(None);
    let mtl_seen: RefCell<HashSet<PathBuf>> = RefCell::new(HashSet::new());
    let mtl_bytes = RefCell::new(0u64);
    let load_mtl = |name: &Path| -> tobj::MTLLoadResult {
        let full = match path.parent() {
            Some(parent) => parent.join(name),
            None => name.to_path_buf(),
        };
        if mtl_error.borrow().is_some() || !mtl_seen.borrow_mut().insert(full.clone()) {
            return Ok(Default::default());
        }
        let left = limits.less(0, 0, parse_bytes.saturating_add(*mtl_bytes.borrow()));
        let read = open_input(&full, &left, Cap::TextBytes).and_then(|(f, n)| {
            let parsed = n.saturating_mul(MTL_BYTES_PER_BYTE);
            left.check(&full, Cap::AllocBytes, "material library (parsed)", parsed)?;
            *mtl_bytes.borrow_mut() += parsed;
            read_all(&full, f, n)
        });
        match read {
            Ok(data) => tobj::load_mtl_buf(&mut &data[..]),
            Err(e @ IoError::Limit { .. }) => {
                *mtl_error.borrow_mut() = Some(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
            // A library that is missing, unreadable or not a regular file (a device, which
            // tobj's own loader would read without end) is skipped, as tobj skips a
            // missing one: the groups fall back to object names.
            Err(_) => Err(tobj::LoadError::OpenFileFailed),
        }
    };
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    (&file)
        .seek(std::io::SeekFrom::Start(0))
        .map_err(|e| IoError::file(path, e))?;
    let mut reader = std::io::BufReader::new((&file).take(len));
    let parsed = guard(path, "OBJ", || {
        tobj::load_obj_buf(&mut reader, &opts, load_mtl).map_err(|e| obj_err(e.to_string()))
    });
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, materials) = parsed?;
    let materials = materials.unwrap_or_default();
    let mut out = MeshData::default();
    let mut index = HashMap::new();
    for model in &models {
        let m = &model.mesh;
        if m.positions.len() % 3 != 0 || m.indices.len() % 3 != 0 {
            return Err(obj_err(format!(
                "object {:?}: malformed arrays",
                model.name
            )));
        }
        let name = m
            .material_id
            .and_then(|k| materials.get(k))
            .map(|mat| mat.name.as_str())
            .unwrap_or(&model.name);
        let g = group_in(&mut out, &mut index, name);
        let base = out.positions.len() as u32;
        out.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2])),
        );
        for t in m.indices.chunks_exact(3) {
            out.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            out.triangle_groups.push(g);
        }
    }
    out.validate(path)?;
    Ok(out)
}

/// Loads the triangles of a glTF 2.0 file (`.gltf` with its buffers, or `.glb`) as it is
/// (still +Y up), with node transforms of the default scene applied (all meshes untransformed
/// when the file has no scene). Non-triangle primitives are skipped. Within
/// [`Limits::default()`]; see [`load_gltf_with`].
pub fn load_gltf(path: &Path) -> Result<MeshData> {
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
pub fn load_gltf_with(path: &Path, limits: &Limits) -> Result<MeshData> {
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
        gltf::Gltf::from_slice(&data).map_err(|e| gltf_err(e.to_string()))
    })?;
    drop(data);
    let buffers = load_gltf_buffers(path, &document, blob, limits, &mut used)?;
    guard(path, "glTF", || {
        gltf_triangles(path, &document, &buffers, limits, used)
    })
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
) -> Result<MeshData> {
    use gltf::accessor::{DataType, Dimensions};
    let gltf_err = |message: String| IoError::Gltf {
        path: path.to_path_buf(),
        message,
    };
    let mut out = MeshData::default();
    let mut groups = HashMap::new();
    let (mut vertices, mut triangles) = (0u64, 0u64);
    let mut add_mesh = |mesh: gltf::Mesh<'_>, m: Mat4, out: &mut MeshData| -> Result<()> {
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
                used.saturating_add(MeshData::bytes_for(vertices, triangles))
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

impl MeshData {
    /// The triangles as an `sslf_model` mesh (vertex normals computed from the geometry).
    pub fn to_model_mesh(&self) -> sslf_model::Mesh {
        let mut m = sslf_model::Mesh {
            positions: self.positions.clone(),
            normals: Vec::new(),
            triangles: self.triangles.clone(),
        };
        m.compute_vertex_normals();
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_groups_by_object_name_and_fans_quads() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        std::fs::write(
            &p,
            "o floor\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\no lamp\nv 0 0 1\nv 0 1 1\nv 1 0 1\nf 5 6 7\n",
        )
        .unwrap();
        let m = load_mesh(&p, UpAxis::Z).unwrap();
        assert_eq!(m.groups, vec!["floor", "lamp"]);
        assert_eq!(m.triangles.len(), 3);
        assert_eq!(m.triangle_groups, vec![0, 0, 1]);
        assert_eq!(
            m.positions[m.triangles[2][0] as usize],
            Vec3::new(0.0, 0.0, 1.0)
        );
    }

    #[test]
    fn y_up_rotation_maps_y_to_z_and_keeps_handedness() {
        let r = |v| UpAxis::Y.to_z_up(v);
        assert_eq!(r(Vec3::Y), Vec3::Z);
        assert_eq!(r(Vec3::Z), -Vec3::Y);
        assert_eq!(r(Vec3::X), Vec3::X);
        // A rotation keeps the cross product: r(a) × r(b) = r(a × b).
        let (a, b) = (Vec3::new(1.0, 2.0, 3.0), Vec3::new(-2.0, 0.5, 1.0));
        assert!((r(a).cross(r(b)) - r(a.cross(b))).length() < 1e-6);
    }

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
    fn bad_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        std::fs::write(&p, "v 0 0 0\nf 1 2 3\n").unwrap();
        assert!(load_mesh(&p, UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("missing.obj"), UpAxis::Z).is_err());
        assert!(load_mesh(&dir.path().join("a.stl"), UpAxis::Z).is_err());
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
