//! The checks of a scene file's values, and of its counts and sizes against [`Limits`],
//! before anything is loaded or rendered.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::Vec3;

use super::types::{CaptureSpec, Material, ProbeFormat, SceneFile};
use super::{SCENE_FORMAT, SCENE_VERSION};
use crate::limits::{Cap, RGB_F32_BYTES};
use crate::{IoError, Limits, Result};

fn finite3(v: &[f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_name(path: &Path, what: &str, name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(IoError::invalid(
            path,
            format!("{what} name {name:?} must be non-empty letters, digits, '-' or '_'"),
        ))
    }
}

impl SceneFile {
    /// Checks every value is in range; `path` names the file in errors. Within
    /// [`Limits::default()`]; see [`validate_with`](Self::validate_with).
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.validate_with(path, &Limits::default())
    }

    /// [`validate`](Self::validate) within `limits`: the number of meshes
    /// ([`Limits::max_count`]), `render.spp` ([`Limits::max_spp`]) and the capture plan
    /// ([`CaptureSpec::validate_with`]).
    pub fn validate_with(&self, path: &Path, limits: &Limits) -> Result<()> {
        let bad = |m: String| Err(IoError::invalid(path, m));
        if self.format != SCENE_FORMAT {
            return bad(format!(
                "format is {:?}, expected {SCENE_FORMAT:?}",
                self.format
            ));
        }
        if self.version != SCENE_VERSION {
            return bad(format!(
                "version {} is not supported (expected 1)",
                self.version
            ));
        }
        if self.up != "+z" {
            return bad(format!("up is {:?}; version-1 scenes are \"+z\"", self.up));
        }
        if self.meshes.is_empty() {
            return bad("no meshes".into());
        }
        limits.check(path, Cap::Count, "meshes", self.meshes.len() as u64)?;
        for m in &self.meshes {
            let t = &m.transform;
            if !(t.scale.is_finite()
                && t.scale > 0.0
                && t.rotate_z_deg.is_finite()
                && finite3(&t.translate))
            {
                return bad(format!("mesh {}: bad transform", m.path));
            }
        }
        let check_mat = |name: &str, m: &Material| {
            let ok = m.albedo.iter().all(|a| (0.0..1.0).contains(a))
                && m.emission.iter().all(|e| e.is_finite() && *e >= 0.0);
            if ok {
                Ok(())
            } else {
                Err(IoError::invalid(
                    path,
                    format!("material {name}: albedo must be in [0, 1), emission finite and ≥ 0"),
                ))
            }
        };
        for (name, m) in &self.materials {
            check_mat(name, m)?;
        }
        if let Some(m) = &self.default_material {
            check_mat("default_material", m)?;
        }
        if let Some(s) = &self.sun {
            let d = Vec3::from_array(s.direction);
            if !(d.is_finite() && d.length() > 1e-6) {
                return bad("sun direction must be finite and non-zero".into());
            }
            if !(s.angular_radius > 0.0 && s.angular_radius <= 0.5) {
                return bad("sun angular_radius must be in (0, 0.5] radians".into());
            }
            if !s.radiance.iter().all(|r| r.is_finite() && *r >= 0.0) {
                return bad("sun radiance must be finite and ≥ 0".into());
            }
        }
        if let Some(e) = &self.environment {
            if !(e.scale.is_finite() && e.scale >= 0.0 && e.rotate_z_deg.is_finite()) {
                return bad("environment scale/rotation out of range".into());
            }
            if e.clamp.is_some_and(|c| c.is_nan() || c <= 0.0) {
                return bad("environment clamp must be > 0".into());
            }
        }
        let r = &self.render;
        if !(r.tolerance > 0.0 && r.tolerance < 1.0) || r.spp == 0 || r.max_bounces > 64 {
            return bad("render: tolerance in (0, 1), spp ≥ 1, max_bounces ≤ 64".into());
        }
        limits.check(path, Cap::Spp, "render.spp", u64::from(r.spp))?;
        if let Some(c) = &self.capture {
            c.validate_with(path, limits)?;
        }
        Ok(())
    }
}

