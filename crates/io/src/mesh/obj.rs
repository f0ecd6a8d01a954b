//! OBJ loading: a streaming pass counting the file's records against the limits, then
//! `tobj` with its material libraries read within what is left of the budget.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{MeshSoup, group_in};
use crate::input::{ByteReader, guard, open_input, read_all};
use crate::limits::Cap;
use crate::{IoError, Limits, Result};

/// Loads an OBJ file as it is (no axis change); polygons are triangulated as fans. Within
/// [`Limits::default()`]; see [`load_obj_with`].
pub fn load_obj(path: &Path) -> Result<MeshSoup> {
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
    /// Per kind of index of a face corner (position, texture coordinate, normal): the line
    /// and value of the first relative (negative) index reaching before the first record,
    /// and the largest positive index with its line.
    before_first: [Option<(u64, i64)>; 3],
    largest: [(u64, u64); 3],
}

/// The kinds of index of a face corner `v/vt/vn`, as the records they name are called.
const CORNER_KINDS: [&str; 3] = ["v", "vt", "vn"];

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
                Some(kind @ ("f" | "l")) => {
                    let mut k = 0u64;
                    for corner in words {
                        k += 1;
                        if kind == "f" {
                            c.corner(corner, n);
                        }
                    }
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
        c.check_indices().map_err(|message| IoError::Obj {
            path: path.to_path_buf(),
            message,
        })?;
        Ok(c)
    }

    /// Notes the indices of the face corner `corner` (`v`, `v/vt`, `v//vn`, `v/vt/vn`) on
    /// line `n`: a relative one reaching before the first record, and the largest positive
    /// one (an index that does not parse is left to the parser, which refuses it).
    fn corner(&mut self, corner: &str, n: u64) {
        let so_far = [self.positions, self.texcoords, self.normals];
        for (k, part) in corner.split('/').enumerate().take(3) {
            let Ok(x) = part.parse::<i64>() else {
                continue;
            };
            if x < 0 && x.unsigned_abs() > so_far[k] && self.before_first[k].is_none() {
                self.before_first[k] = Some((n, x));
            }
            if x > 0 && x as u64 > self.largest[k].0 {
                self.largest[k] = (x as u64, n);
            }
        }
    }

    /// Checks the face indices noted by [`corner`](Self::corner) name records the file has,
    /// for each kind of record it has (`tobj` reads no index of a kind the file has none
    /// of). `tobj` turns a relative index reaching before the first record into one near
    /// 2^64 and overflows multiplying it (a panic, or a wrong record in a build without
    /// overflow checks), as it does a positive index near 2^63.
    fn check_indices(&self) -> std::result::Result<(), String> {
        let counts = [self.positions, self.texcoords, self.normals];
        for (k, kind) in CORNER_KINDS.iter().enumerate() {
            if counts[k] == 0 {
                continue;
            }
            if let Some((line, x)) = self.before_first[k] {
                return Err(format!(
                    "line {line}: face {kind} index {x} reaches before the first {kind} line"
                ));
            }
            let (largest, line) = self.largest[k];
            if largest > counts[k] {
                return Err(format!(
                    "line {line}: face {kind} index {largest}, the file has {} {kind} lines",
                    counts[k]
                ));
            }
        }
        Ok(())
    }

    /// Bytes `tobj` and the conversion to [`MeshSoup`] may hold at once for these records:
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
        let converting = 2 * models + MeshSoup::bytes_for(distinct(self.positions), t);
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
pub fn load_obj_with(path: &Path, limits: &Limits) -> Result<MeshSoup> {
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
    let mut out = MeshSoup::default();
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

#[cfg(test)]
mod tests {
    use crate::mesh::{UpAxis, load_mesh};
    use glam::Vec3;

    /// Face indices naming records the file does not have are errors naming the line, found
    /// by the counting pass: `tobj` overflowed on a relative index reaching before the first
    /// record and on a positive one near 2^63 (found by the obj fuzz target).
    #[test]
    fn face_indices_past_the_records_are_errors_naming_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.obj");
        let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvn 0 0 1\n";
        for (faces, message) in [
            (
                "f 1/-35 2/1 3/1\n",
                "line 7: face vt index -35 reaches before the first vt line",
            ),
            (
                "f 1//1 2//7000000000000000000 3//1\n",
                "line 7: face vn index 7000000000000000000, the file has 1 vn lines",
            ),
            (
                "f 1 2 3\nf 1 2 -4\n",
                "line 8: face v index -4 reaches before the first v line",
            ),
            (
                "f 1 2 3\nf 1 2 4\n",
                "line 8: face v index 4, the file has 3 v lines",
            ),
        ] {
            std::fs::write(&p, format!("{head}{faces}")).unwrap();
            let e = load_mesh(&p, UpAxis::Z).unwrap_err().to_string();
            assert!(e.ends_with(&format!("OBJ: {message}")), "{faces}: {e}");
        }
        // Relative indices within the records, and indices of a kind the file has none of
        // (which tobj ignores), load.
        std::fs::write(
            &p,
            format!("{head}f -3/-2 -2/-1 -1/-1\nf 1//1 2//-1 3//1\n"),
        )
        .unwrap();
        assert!(load_mesh(&p, UpAxis::Z).is_ok());
        std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5/-9 2/5/-9 3/5/-9\n").unwrap();
        assert_eq!(load_mesh(&p, UpAxis::Z).unwrap().triangles.len(), 1);
    }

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
}
