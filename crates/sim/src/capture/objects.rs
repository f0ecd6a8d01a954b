//! The object views of a capture: the object rendered in the room (direct, indirect, both),
//! the plate of the empty room from the same camera, and the object's mask.

use glam::Vec3;
use sslf_io::sidecar::{CameraRecord, ImageProjection, ImageRecord, ObjectRecord, OutputKind};
use sslf_model::pose::mat3_to_row_major;

use super::{Ctx, Progress, SetWriter, Written, image_mean, mkdir};
use crate::SimError;
use crate::camera::PinholeCamera;
use crate::plan::analyse;
use crate::render::{key_of, render};

/// `img` where `near` is set and black elsewhere: the object's direct and indirect light,
/// as the reader's layers hold them (off the object they would be the room's, which
/// `both.exr` and the plate hold; zeros keep the files small).
fn on_object(img: &sslf_model::HdrImage, near: &[bool]) -> sslf_model::HdrImage {
    let mut out = img.clone();
    for (p, &keep) in out.pixels.iter_mut().zip(near) {
        if !keep {
            *p = [0.0; 3];
        }
    }
    out
}

/// The virtual objects' ground truth: each view rendered with its object added.
pub(super) fn object_views(ctx: &Ctx<'_>, out: &mut Written) -> Result<(), SimError> {
    let Ctx {
        scene,
        spec,
        settings,
        scene_path,
        out_dir,
        progress,
        ..
    } = *ctx;
    for v in &spec.object_views {
        let dir = out_dir.join("objects").join(&v.name);
        mkdir(&dir)?;
        let loaded = v.load_objects(scene_path)?;
        let objects: Vec<_> = loaded.into_iter().map(|o| (o.mesh, o.surface)).collect();
        let with = scene.with_objects(&objects)?;
        let c = &v.camera;
        let vplan = analyse(&with, settings, &[Vec3::from_array(c.position)]);
        progress(Progress::Message(&format!(
            "object view {}: {} object triangles\n{}",
            v.name,
            objects
                .iter()
                .map(|(m, _)| m.triangles.len())
                .sum::<usize>(),
            vplan.report()
        )));
        let cam = PinholeCamera::look_at(
            Vec3::from_array(c.position),
            Vec3::from_array(c.look_at),
            Vec3::from_array(c.up),
            c.vfov_deg.to_radians(),
            c.width,
            c.height,
        )
        .ok_or_else(|| SimError::Invalid(format!("object view {}: degenerate camera", v.name)))?;
        let spp = v.spp.unwrap_or(settings.spp);
        let r = render(
            &with,
            &vplan,
            &cam,
            spp,
            settings.seed,
            key_of(&format!("object/{}", v.name)),
        );
        // The plate: the same camera without the object (a photograph of the empty room,
        // for differential rendering), from the same random streams.
        let plate = render(
            scene,
            &vplan,
            &cam,
            spp,
            settings.seed,
            key_of(&format!("object/{}", v.name)),
        );
        let mut sc = ctx.base(
            OutputKind::ObjectView,
            &v.name,
            ImageProjection::Perspective,
            c.width,
            c.height,
            0.0,
            &vplan,
            spp,
        );
        sc.camera = Some(CameraRecord {
            vfov_deg: c.vfov_deg,
            look_at: c.look_at,
        });
        sc.objects = v
            .objects
            .iter()
            .zip(&objects)
            .map(|(o, (mesh, _))| {
                let (lo, hi) = sslf_model::mesh::bounds(&mesh.positions);
                ObjectRecord {
                    path: o.mesh.path.clone(),
                    bounds: [lo.to_array(), hi.to_array()],
                    albedo: o.albedo,
                    glossy: o.glossy,
                    mirror: o.mirror,
                    triangles: mesh.triangles.len() as u32,
                }
            })
            .collect();
        let mut w = SetWriter {
            sidecar: sc,
            dir: dir.clone(),
            progress,
            total: 4,
        };
        let n_scene = scene.mesh.triangles.len() as u32;
        let mask: Vec<u8> = (0..c.height)
            .flat_map(|j| (0..c.width).map(move |i| (i, j)))
            .map(|(i, j)| {
                let hit = crate::render::Camera::ray(&cam, i as f32 + 0.5, j as f32 + 0.5)
                    .and_then(|(o, d)| with.caster.closest_hit(o, d, f32::INFINITY));
                if hit.is_some_and(|h| h.triangle >= n_scene) {
                    255
                } else {
                    0
                }
            })
            .collect();
        sslf_io::ldr::write_pgm(&dir.join("mask.pgm"), c.width, c.height, &mask)?;
        let on: Vec<bool> = mask.iter().map(|&m| m != 0).collect();
        let near = sslf_model::image::mask_dilate(&on, c.width, c.height);
        let (direct, indirect) = (on_object(&r.direct, &near), on_object(&r.indirect, &near));
        for (name, img) in [
            ("direct", &direct),
            ("indirect", &indirect),
            ("both", &r.total),
            ("plate", &plate.total),
        ] {
            let file = format!("{name}.exr");
            sslf_io::hdr::write_exr_image(&dir.join(&file), img)?;
            out.images += 1;
            let (mean, noise) = if name == "both" {
                (r.mean, r.noise_rms)
            } else if name == "plate" {
                (plate.mean, plate.noise_rms)
            } else {
                (image_mean(img), r.noise_rms)
            };
            w.record(ImageRecord {
                file,
                position: c.position,
                rotation: mat3_to_row_major(cam.rotation),
                component: Some(name.into()),
                noise_rms: noise,
                mean,
                ..Default::default()
            });
        }
        out.sidecars.push(w.finish()?);
    }
    Ok(())
}
