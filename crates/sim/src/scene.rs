//! The scene as the simulator sees it: triangles with materials, a BVH, the emitters with a
//! power CDF, the sun, the environment map, and the topology facts the planner needs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

use glam::{Mat3, Vec3};
use sslf_io::scene::{Environment, Material, SceneFile, SceneGeometry, Sun};
use sslf_model::brdf::Surface;
use sslf_model::projection::{Projection, sample_bilinear};
use sslf_model::sampling::Discrete;
use sslf_model::{HdrImage, Mesh, RayCaster};

use crate::SimError;

/// The sun as sampled: a uniform disc of angular radius `radius` around `dir`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunLight {
    /// Unit world direction towards the sun's centre.
    pub dir: Vec3,
    /// Radiance of the disc.
    pub radiance: Vec3,
    /// Angular radius (radians).
    pub radius: f32,
    /// `1 − cos(radius)`, computed as `2 sin²(radius/2)` (no cancellation).
    pub one_minus_cos: f32,
}

impl SunLight {
    /// From the scene file's description (a zero direction falls back to +Z; the scene
    /// file's validation rejects it).
    pub fn new(sun: &Sun) -> Self {
        let half = (0.5 * sun.angular_radius).sin();
        Self {
            dir: Vec3::from_array(sun.direction).normalize_or(Vec3::Z),
            radiance: Vec3::from_array(sun.radiance),
            radius: sun.angular_radius,
            one_minus_cos: 2.0 * half * half,
        }
    }

    /// Solid angle of the disc, `2π (1 − cos r)`.
    pub fn solid_angle(&self) -> f32 {
        std::f32::consts::TAU * self.one_minus_cos
    }

    /// Whether the unit direction `d` points into the disc.
    pub fn contains(&self, d: Vec3) -> bool {
        let c = d.dot(self.dir);
        c > 0.0
            && (1.0 - c) <= self.one_minus_cos
            && d.cross(self.dir).length_squared() <= {
                let s = self.radius.sin();
                s * s
            }
    }
}

/// A distant environment: a map, pre-scaled and clamped, and its orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvLight {
    /// The map (a probe-frame image, +Z up), values already `scale`d, clamped and ≥ 0.
    pub image: HdrImage,
    /// Its projection (unknown names fall back to lat-long; the scene file rejects them).
    pub projection: Projection,
    /// Map-from-world rotation (the inverse of the map's placement about +Z).
    pub map_from_world: Mat3,
    /// Largest value in the map after scaling and clamping (a bound for the planner).
    pub max_radiance: f32,
}

impl EnvLight {
    /// Prepares a map: negatives (lossy codecs) → 0, × scale, then clamp.
    pub fn new(mut image: HdrImage, env: &Environment) -> Self {
        let clamp = env.clamp.unwrap_or(f32::INFINITY);
        let mut max = 0.0f32;
        for p in &mut image.pixels {
            for c in p.iter_mut() {
                let v = if c.is_finite() {
                    c.max(0.0) * env.scale
                } else {
                    0.0
                };
                *c = v.min(clamp);
                max = max.max(*c);
            }
        }
        Self {
            image,
            projection: env.projection,
            map_from_world: Mat3::from_rotation_z(-env.rotate_z_deg.to_radians()),
            max_radiance: max,
        }
    }

    /// Radiance arriving from world direction `d` (bilinear).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        sample_bilinear(&self.image, self.projection, self.map_from_world * d)
            .map_or(Vec3::ZERO, Vec3::from_array)
    }
}

/// Emitting triangles with a CDF proportional to emitted power (luminance × area).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Emitters {
    /// Triangle indices.
    pub triangles: Vec<u32>,
    /// Which of `triangles` to pick, by power.
    pub pick: Discrete,
    /// Total power `Σ π · lum(Le) · area` (W, luminance-weighted).
    pub total_power: f32,
    /// Largest emitted radiance over emitters and channels.
    pub max_radiance: f32,
}

