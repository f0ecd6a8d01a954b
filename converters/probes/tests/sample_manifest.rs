//! The bundled `samples/room/manifest.json` describes exactly the stage probes and brackets
//! that `sslf_sim::capture_scene_file` writes for `samples/room/scene.json`, committed in
//! `samples/room/probes/` and `samples/room/brackets/`.

use std::path::Path;

use sslf_convert_probes::Manifest;
use sslf_convert_probes::manifest::{Response, Source};

#[test]
fn the_sample_manifest_matches_the_scene_capture() {
    let room = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room");
    let (m, _) = Manifest::load(&room.join("manifest.json")).unwrap();
    let scene = sslf_io::scene::load_scene_file(&room.join("scene.json")).unwrap();
    let cap = scene.capture.unwrap();
    assert_eq!(m.image.projection, cap.probes.projection);
    assert_eq!(
        (m.image.width, m.image.height),
        (cap.probes.width, cap.probes.height)
    );
    assert_eq!(m.image.missing_cone_deg, cap.probes.missing_cone_deg);
    assert_eq!(m.stages.len(), cap.groups.len());
    let b = cap.brackets.as_ref().unwrap();
    let Response::Gamma { gamma, gain } = m.responses["sim-camera"] else {
        panic!("the sample uses the simulator's documented response");
    };
    assert_eq!((gamma, gain), (b.gamma, b.gain));
    // Probe poses by Eq. 2, file names as the simulator writes them.
    let probes = m.probes(&room.join("manifest.json")).unwrap();
    let sim = sslf_sim::capture::capture_probes(&sslf_io::scene::CaptureSpec {
        held_out: Vec::new(),
        ..cap.clone()
    });
    assert_eq!(probes.len(), sim.len());
    let mut brackets = 0;
    for (p, s) in probes.iter().zip(&sim) {
        assert_eq!(p.name, format!("{}:{}", s.group, s.index));
        assert!((p.pose.position - s.pose.position).abs().max_element() < 1e-6);
        assert_eq!(p.pose.rotation, s.pose.rotation);
        match &p.source {
            Source::Hdr(_, name) => {
                assert_eq!(name, &format!("probes/{}_{:02}.exr", s.group, s.index))
            }
            Source::Bracket { files, times, .. } => {
                brackets += 1;
                assert!(b.probes.contains(&p.name));
                // The geometric series 1/256 … 1 s; the simulator's f32 `powf` may differ by
                // an ulp from the correctly rounded values written in the manifest.
                assert_eq!(times.len(), b.exposures.len());
                for (t, e) in times.iter().zip(&b.exposures) {
                    assert!((t / e - 1.0).abs() < 1e-6, "{t} vs {e}");
                }
                for (e, (_, name)) in files.iter().enumerate() {
                    assert_eq!(
                        name,
                        &format!("brackets/{}_{:02}_e{e}.ppm", s.group, s.index)
                    );
                }
            }
        }
    }
    assert_eq!(brackets, b.probes.len());
    // The patch-x and patch-y stages cross: one duplicate position, dropped by default.
    let diag = (4f32 * 4.0 + 3.0 * 3.0 + 2.5 * 2.5).sqrt();
    let pairs = sslf_convert_probes::validate::duplicate_pairs(&probes, 1e-5 * diag);
    let names: Vec<(&str, &str)> = pairs
        .iter()
        .map(|&(a, b)| (probes[a].name.as_str(), probes[b].name.as_str()))
        .collect();
    assert_eq!(names, vec![("patch-x:18", "patch-y:9")]);
    // The committed probes are the scene's capture, rendered once at 256 spp with its seed
    // (samples/README.md gives the command), every file the manifest names present.
    let sc = sslf_io::sidecar::Sidecar::read(&room.join("probes/sidecar.json")).unwrap();
    assert_eq!((sc.spp, sc.seed), (256, scene.render.seed));
    assert_eq!(sc.images.len(), sim.len());
    for p in &probes {
        let names: Vec<&String> = match &p.source {
            Source::Hdr(_, name) => vec![name],
            Source::Bracket { files, .. } => files.iter().map(|(_, n)| n).collect(),
        };
        for n in names {
            assert!(room.join(n).is_file(), "{n} is not committed");
        }
    }
}
