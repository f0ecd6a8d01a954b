//! A sweep point's capture manifest, made from the scene's own: its paths made absolute
//! (to the committed capture, or to a capture the simulator rendered again), its stages
//! thinned to every n-th probe, its image size and its parameters replaced.

use std::path::Path;

use anyhow::{Context, bail};
use serde_json::Value;
use sslf_convert_probes::manifest::{DEFAULT_MAX_PROBES, expand_pattern};

/// Reads a manifest as JSON (its schema is checked by the converter).
pub fn load(path: &Path) -> anyhow::Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))
}

/// Makes every file path of the manifest absolute: the mesh's against `mesh_dir`, the
/// images' and brackets' against `images_dir` (the folder holding `probes/` and
/// `brackets/`). Bundler captures are refused (their cameras' files are in another file).
pub fn rebase(m: &mut Value, images_dir: &Path, mesh_dir: &Path) -> anyhow::Result<()> {
    let abs = |dir: &Path, v: &mut Value| {
        if let Some(s) = v.as_str() {
            *v = Value::String(dir.join(s).to_string_lossy().into_owned());
        }
    };
    if m.get("bundler").is_some() {
        bail!("a Bundler capture: sslf tradeoffs sweeps stage, plane and explicit probes only");
    }
    if let Some(p) = m.pointer_mut("/mesh/path") {
        abs(mesh_dir, p);
    }
    for stage in array(m, "stages") {
        match stage.get_mut("images") {
            Some(Value::Array(list)) => list.iter_mut().for_each(|v| abs(images_dir, v)),
            Some(v) => abs(images_dir, v),
            None => {}
        }
        if let Some(Value::Object(b)) = stage.get_mut("brackets") {
            for bracket in b.values_mut() {
                if let Some(f) = bracket.get_mut("files") {
                    match f {
                        Value::Array(list) => list.iter_mut().for_each(|v| abs(images_dir, v)),
                        v => abs(images_dir, v),
                    }
                }
            }
        }
    }
    for probe in array(m, "probes") {
        if let Some(v) = probe.get_mut("image") {
            abs(images_dir, v);
        }
        if let Some(f) = probe.pointer_mut("/bracket/files") {
            match f {
                Value::Array(list) => list.iter_mut().for_each(|v| abs(images_dir, v)),
                v => abs(images_dir, v),
            }
        }
    }
    for key in ["planes", "slabs"] {
        for plane in array(m, key) {
            match plane.get_mut("images") {
                Some(Value::Array(list)) => list.iter_mut().for_each(|v| abs(images_dir, v)),
                Some(v) => abs(images_dir, v),
                None => {}
            }
        }
    }
    Ok(())
}

/// The elements of the array `m[key]` (none when absent).
fn array<'a>(m: &'a mut Value, key: &str) -> impl Iterator<Item = &'a mut Value> {
    m.get_mut(key)
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
}

/// Keeps probe k of each stage when k is a multiple of `stride`: the stage's count and end
/// change so that Eq. 2 (`P_i = start + i/count · (end − start)`) puts probe i where probe
/// `stride · i` was; its images become a list, its brackets are renumbered and those of
/// dropped probes left out. Explicit probes and planes are kept whole.
pub fn subsample(m: &mut Value, stride: u32) -> anyhow::Result<()> {
    if stride <= 1 {
        return Ok(());
    }
    let s = stride as usize;
    let max_probes = m.pointer("/parameters/max_probes").and_then(Value::as_u64);
    for stage in array(m, "stages") {
        let name = stage
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_string();
        let bad = |what: &str| anyhow::anyhow!("stage {name:?}: {what}");
        let n = stage
            .get("count")
            .and_then(Value::as_u64)
            .ok_or_else(|| bad("no count"))?;
        // Checked before the images are listed by it (the converter checks the same budget,
        // but only after this expansion).
        let max = max_probes.unwrap_or(DEFAULT_MAX_PROBES);
        if n == 0 || n > max {
            bail!(bad(&format!(
                "count {n}: must be 1 … {max} (parameters.max_probes)"
            )));
        }
        let n = n as usize;
        let kept = n.div_ceil(s);
        let point = |key: &str| -> anyhow::Result<[f64; 3]> {
            let v = stage
                .get(key)
                .and_then(Value::as_array)
                .filter(|a| a.len() == 3)
                .ok_or_else(|| bad(&format!("no {key} [x, y, z]")))?;
            let mut p = [0.0; 3];
            for (o, x) in p.iter_mut().zip(v) {
                *o = x
                    .as_f64()
                    .ok_or_else(|| bad(&format!("{key} is not numbers")))?;
            }
            Ok(p)
        };
        let (start, end) = (point("start")?, point("end")?);
        let f = (s * kept) as f64 / n as f64;
        let new_end: Vec<f64> = (0..3).map(|i| start[i] + f * (end[i] - start[i])).collect();
        let images: Vec<Value> = match stage.get("images") {
            Some(Value::Array(list)) if list.len() == n => {
                (0..kept).map(|i| list[s * i].clone()).collect()
            }
            Some(Value::String(pattern)) => (0..kept)
                .map(|i| expand_pattern(pattern, 'k', s * i).map(Value::String))
                .collect::<Result<_, _>>()
                .map_err(|e| bad(&e))?,
            _ => bail!(bad("images is neither a pattern nor a list of count files")),
        };
        stage["count"] = Value::from(kept);
        stage["end"] = Value::from(new_end);
        stage["images"] = Value::Array(images);
        if let Some(Value::Object(b)) = stage.get_mut("brackets") {
            let old = std::mem::take(b);
            for (key, bracket) in old {
                let k: usize = key.parse().map_err(|_| bad(&format!("bracket {key:?}")))?;
                if k % s == 0 {
                    b.insert((k / s).to_string(), bracket);
                }
            }
        }
    }
    Ok(())
}