/// Everything the renderer needs about a scene.
#[derive(Debug)]
pub struct Scene {
    /// Triangles (vertex normals computed).
    pub mesh: Mesh,
    /// Materials.
    pub materials: Vec<Material>,
    /// Names of `materials`.
    pub material_names: Vec<String>,
    /// Material of each triangle.
    pub triangle_materials: Vec<u32>,
    /// Per material, its reflectance: Lambertian of the material's albedo for the scene
    /// file's surfaces; a virtual object's may add a glossy lobe or be a mirror
    /// ([`Scene::with_objects`]).
    pub surfaces: Vec<Surface>,
    /// The BVH.
    pub caster: RayCaster,
    /// The sun, if the scene has one.
    pub sun: Option<SunLight>,
    /// The environment, if the scene has one.
    pub environment: Option<EnvLight>,
    /// Emitting triangles.
    pub emitters: Emitters,
    /// Edges used by an odd number of triangles (after welding equal positions): openings.
    /// Zero means the mesh is closed (watertight).
    pub boundary_edges: usize,
    /// Connected components and which are closed.
    pub topology: Topology,
    /// Whether every vertex lies on or behind every triangle's plane (a convex body seen from
    /// outside, or a single plane): then no surface sees another, and light reflected once
    /// leaves the scene.
    pub convex: bool,
    /// Length unit of positions.
    pub units: String,
    /// Per closed component, a caster over its triangles alone (made on first use), so the
    /// parity test of [`Scene::enclosing`] counts each component's crossings even where its
    /// faces coincide with another's (a table standing on the floor): with one caster for
    /// all, such a tie reports one of the two faces and the other component's count is off.
    shells: OnceLock<Vec<Option<RayCaster>>>,
}

/// `1/π`.
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;

fn luminance(v: Vec3) -> f32 {
    sslf_model::image::luminance(v.to_array())
}

impl Scene {
    /// Loads a scene file: geometry, materials, sun and environment map (paths relative to
    /// the file).
    pub fn load(path: &Path) -> Result<(Scene, SceneFile), SimError> {
        let file = sslf_io::scene::load_scene_file(path)?;
        let geo = file.load_geometry(path)?;
        let env = match &file.environment {
            Some(e) => {
                let img = sslf_io::hdr::read_hdr_image(&SceneFile::resolve(path, &e.path))?;
                Some(EnvLight::new(img, e))
            }
            None => None,
        };
        let scene = Scene::new(geo, file.sun.as_ref().map(SunLight::new), env, &file.units)?;
        Ok((scene, file))
    }

    /// Builds a scene from loaded geometry and lights.
    pub fn new(
        geo: SceneGeometry,
        sun: Option<SunLight>,
        environment: Option<EnvLight>,
        units: &str,
    ) -> Result<Scene, SimError> {
        if geo.triangle_materials.len() != geo.mesh.triangles.len()
            || geo
                .triangle_materials
                .iter()
                .any(|&m| m as usize >= geo.materials.len())
        {
            return Err(SimError::Invalid("triangle materials do not match".into()));
        }
        if geo.mesh.triangles.is_empty() {
            return Err(SimError::Invalid("the scene has no triangles".into()));
        }
        let mesh = geo.mesh.to_model_mesh();
        mesh.validate()?;
        let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
        let mut scene = Scene {
            boundary_edges: 0,
            topology: topology(&mesh),
            convex: is_convex(&mesh),
            mesh,
            surfaces: geo
                .materials
                .iter()
                .map(|m| Surface::diffuse(Vec3::from_array(m.albedo)))
                .collect(),
            materials: geo.materials,
            material_names: geo.material_names,
            triangle_materials: geo.triangle_materials,
            caster,
            sun,
            environment,
            emitters: Emitters::default(),
            units: units.to_string(),
            shells: OnceLock::new(),
        };
        scene.emitters = scene.build_emitters();
        scene.boundary_edges = scene.topology.boundary_edges;
        Ok(scene)
    }

