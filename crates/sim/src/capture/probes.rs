//! The stage probes and held-out probes of a capture, and the exposure brackets made from
//! them.

use std::collections::HashMap;

use sslf_io::sidecar::{ImageProjection, ImageRecord, OutputKind, ResponseRecord};
use sslf_model::HdrImage;
use sslf_model::pose::mat3_to_row_major;

use super::{Ctx, ProbeSets, ProbeSpec, Progress, SetWriter, Written, capture_probes, mkdir};
use crate::SimError;
use crate::camera::ProbeCamera;
use crate::render::{Rendered, key_of, render};

/// The stage and held-out probes, each set in its folder with its sidecar.
pub(super) fn probe_sets(ctx: &Ctx<'_>, out: &mut Written) -> Result<ProbeSets, SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    let pf = &spec.probes;
    let proj = pf.projection;
    let cone = pf.missing_cone_deg.to_radians();
    let probes = capture_probes(spec);
    let bracketed: Vec<(String, u32)> = spec
        .brackets
        .iter()
        .flat_map(|b| b.probes.iter())
        .filter_map(|s| {
            let (g, k) = s.split_once(':')?;
            Some((g.to_string(), k.parse().ok()?))
        })
        .collect();
    let mut kept: HashMap<(String, u32), Rendered> = HashMap::new();
    for set in ["probes", "held-out"] {
        let members: Vec<&ProbeSpec> = probes.iter().filter(|p| p.set == set).collect();
        if members.is_empty() {
            continue;
        }
        let dir = out_dir.join(set);
        mkdir(&dir)?;
        let kind = if set == "probes" {
            OutputKind::Probes
        } else {
            OutputKind::HeldOutProbes
        };
        progress(Progress::Message(&format!(
            "{set}: {} probes",
            members.len()
        )));
        let mut w = SetWriter {
            sidecar: ctx.base(
                kind,
                set,
                ImageProjection::Probe(proj),
                pf.width,
                pf.height,
                cone,
                plan,
                settings.spp,
            ),
            dir: dir.clone(),
            progress,
            total: members.len(),
        };
        for p in members {
            let cam = ProbeCamera {
                pose: p.pose,
                projection: proj,
                width: pf.width,
                height: pf.height,
                missing_cone: cone,
            };
            let key = key_of(&format!("{}/{}/{}", p.set, p.group, p.index));
            let r = render(scene, plan, &cam, settings.spp, settings.seed, key);
            let file = if set == "probes" {
                stage_probe_file(&p.group, p.index)
            } else {
                format!("held_{:02}.exr", p.index)
            };
            sslf_io::hdr::write_exr_image(&dir.join(&file), &r.total)?;
            out.images += 1;
            w.record(ImageRecord {
                file,
                position: p.pose.position.to_array(),
                rotation: mat3_to_row_major(p.pose.rotation),
                group: Some(p.group.clone()),
                index: Some(p.index),
                noise_rms: r.noise_rms,
                mean: r.mean,
                ..Default::default()
            });
            if set == "probes" && bracketed.contains(&(p.group.clone(), p.index)) {
                kept.insert((p.group.clone(), p.index), r);
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(ProbeSets {
        probes,
        bracketed,
        kept,
    })
}

/// Exposure brackets of the bracketed stage probes, from their renders.
pub(super) fn brackets(ctx: &Ctx<'_>, sets: &ProbeSets, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        spec,
        settings,
        plan,
        out_dir,
        progress,
        ..
    } = *ctx;
    let ProbeSets {
        probes,
        bracketed,
        kept,
    } = sets;
    let pf = &spec.probes;
    let proj = pf.projection;
    let cone = pf.missing_cone_deg.to_radians();
    if let Some(b) = &spec.brackets {
        let dir = out_dir.join("brackets");
        mkdir(&dir)?;
        let total = bracketed.len() * b.exposures.len();
        let mut sc = ctx.base(
            OutputKind::Brackets,
            "brackets",
            ImageProjection::Probe(proj),
            pf.width,
            pf.height,
            cone,
            plan,
            settings.spp,
        );
        sc.response = Some(ResponseRecord {
            gamma: b.gamma,
            gain: b.gain,
        });
        let mut w = SetWriter {
            sidecar: sc,
            dir: dir.clone(),
            progress,
            total,
        };
        for (g, k) in bracketed {
            let Some(r) = kept.get(&(g.clone(), *k)) else {
                continue;
            };
            let p = probes
                .iter()
                .find(|p| p.set == "probes" && &p.group == g && p.index == *k)
                .ok_or_else(|| SimError::Invalid(format!("bracket probe {g}:{k} not found")))?;
            for (e, &t) in b.exposures.iter().enumerate() {
                let px = expose(&r.total, t, b.gain, b.gamma);
                let file = format!("{g}_{k:02}_e{e}.ppm");
                sslf_io::ldr::write_ppm(&dir.join(&file), pf.width, pf.height, &px)?;
                out.images += 1;
                w.record(ImageRecord {
                    file,
                    position: p.pose.position.to_array(),
                    rotation: mat3_to_row_major(p.pose.rotation),
                    group: Some(g.clone()),
                    index: Some(*k),
                    exposure_time: Some(t),
                    source: Some(format!("../probes/{}", stage_probe_file(g, *k))),
                    noise_rms: 0.0,
                    mean: r.mean,
                    ..Default::default()
                });
            }
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}

/// The file name of stage probe `index` of group `group` in `probes/` (`<group>_<kk>.exr`),
/// which a manifest written for the capture names (`sslf tradeoffs`).
pub fn stage_probe_file(group: &str, index: u32) -> String {
    format!("{group}_{index:02}.exr")
}

/// One exposure of an HDR image through the camera response
/// `z = round(255 · min(1, gain · t · L)^(1/gamma))`, per channel.
pub fn expose(img: &HdrImage, t: f32, gain: f32, gamma: f32) -> Vec<[u8; 3]> {
    let inv = 1.0 / gamma;
    img.pixels
        .iter()
        .map(|p| p.map(|l| (255.0 * (gain * t * l.max(0.0)).min(1.0).powf(inv)).round() as u8))
        .collect()
}
