//! A small capture of the sample room, rendered once per test binary with `sslf_sim`, and a
//! manifest for it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use sslf_convert_probes::{ConvertOptions, Summary, convert};
use sslf_sim::{RenderSettings, Scene, capture};

/// The sample room's scene file.
pub fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/scene.json")
}

/// The sample room's mesh.
pub fn mesh_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/room.obj")
}

/// Probe image size of the test capture.
pub const W: u32 = 96;
/// Probe image size of the test capture.
pub const H: u32 = 48;
/// Probes per stage group.
pub const COUNT: u32 = 5;
/// The bracketed probe.
pub const BRACKETED: (&str, u32) = ("patch-x", 2);

pub struct Fixture {
    pub dir: tempfile::TempDir,
    pub groups: Vec<sslf_io::scene::StageGroup>,
    pub held_out: Vec<[f32; 3]>,
    pub exposures: Vec<f32>,
}

impl Fixture {
    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

/// The shared capture: the room's 9 stage groups with 5 probes each (45 probes, up to 20 cm
/// apart), 96 × 48 lat-long with the 20° missing cone, 16 held-out probes, one bracket;
/// 4 spp and 2 bounces so it renders in seconds.
pub fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let path = scene_path();
        let (scene, file) = Scene::load(&path).unwrap();
        let mut spec = file.capture.clone().unwrap();
        spec.probes.width = W;
        spec.probes.height = H;
        for g in &mut spec.groups {
            g.count = COUNT;
        }
        let b = spec.brackets.as_mut().unwrap();
        b.probes = vec![format!("{}:{}", BRACKETED.0, BRACKETED.1)];
        spec.slabs.clear();
        spec.ilf_planes.clear();
        spec.object_views.clear();
        let settings = RenderSettings {
            spp: 4,
            max_bounces: 2,
            ..RenderSettings::from_defaults(&file.render)
        };
        let dir = tempfile::tempdir().unwrap();
        capture(&scene, &spec, &settings, &path, dir.path(), &|_| {}).unwrap();
        let f = Fixture {
            groups: spec.groups.clone(),
            held_out: spec.held_out.clone(),
            exposures: spec.brackets.as_ref().unwrap().exposures.clone(),
            dir,
        };
        std::fs::write(f.path().join("manifest.json"), manifest_json(&f, "gamma")).unwrap();
        f
    })
}

/// A manifest for the fixture's capture (relative image paths; absolute mesh path). `response`
/// is `"gamma"` (the simulator's documented curve) or `"recover"` (Debevec–Malik recovery).
pub fn manifest_json(f: &Fixture, response: &str) -> String {
    let stages: Vec<serde_json::Value> = f
        .groups
        .iter()
        .map(|g| {
            let mut s = serde_json::json!({
                "name": g.name, "start": g.start, "end": g.end, "count": g.count,
                "images": format!("probes/{}_{{k:02}}.exr", g.name),
            });
            if g.name == BRACKETED.0 {
                s["brackets"] = serde_json::json!({
                    BRACKETED.1.to_string(): {
                        "files": format!("brackets/{}_{:02}_e{{e}}.ppm", g.name, BRACKETED.1),
                        "exposure_times": f.exposures,
                        "response": "camera",
                    }
                });
            }
            s
        })
        .collect();
    let response = if response == "gamma" {
        serde_json::json!({"kind": "gamma", "gamma": 2.2, "gain": 4.0})
    } else {
        serde_json::json!({"kind": "recover"})
    };
    serde_json::to_string_pretty(&serde_json::json!({
        "format": "sslf-capture-manifest",
        "version": 1,
        "units": "m",
        "radiance_units": "W/(sr m^2)",
        "mesh": {"path": mesh_path().to_str().unwrap()},
        "image": {"projection": "lat-long", "width": W, "height": H, "missing_cone_deg": 20.0},
        "responses": {"camera": response},
        "stages": stages,
        "parameters": {"max_distance": 1.5},
    }))
    .unwrap()
}

/// The fixture converted once with default options.
pub struct Converted {
    _dir: tempfile::TempDir,
    /// The container.
    pub out: PathBuf,
    /// Its summary.
    pub summary: Summary,
}

/// The fixture converted once with default options.
pub fn converted() -> &'static Converted {
    static C: OnceLock<Converted> = OnceLock::new();
    C.get_or_init(|| {
        let f = fixture();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("room.sslf");
        let summary = convert(
            &f.path().join("manifest.json"),
            &out,
            &ConvertOptions::default(),
            &|_| {},
        )
        .unwrap();
        println!("{summary}");
        Converted {
            _dir: dir,
            out,
            summary,
        }
    })
}

/// Copies the fixture's capture (probes, brackets, manifest) into a fresh folder to damage.
pub fn copy_fixture() -> tempfile::TempDir {
    let f = fixture();
    let dir = tempfile::tempdir().unwrap();
    for sub in ["probes", "brackets"] {
        std::fs::create_dir_all(dir.path().join(sub)).unwrap();
        for e in std::fs::read_dir(f.path().join(sub)).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), dir.path().join(sub).join(e.file_name())).unwrap();
        }
    }
    std::fs::copy(
        f.path().join("manifest.json"),
        dir.path().join("manifest.json"),
    )
    .unwrap();
    dir
}

/// Files in a folder (to check nothing partial was left behind).
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}