    /// The same scene with other meshes added (virtual objects), each with all its triangles
    /// of one reflectance (diffuse, with a glossy lobe, or a mirror); the BVH and topology
    /// facts are rebuilt.
    pub fn with_objects(
        &self,
        objects: &[(sslf_io::mesh::MeshSoup, Surface)],
    ) -> Result<Scene, SimError> {
        let mut mesh = sslf_io::mesh::MeshSoup {
            positions: self.mesh.positions.clone(),
            triangles: self.mesh.triangles.clone(),
            triangle_groups: vec![0; self.mesh.triangles.len()],
            groups: vec!["scene".into()],
        };
        let mut tri_mat = self.triangle_materials.clone();
        let mut materials = self.materials.clone();
        let mut names = self.material_names.clone();
        let mut surfaces = self.surfaces.clone();
        for (k, (object, surface)) in objects.iter().enumerate() {
            materials.push(Material {
                albedo: surface.albedo.to_array(),
                emission: [0.0; 3],
            });
            surfaces.push(*surface);
            names.push(format!("<object {k}>"));
            let m = (materials.len() - 1) as u32;
            mesh.append(object);
            tri_mat.extend(std::iter::repeat_n(m, object.triangles.len()));
        }
        let mut scene = Scene::new(
            SceneGeometry {
                mesh,
                materials,
                material_names: names,
                triangle_materials: tri_mat,
            },
            self.sun,
            self.environment.clone(),
            &self.units,
        )?;
        scene.surfaces = surfaces;
        Ok(scene)
    }

    /// Material of triangle `t`.
    pub fn material(&self, t: u32) -> &Material {
        &self.materials[self.triangle_materials[t as usize] as usize]
    }

    /// The reflectance of triangle `t`'s material.
    pub fn surface(&self, t: u32) -> Surface {
        let m = self.triangle_materials[t as usize] as usize;
        self.surfaces
            .get(m)
            .copied()
            .unwrap_or_else(|| Surface::diffuse(Vec3::from_array(self.materials[m].albedo)))
    }

    /// Largest albedo over the materials of all triangles and channels.
    pub fn max_albedo(&self) -> f32 {
        let mut used = vec![false; self.materials.len()];
        for &m in &self.triangle_materials {
            used[m as usize] = true;
        }
        // A glossy lobe adds its F₀: its reflectance seen from above (Fresnel raises it
        // towards grazing angles, which this bound leaves out); a mirror its reflectance.
        self.surfaces
            .iter()
            .zip(used)
            .filter(|(_, u)| *u)
            .map(|(s, _)| s.max_reflectance())
            .fold(0.0, f32::max)
    }

    fn build_emitters(&self) -> Emitters {
        let mut e = Emitters::default();
        let mut acc = 0.0f64;
        let mut powers = Vec::new();
        for t in 0..self.mesh.triangles.len() as u32 {
            let le = Vec3::from_array(self.material(t).emission);
            let area = self.mesh.triangle_area(t);
            let p = std::f32::consts::PI * luminance(le).max(le.max_element() * 1e-3) * area;
            if le.max_element() > 0.0 && area > 0.0 && p > 0.0 {
                e.triangles.push(t);
                powers.push(p as f64);
                acc += p as f64;
                e.max_radiance = e.max_radiance.max(le.max_element());
            }
        }
        e.pick = Discrete::new(powers);
        e.total_power = acc as f32;
        e
    }

    /// Whether `p` lies inside a closed component of the mesh (so that no ray from it can
    /// leave the scene, whatever open sheets such as lamps lie around it): rays in two fixed
    /// directions both cross that component's surface an odd number of times. Any doubt
    /// answers `false`, which only makes the planner keep distant lights on.
    pub fn encloses(&self, p: Vec3) -> bool {
        self.enclosing(p).iter().any(|&c| c)
    }

    /// Per connected component of the mesh ([`Topology`]), whether it is closed and `p` lies
    /// inside it by [`Scene::encloses`]' test: two points in the same free space of a scene
    /// (not inside a piece of furniture, on the same side of a closed shell) answer alike.
    pub fn enclosing(&self, p: Vec3) -> Vec<bool> {
        let topo = &self.topology;
        let shells = self.shells.get_or_init(|| {
            (0..topo.closed.len())
                .map(|c| {
                    topo.closed[c].then(|| {
                        let tris: Vec<[u32; 3]> = self
                            .mesh
                            .triangles
                            .iter()
                            .zip(&topo.triangle_component)
                            .filter(|&(_, &k)| k as usize == c)
                            .map(|(t, _)| *t)
                            .collect();
                        RayCaster::new(&self.mesh.positions, &tris)
                    })
                })
                .collect()
        });
        let dirs = [
            Vec3::new(0.267_261_24, 0.534_522_5, 0.801_783_7),
            Vec3::new(-0.619_422_3, 0.185_826_7, -0.762_725_6),
        ];
        // Surface crossings along `d`, hits within the offset distance of the last counted
        // once (a ray through an edge or a vertex may report each triangle meeting there).
        let crossings = |caster: &RayCaster, d: Vec3| {
            let mut n = 0u32;
            let mut t0 = 0.0f32;
            while let Some(h) = caster.closest_hit_in(p, d, t0, f32::INFINITY) {
                n += 1;
                t0 = h.t + caster.offset_distance(h.point);
                if n > 100_000 {
                    break;
                }
            }
            n
        };
        shells
            .iter()
            .map(|c| {
                c.as_ref()
                    .is_some_and(|c| dirs.iter().all(|&d| crossings(c, d) % 2 == 1))
            })
            .collect()
    }
}