impl CaptureSpec {
    /// Checks names, counts and sizes, within [`Limits::default()`]; see
    /// [`validate_with`](Self::validate_with).
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.validate_with(path, &Limits::default())
    }

    /// [`validate`](Self::validate) within `limits`, before anything is allocated or
    /// rendered: list and grid counts (probes of a group and of all groups, held-out
    /// positions, bracketed probes × exposures, slab and ILF grids) within
    /// [`Limits::max_count`]; probe, slab and camera images within [`Limits::max_pixels`];
    /// object-view `spp` within [`Limits::max_spp`]; and every output set, as `f32` RGB
    /// images, within [`Limits::max_alloc_bytes`] (readers load a set whole). Errors name
    /// the field as the scene file spells it.
    pub fn validate_with(&self, path: &Path, limits: &Limits) -> Result<()> {
        let bad = |m: String| Err(IoError::invalid(path, m));
        let pixels = |what: &str, w: u32, h: u32| -> Result<u64> {
            let n = u64::from(w) * u64::from(h);
            limits.check(path, Cap::Pixels, format_args!("{what}.width × height"), n)?;
            Ok(n)
        };
        // A set of `images` images of `px` pixels each, as f32 RGB.
        let set_bytes = |what: String, images: u64, px: u64| {
            limits.check(
                path,
                Cap::AllocBytes,
                format_args!("{what} as f32 RGB"),
                images.saturating_mul(px).saturating_mul(RGB_F32_BYTES),
            )
        };
        let check_probe = |what: &str, p: &ProbeFormat| -> Result<u64> {
            if p.width == 0 || p.height == 0 || p.width > 8192 || p.height > 8192 {
                return Err(IoError::invalid(
                    path,
                    format!(
                        "{what}: probe size must be 1 … 8192 (is {} × {})",
                        p.width, p.height
                    ),
                ));
            }
            if !(0.0..90.0).contains(&p.missing_cone_deg) {
                return Err(IoError::invalid(
                    path,
                    format!("{what}: missing_cone_deg must be in [0, 90)"),
                ));
            }
            pixels(what, p.width, p.height)
        };
        let probe_px = check_probe("capture.probes", &self.probes)?;
        for (what, n) in [
            ("capture.groups", self.groups.len()),
            ("capture.slabs", self.slabs.len()),
            ("capture.ilf_planes", self.ilf_planes.len()),
            ("capture.object_views", self.object_views.len()),
        ] {
            limits.check(path, Cap::Count, what, n as u64)?;
        }
        let mut names = HashSet::new();
        let mut stage_probes = 0u64;
        for (k, g) in self.groups.iter().enumerate() {
            check_name(path, "group", &g.name)?;
            if g.count == 0 || !finite3(&g.start) || !finite3(&g.end) || !g.yaw_deg.is_finite() {
                return bad(format!("group {}: count ≥ 1 and finite positions", g.name));
            }
            if g.name == "held-out" || !names.insert(g.name.as_str()) {
                return bad(format!("group name {:?} repeated or reserved", g.name));
            }
            limits.check(
                path,
                Cap::Count,
                format_args!("capture.groups[{k}].count"),
                u64::from(g.count),
            )?;
            stage_probes += u64::from(g.count);
        }
        limits.check(
            path,
            Cap::Count,
            "capture.groups: probes of all groups",
            stage_probes,
        )?;
        set_bytes(
            format!("capture.groups: {stage_probes} probes of {probe_px} pixels"),
            stage_probes,
            probe_px,
        )?;
        let held = self.held_out.len() as u64;
        limits.check(path, Cap::Count, "capture.held_out", held)?;
        if self.held_out.iter().any(|p| !finite3(p)) {
            return bad("held-out positions must be finite".into());
        }
        set_bytes(
            format!("capture.held_out: {held} probes of {probe_px} pixels"),
            held,
            probe_px,
        )?;
        if let Some(b) = &self.brackets {
            let (n_p, n_e) = (b.probes.len() as u64, b.exposures.len() as u64);
            limits.check(path, Cap::Count, "capture.brackets.probes", n_p)?;
            limits.check(path, Cap::Count, "capture.brackets.exposures", n_e)?;
            limits.check(
                path,
                Cap::Count,
                "capture.brackets: probes × exposures",
                n_p * n_e,
            )?;
            if b.exposures.is_empty() || b.exposures.iter().any(|t| !(*t > 0.0 && t.is_finite())) {
                return bad("bracket exposures must be > 0".into());
            }
            if !(b.gamma > 0.0 && b.gain > 0.0 && b.gamma.is_finite() && b.gain.is_finite()) {
                return bad("bracket gamma and gain must be > 0".into());
            }
            let groups: HashMap<&str, u32> = self
                .groups
                .iter()
                .map(|g| (g.name.as_str(), g.count))
                .collect();
            for p in &b.probes {
                let ok = p.split_once(':').is_some_and(|(g, k)| {
                    matches!((groups.get(g), k.parse::<u32>()), (Some(&count), Ok(k)) if k < count)
                });
                if !ok {
                    return bad(format!(
                        "bracket probe {p:?} is not group:index of a stage group"
                    ));
                }
            }
            // The bracketed probes' renders are kept (f32 RGB) to expose them.
            set_bytes(
                format!("capture.brackets.probes: {n_p} probes of {probe_px} pixels"),
                n_p,
                probe_px,
            )?;
        }
        let mut outs = Vec::new();
        for (k, s) in self.slabs.iter().enumerate() {
            check_name(path, "slab", &s.name)?;
            if s.n_u == 0 || s.n_v == 0 || s.width == 0 || s.height == 0 {
                return bad(format!("slab {}: counts and sizes ≥ 1", s.name));
            }
            let what = format!("capture.slabs[{k}]");
            let cams = u64::from(s.n_u) * u64::from(s.n_v);
            limits.check(path, Cap::Count, format_args!("{what}.n_u × n_v"), cams)?;
            let px = pixels(&what, s.width, s.height)?;
            set_bytes(format!("{what}: {cams} images of {px} pixels"), cams, px)?;
            outs.push(&s.name);
        }
        for (k, p) in self.ilf_planes.iter().enumerate() {
            check_name(path, "ILF plane", &p.name)?;
            let what = format!("capture.ilf_planes[{k}]");
            let px = check_probe(&format!("{what}.probe"), &p.probe)?;
            if p.n_u == 0 || p.n_v == 0 {
                return bad(format!("ILF plane {}: counts ≥ 1", p.name));
            }
            let probes = u64::from(p.n_u) * u64::from(p.n_v);
            limits.check(path, Cap::Count, format_args!("{what}.n_u × n_v"), probes)?;
            set_bytes(
                format!("{what}: {probes} probes of {px} pixels"),
                probes,
                px,
            )?;
            outs.push(&p.name);
        }
        for (k, v) in self.object_views.iter().enumerate() {
            check_name(path, "object view", &v.name)?;
            let c = &v.camera;
            if c.width == 0 || c.height == 0 || !(c.vfov_deg > 0.0 && c.vfov_deg < 179.0) {
                return bad(format!(
                    "object view {}: camera size ≥ 1, vfov in (0, 179)",
                    v.name
                ));
            }
            if v.spp == Some(0) {
                return bad(format!("object view {}: spp ≥ 1", v.name));
            }
            if v.objects.is_empty() {
                return bad(format!("object view {}: no objects", v.name));
            }
            limits.check(
                path,
                Cap::Count,
                format_args!("capture.object_views[{k}].objects"),
                v.objects.len() as u64,
            )?;
            for (j, o) in v.objects.iter().enumerate() {
                if let Err(why) = o.surface() {
                    return bad(format!("object view {}: objects[{j}]: {why}", v.name));
                }
            }
            let what = format!("capture.object_views[{k}]");
            if let Some(spp) = v.spp {
                limits.check(path, Cap::Spp, format_args!("{what}.spp"), u64::from(spp))?;
            }
            let px = pixels(&format!("{what}.camera"), c.width, c.height)?;
            // Direct, indirect and both.
            set_bytes(format!("{what}: 3 images of {px} pixels"), 3, px)?;
            outs.push(&v.name);
        }
        let mut sorted = outs.clone();
        sorted.sort();
        sorted.dedup();
        if sorted.len() != outs.len() {
            return bad("slab, ILF plane and object view names must be distinct".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::load_scene_file;
    use crate::scene::tests::minimal;

    #[test]
    fn out_of_range_values_are_rejected() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        for bad in [
            minimal().replace("0.5,0.5,0.5", "1.5,0.5,0.5"),
            minimal().replace("\"version\":1", "\"version\":2"),
            minimal().replace("\"meshes\"", "\"typo\":1,\"meshes\""),
        ] {
            std::fs::write(&p, bad).unwrap();
            assert!(load_scene_file(&p).is_err());
        }
    }
}