/// Sets the manifest's probe size (`image.width`, `image.height`).
pub fn set_size(m: &mut Value, (w, h): (u32, u32)) -> anyhow::Result<()> {
    let image = m
        .get_mut("image")
        .and_then(Value::as_object_mut)
        .context("the manifest has no image format")?;
    image.insert("width".into(), w.into());
    image.insert("height".into(), h.into());
    Ok(())
}

/// Replaces the manifest's stages by `lines` (a probe grid's, as `sslf simulate
/// --probe-grid` rendered them into `images_dir/probes/`: `<line>_<kk>.exr`), without
/// brackets (they named the replaced stages' probes).
pub fn set_stages(
    m: &mut Value,
    lines: &[sslf_io::scene::StageGroup],
    images_dir: &Path,
) -> anyhow::Result<()> {
    let stages: Vec<Value> = lines
        .iter()
        .map(|g| {
            let images: Vec<String> = (0..g.count)
                .map(|k| {
                    images_dir
                        .join("probes")
                        .join(sslf_sim::capture::stage_probe_file(&g.name, k))
                        .to_string_lossy()
                        .into_owned()
                })
                .collect();
            serde_json::json!({
                "name": g.name,
                "start": g.start,
                "end": g.end,
                "count": g.count,
                "images": images,
            })
        })
        .collect();
    let obj = m.as_object_mut().context("the manifest is not an object")?;
    obj.insert("stages".into(), Value::Array(stages));
    Ok(())
}