/// Edge-connected components of a mesh (vertices welded by exact position) and whether each
/// is closed (every edge used by an even number of its triangles).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Topology {
    /// Component of each triangle.
    pub triangle_component: Vec<u32>,
    /// Whether each component is closed.
    pub closed: Vec<bool>,
    /// Edges used by an odd number of triangles, over the whole mesh.
    pub boundary_edges: usize,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Components and boundary edges of `mesh`.
pub fn topology(mesh: &Mesh) -> Topology {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let canon: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let key = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits());
            let n = ids.len() as u32;
            *ids.entry(key).or_insert(n)
        })
        .collect();
    let mut parent: Vec<u32> = (0..ids.len() as u32).collect();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        let v = t.map(|i| canon[i as usize]);
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            if a != b {
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra as usize] = rb;
            }
        }
    }
    let mut comp_of_root: HashMap<u32, u32> = HashMap::new();
    let mut vertex_comp = vec![0u32; parent.len()];
    for v in 0..parent.len() as u32 {
        let r = find(&mut parent, v);
        let n = comp_of_root.len() as u32;
        vertex_comp[v as usize] = *comp_of_root.entry(r).or_insert(n);
    }
    let mut closed = vec![true; comp_of_root.len()];
    let mut boundary_edges = 0;
    for (&(a, _), &count) in &edges {
        if count % 2 == 1 {
            boundary_edges += 1;
            closed[vertex_comp[a as usize] as usize] = false;
        }
    }
    let triangle_component = mesh
        .triangles
        .iter()
        .map(|t| vertex_comp[canon[t[0] as usize] as usize])
        .collect();
    Topology {
        triangle_component,
        closed,
        boundary_edges,
    }
}

/// Whether every vertex is on or behind every triangle's plane (tolerance 1e-5 of the
/// scene size, [`sslf_model::mesh::is_convex`]). Checked exhaustively up to 20 000
/// triangles; larger meshes answer `false`.
pub fn is_convex(mesh: &Mesh) -> bool {
    mesh.triangles.len() <= 20_000 && sslf_model::mesh::is_convex(&mesh.positions, &mesh.triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sun_disc_membership_and_solid_angle() {
        let s = SunLight::new(&Sun {
            direction: [0.0, 0.0, 2.0],
            radiance: [1.0; 3],
            angular_radius: 0.01,
        });
        assert_eq!(s.dir, Vec3::Z);
        // 2π(1 − cos r) ≈ π r² for small r.
        assert!((s.solid_angle() - std::f32::consts::PI * 1e-4).abs() < 1e-8);
        let tilt = |a: f32| Vec3::new(a.sin(), 0.0, a.cos());
        assert!(s.contains(tilt(0.0099)));
        assert!(!s.contains(tilt(0.0101)));
        assert!(!s.contains(-Vec3::Z));
    }

    #[test]
    fn topology_counts_openings_per_component() {
        // One open square (4 boundary edges) and one closed tetrahedron.
        let positions = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(5.0, 1.0, 0.0),
            Vec3::new(5.0, 0.0, 1.0),
        ];
        let triangles = vec![
            [0, 1, 2],
            [0, 2, 3],
            [4, 6, 5],
            [4, 5, 7],
            [5, 6, 7],
            [6, 4, 7],
        ];
        let mesh = Mesh {
            positions,
            normals: Vec::new(),
            triangles,
        };
        let t = topology(&mesh);
        assert_eq!(t.boundary_edges, 4);
        assert_eq!(t.closed.len(), 2);
        assert!(!t.closed[t.triangle_component[0] as usize]);
        assert!(t.closed[t.triangle_component[2] as usize]);
        assert!(!is_convex(&mesh));
    }
}
