//! Scenes built in code for the tests.
#![allow(dead_code)]

use glam::Vec3;
use sslf_io::mesh::MeshSoup;
use sslf_io::scene::{Material, SceneGeometry};

/// Geometry under construction: quads with a material each.
#[derive(Default)]
pub struct Builder {
    pub geo: SceneGeometry,
}

impl Builder {
    pub fn material(&mut self, albedo: f32, emission: f32) -> u32 {
        self.geo.materials.push(Material {
            albedo: [albedo; 3],
            emission: [emission; 3],
        });
        self.geo
            .material_names
            .push(format!("m{}", self.geo.materials.len()));
        (self.geo.materials.len() - 1) as u32
    }

    /// Quad a-b-c-d, counter-clockwise seen from its front.
    pub fn quad(&mut self, m: u32, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        let mesh: &mut MeshSoup = &mut self.geo.mesh;
        if mesh.groups.is_empty() {
            mesh.groups.push("all".into());
        }
        let base = mesh.positions.len() as u32;
        mesh.positions.extend([a, b, c, d]);
        for t in [[0, 1, 2], [0, 2, 3]] {
            mesh.triangles.push(t.map(|k| base + k));
            mesh.triangle_groups.push(0);
            self.geo.triangle_materials.push(m);
        }
    }

    /// Axis-aligned box; faces point inwards when `inward`.
    pub fn cube(&mut self, m: u32, lo: Vec3, hi: Vec3, inward: bool) {
        let c = |x: bool, y: bool, z: bool| {
            Vec3::new(
                if x { hi.x } else { lo.x },
                if y { hi.y } else { lo.y },
                if z { hi.z } else { lo.z },
            )
        };
        let faces = [
            [
                c(false, false, false),
                c(false, true, false),
                c(true, true, false),
                c(true, false, false),
            ],
            [
                c(false, false, true),
                c(true, false, true),
                c(true, true, true),
                c(false, true, true),
            ],
            [
                c(false, false, false),
                c(true, false, false),
                c(true, false, true),
                c(false, false, true),
            ],
            [
                c(true, true, false),
                c(false, true, false),
                c(false, true, true),
                c(true, true, true),
            ],
            [
                c(false, true, false),
                c(false, false, false),
                c(false, false, true),
                c(false, true, true),
            ],
            [
                c(true, false, false),
                c(true, true, false),
                c(true, true, true),
                c(true, false, true),
            ],
        ];
        for [a, b, cc, d] in faces {
            if inward {
                self.quad(m, a, d, cc, b);
            } else {
                self.quad(m, a, b, cc, d);
            }
        }
    }
}

/// Root-mean-square difference of two images' pixels (all channels).
pub fn rmse(a: &sslf_model::HdrImage, b: &sslf_model::HdrImage) -> f64 {
    let n = a.pixels.len() * 3;
    let s: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64 - q[c] as f64).powi(2)))
        .sum();
    (s / n as f64).sqrt()
}

/// A closed 2 m box of grey walls (albedo 0.6, faces inward) with a 0.4 m square lamp of
/// radiance 4 facing down 0.1 m under the ceiling.
pub fn closed_box() -> SceneGeometry {
    let mut b = Builder::default();
    let wall = b.material(0.6, 0.0);
    let lamp = b.material(0.0, 4.0);
    b.cube(wall, Vec3::ZERO, Vec3::new(2.0, 2.0, 2.0), true);
    b.quad(
        lamp,
        Vec3::new(0.8, 0.8, 1.9),
        Vec3::new(0.8, 1.2, 1.9),
        Vec3::new(1.2, 1.2, 1.9),
        Vec3::new(1.2, 0.8, 1.9),
    );
    b.geo
}

/// A bright sun high in the south-east sky.
pub fn sun() -> sslf_sim::scene::SunLight {
    sslf_sim::scene::SunLight::new(&sslf_io::scene::Sun {
        direction: [0.3, 0.2, 0.9],
        radiance: [5e4; 3],
        angular_radius: 0.01,
    })
}

/// A uniform white sky (radiance 1 everywhere).
pub fn white_env() -> sslf_sim::scene::EnvLight {
    let mut img = sslf_model::HdrImage::new(8, 4);
    img.pixels.iter_mut().for_each(|p| *p = [1.0; 3]);
    sslf_sim::scene::EnvLight::new(
        img,
        &sslf_io::scene::Environment {
            path: String::new(),
            projection: sslf_model::Projection::LatLong,
            scale: 1.0,
            rotate_z_deg: 0.0,
            clamp: None,
        },
    )
}

/// [`closed_box`] with [`sun`] and [`white_env`] outside: neither can reach the inside.
pub fn closed_box_with_sun_and_sky() -> sslf_sim::Scene {
    sslf_sim::Scene::new(closed_box(), Some(sun()), Some(white_env()), "m").unwrap()
}

pub fn sample_scene_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../samples/room/scene.json")
}