/// Replaces the manifest's `parameters` listed in `params`.
pub fn set_params(m: &mut Value, params: &[(&str, Value)]) -> anyhow::Result<()> {
    let obj = m.as_object_mut().context("the manifest is not an object")?;
    let p = obj
        .entry("parameters")
        .or_insert_with(|| Value::Object(Default::default()));
    let p = p.as_object_mut().context("parameters is not an object")?;
    for (k, v) in params {
        p.insert((*k).to_string(), v.clone());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn stage_positions(stage: &Value) -> Vec<[f64; 3]> {
        let n = stage["count"].as_u64().unwrap() as usize;
        let p = |k: &str, i: usize| stage[k][i].as_f64().unwrap();
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64;
                [0, 1, 2].map(|i| p("start", i) + t * (p("end", i) - p("start", i)))
            })
            .collect()
    }

    #[test]
    fn thinned_stages_keep_the_probes_where_they_were() {
        let stage = json!({
            "name": "a", "start": [1.0, 2.0, 0.5], "end": [3.0, 2.0, 1.5], "count": 20,
            "images": "probes/a_{k:02}.exr",
            "brackets": {"10": {"files": "b_{e}.ppm"}, "3": {"files": "c_{e}.ppm"}}
        });
        let mut m = json!({"stages": [stage.clone(), {
            "name": "w", "start": [0.0, 0.0, 0.0], "end": [1.0, 0.0, 0.0], "count": 3,
            "images": ["x.exr", "y.exr", "z.exr"]
        }]});
        let before = stage_positions(&stage);
        for stride in [2u32, 3, 4] {
            let mut t = m.clone();
            subsample(&mut t, stride).unwrap();
            let s = &t["stages"][0];
            let after = stage_positions(s);
            assert_eq!(after.len(), 20usize.div_ceil(stride as usize));
            for (i, p) in after.iter().enumerate() {
                let q = before[stride as usize * i];
                assert!((0..3).all(|j| (p[j] - q[j]).abs() < 1e-12), "{p:?} {q:?}");
                let file = format!("probes/a_{:02}.exr", stride as usize * i);
                assert_eq!(s["images"][i], json!(file));
            }
            // Probe 10 is kept by strides 2 (as 5) and not by 3 or 4; probe 3 only by 3 (as 1).
            let keys: Vec<&String> = s["brackets"].as_object().unwrap().keys().collect();
            match stride {
                2 => assert_eq!(keys, ["5"]),
                3 => assert_eq!(keys, ["1"]),
                _ => assert!(keys.is_empty()),
            }
        }
        subsample(&mut m, 2).unwrap();
        assert_eq!(m["stages"][1]["images"], json!(["x.exr", "z.exr"]));
        assert_eq!(m["stages"][1]["end"], json!([4.0 / 3.0, 0.0, 0.0]));
    }

    #[test]
    fn grid_stages_name_the_files_the_simulator_rendered_where_it_rendered_them() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room");
        let dir = tempfile::tempdir().unwrap();
        let mut args = crate::cmd::simulate::SimulateArgs::all(
            root.join("scene.json"),
            dir.path().to_path_buf(),
        );
        args.only = vec![crate::cmd::simulate::CaptureSet::Probes];
        (args.spp, args.probe_size, args.probe_grid) = (Some(1), Some((8, 4)), Some(40));
        crate::cmd::simulate::capture(&args).unwrap();
        let rendered =
            sslf_io::sidecar::Sidecar::read(&dir.path().join("probes/sidecar.json")).unwrap();
        let lines = crate::cmd::simulate::probe_grid_of(&root.join("scene.json"), 40).unwrap();
        let mut m = load(&root.join("manifest.json")).unwrap();
        set_stages(&mut m, &lines, dir.path()).unwrap();
        let mut files = 0;
        for stage in m["stages"].as_array().unwrap() {
            assert!(stage.get("brackets").is_none());
            for (k, p) in stage_positions(stage).iter().enumerate() {
                let file = Path::new(stage["images"][k].as_str().unwrap());
                assert!(file.is_file(), "{}", file.display());
                let name = file.file_name().unwrap().to_str().unwrap();
                let rec = rendered.images.iter().find(|r| r.file == name).unwrap();
                assert!(
                    (0..3).all(|i| (p[i] - f64::from(rec.position[i])).abs() < 1e-5),
                    "{name}: {p:?} against {:?}",
                    rec.position
                );
                files += 1;
            }
        }
        assert_eq!(files, rendered.images.len());
    }

    #[test]
    fn a_count_past_the_probe_budget_is_refused_before_anything_is_listed() {
        let stage = |count: u64| {
            json!({"stages": [{"name": "s", "start": [0, 0, 0], "end": [1, 0, 0],
                "count": count, "images": "p_{k}.exr"}]})
        };
        let e = subsample(&mut stage(u64::MAX), 2).unwrap_err().to_string();
        assert!(e.contains("stage \"s\"") && e.contains("max_probes"), "{e}");
        assert!(subsample(&mut stage(0), 2).is_err());
        let mut m = stage(8);
        m["parameters"] = json!({"max_probes": 4});
        assert!(subsample(&mut m, 2).is_err());
        assert!(subsample(&mut stage(8), 2).is_ok());
    }

    #[test]
    fn rebased_paths_are_absolute_and_parameters_replaced() {
        let mut m = json!({
            "mesh": {"path": "room.obj"},
            "image": {"width": 128, "height": 64},
            "stages": [{"images": "probes/p_{k}.exr", "brackets": {"0": {"files": "brackets/b_{e}.ppm"}}}],
            "parameters": {"k": 8}
        });
        rebase(&mut m, Path::new("/cap"), Path::new("/scene")).unwrap();
        set_size(&mut m, (64, 32)).unwrap();
        set_params(&mut m, &[("half", json!(true)), ("k", json!(3))]).unwrap();
        assert_eq!(m["mesh"]["path"], json!("/scene/room.obj"));
        assert_eq!(m["stages"][0]["images"], json!("/cap/probes/p_{k}.exr"));
        assert_eq!(
            m["stages"][0]["brackets"]["0"]["files"],
            json!("/cap/brackets/b_{e}.ppm")
        );
        assert_eq!(m["image"], json!({"width": 64, "height": 32}));
        assert_eq!(m["parameters"], json!({"k": 3, "half": true}));
        assert!(rebase(&mut json!({"bundler": {}}), Path::new("/"), Path::new("/")).is_err());
    }
}
