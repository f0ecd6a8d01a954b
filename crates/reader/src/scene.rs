//! The light field loaded for rendering: mesh, ray caster, light-source tables, probes (images
//! decoded on demand, one chunk each) and the stored kd-tree; and the plan of which effects a
//! render needs.

use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

use glam::Vec3;
use sslf_field::{LightField, ProbeInfo};
use sslf_model::{HdrImage, KdTree, KdTreeView, Mesh, RadianceTable, RayCaster};

use crate::distant::{DistantMap, DistantSettings};
use crate::error::{ReaderError, Result};

mod pixels;

use pixels::PixelCaches;

/// Which effects a render uses, and why (one line per decision), like the simulator's plan.
#[derive(Clone, Debug, PartialEq)]
pub struct ReaderPlan {
    /// Light-source triangles are resolved from their vertex tables, and a virtual object
    /// gets a direct pass from them (false when the container has no usable light source).
    pub light_sources: bool,
    /// Shadow rays towards the light sources (false when nothing can come between a shaded
    /// point and a light).
    pub shadow_rays: bool,
    /// Other surfaces and leaving rays are resolved from the probes (Eq. 6).
    pub probes: bool,
    /// Light arriving through openings (directions in which probes see out of the mesh: sky,
    /// sun) is sampled as distant light in a virtual object's direct pass (set by
    /// [`crate::render_object`] when some probe sees out; never for panoramas).
    pub distant_lights: bool,
    /// Probes are kept only where their segment to the hit point is unoccluded (false when
    /// the mesh is convex: nothing can block a probe's view).
    pub probe_visibility: bool,
    /// One line per decision.
    pub reasons: Vec<String>,
}

impl ReaderPlan {
    /// Human-readable summary, one effect per line.
    pub fn report(&self) -> String {
        let on = |b: bool| if b { "on " } else { "off" };
        let mut s = format!(
            "reader effects: light sources {} | shadow rays {} | probes {} | probe visibility {} | distant lights {}\n",
            on(self.light_sources),
            on(self.shadow_rays),
            on(self.probes),
            on(self.probe_visibility),
            on(self.distant_lights)
        );
        for r in &self.reasons {
            s.push_str("  - ");
            s.push_str(r);
            s.push('\n');
        }
        s
    }
}

/// The error for part `what` of the light field that could not be read (`cause`).
fn unreadable(what: &str, cause: &str) -> ReaderError {
    ReaderError::Missing(format!("{what}: {cause}"))
}

/// A `.sslf` light field ready for rendering. `Sync`: one instance serves all threads.
pub struct LightFieldScene {
    lf: LightField,
    /// The scene mesh.
    pub mesh: Mesh,
    /// Ray caster over the scene mesh.
    pub caster: RayCaster,
    /// Per triangle, its unit geometric normal ([`Mesh::geometric_normal`], computed once).
    triangle_normals: Vec<Vec3>,
    /// Per triangle: a light source whose three vertices all have tables.
    pub light_triangle: Vec<bool>,
    /// Light-source triangles flagged in the file but lacking a vertex table (not used).
    pub light_triangles_without_tables: usize,
    /// Radiance tables by vertex.
    pub tables: HashMap<u32, RadianceTable>,
    /// Every probe's pose, projection and size.
    pub probes: Vec<ProbeInfo>,
    images: Vec<OnceLock<std::result::Result<HdrImage, String>>>,
    tree: KdTree,
    convex_inside: bool,
    distant: OnceLock<std::result::Result<Option<DistantMap>, String>>,
    /// The per-pixel answers kept on first use ([`pixels`]).
    pixels: PixelCaches,
    /// The distant-light map's sun, found on first use.
    sun: OnceLock<Option<crate::sun::Sun>>,
    /// Leave out probe images that cannot be read instead of failing ([`Self::set_best_effort`]).
    best_effort: bool,
}

impl std::fmt::Debug for LightFieldScene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LightFieldScene")
            .field("triangles", &self.mesh.triangles.len())
            .field("tables", &self.tables.len())
            .field("probes", &self.probes.len())
            .finish()
    }
}

impl LightFieldScene {
    /// Opens `path`: reads the mesh, tables, probe records and kd-tree (probe images are
    /// decoded later, only those a render touches).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_light_field(LightField::open(path)?)
    }

    /// Loads from an open light field.
    pub fn from_light_field(lf: LightField) -> Result<Self> {
        let mesh = lf.mesh()?;
        let flags = lf.light_source_triangles()?;
        let tables = lf.tables()?;
        let probes = lf.probe_infos()?;
        let tree = match lf.kdtree()? {
            Some(stored) => {
                // An owned copy of the small arrays, their layout checked (conventions.md §6).
                let tree = stored.to_tree()?;
                if tree.index.len() != probes.len() {
                    return Err(ReaderError::Missing(format!(
                        "the kd-tree holds {} probes but the file has {}",
                        tree.index.len(),
                        probes.len()
                    )));
                }
                tree
            }
            None if probes.is_empty() => KdTree::default(),
            None => {
                return Err(ReaderError::Missing(
                    "the file has probes but no kd-tree".into(),
                ));
            }
        };
        let mut without = 0;
        let light_triangle: Vec<bool> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let flagged = flags.get(t).copied().unwrap_or(false);
                let ok = flagged && tri.iter().all(|v| tables.contains_key(v));
                without += (flagged && !ok) as usize;
                ok
            })
            .collect();
        let caster = RayCaster::new(&mesh.positions, &mesh.triangles);
        let triangle_normals = (0..mesh.triangles.len() as u32)
            .map(|t| mesh.geometric_normal(t))
            .collect();
        let convex_inside = sslf_model::mesh::plane_sides(&mesh.positions, &mesh.triangles).1;
        let images = (0..probes.len()).map(|_| OnceLock::new()).collect();
        let pixels = PixelCaches::new(&probes);
        Ok(LightFieldScene {
            lf,
            mesh,
            caster,
            triangle_normals,
            light_triangle,
            light_triangles_without_tables: without,
            tables,
            probes,
            images,
            tree,
            convex_inside,
            distant: OnceLock::new(),
            pixels,
            sun: OnceLock::new(),
            best_effort: false,
        })
    }

    /// Triangle `t`'s unit geometric normal, as [`Mesh::geometric_normal`] gives it (zero for a
    /// triangle that is not there), computed when the scene was opened.
    pub fn triangle_normal(&self, t: u32) -> Vec3 {
        self.triangle_normals
            .get(t as usize)
            .copied()
            .unwrap_or(Vec3::ZERO)
    }

    /// A best-effort read (`on`): a probe image that fails its checksum or does not decode is
    /// left out of every estimate (and listed by [`Self::unreadable_probes`]) instead of
    /// failing the render. Off by default: a damaged file is an error, never quietly changed
    /// pixels. The value rules of the small sections are checked at open either way.
    pub fn set_best_effort(&mut self, on: bool) {
        self.best_effort = on;
    }

    /// Whether reads are best-effort ([`Self::set_best_effort`]).
    pub fn best_effort(&self) -> bool {
        self.best_effort
    }

    /// The probes whose image could not be read so far, with the cause, in probe order.
    pub fn unreadable_probes(&self) -> Vec<(usize, String)> {
        self.images
            .iter()
            .enumerate()
            .filter_map(|(i, slot)| match slot.get() {
                Some(Err(e)) => Some((i, e.clone())),
                _ => None,
            })
            .collect()
    }

    /// The light field underneath (its container's read statistics show what was decoded).
    pub fn light_field(&self) -> &LightField {
        &self.lf
    }

    /// The probe kd-tree, searchable (`None` only if its arrays were rejected, which
    /// loading already rules out).
    pub fn tree(&self) -> Option<KdTreeView<'_>> {
        // The arrays were validated when loaded (and a search never panics on any arrays):
        // not checked again on every query.
        Some(self.tree.view())
    }

    /// Position of probe `i`.
    pub fn probe_position(&self, i: u32) -> Option<Vec3> {
        self.probes.get(i as usize).map(|p| p.pose.position)
    }

    /// Probe `i`'s image, decoded on first use (its chunk only) and kept.
    pub fn probe_image(&self, i: u32) -> Result<&HdrImage> {
        let slot = self
            .images
            .get(i as usize)
            .ok_or_else(|| ReaderError::Invalid(format!("no probe {i}")))?;
        slot.get_or_init(|| self.lf.probe_image(i as usize).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| unreadable(&format!("probe {i}"), e))
    }

    /// The distant-light map's sun ([`crate::sun::Sun`]): `None` without a map (a closed
    /// room, or one that cannot be built) or without a cell that stands out.
    pub fn sun(&self) -> Option<&crate::sun::Sun> {
        self.sun
            .get_or_init(|| {
                let map = self.distant_map().ok().flatten()?;
                crate::sun::Sun::from_map(map, self)
            })
            .as_ref()
    }

    /// Light through the mesh's openings as a map of world directions, solved on first use
    /// from every probe and kept ([`DistantMap::build`] with default settings); `None` when
    /// no probe pixel sees out. Decodes every probe image the first time.
    pub fn distant_map(&self) -> Result<Option<&DistantMap>> {
        self.distant
            .get_or_init(|| {
                DistantMap::build(self, DistantSettings::default()).map_err(|e| e.to_string())
            })
            .as_ref()
            .map(Option::as_ref)
            .map_err(|e| unreadable("distant light", e))
    }

    /// The distant-light map if a render has built it already (nothing is decoded).
    pub fn built_distant_map(&self) -> Option<&DistantMap> {
        self.distant.get()?.as_ref().ok()?.as_ref()
    }

    /// The first probe image, or the distant-light map, that could not be read so far: a
    /// render that met one (a failed checksum, a damaged chunk index or zstd frame) must not
    /// pass for a render of the whole light field, so every render ends with this check and
    /// fails with the probe and the cause.
    pub fn read_failure(&self) -> Result<()> {
        if let (Some((i, e)), false) = (
            self.unreadable_probes().into_iter().next(),
            self.best_effort,
        ) {
            return Err(unreadable(&format!("probe {i}"), &e));
        }
        if let Some(Err(e)) = self.distant.get() {
            return Err(unreadable("distant light", e));
        }
        Ok(())
    }

    /// Number of probe images decoded so far.
    pub fn decoded_probes(&self) -> usize {
        self.images.iter().filter(|s| s.get().is_some()).count()
    }

    /// Whether the scene mesh is the inside of a convex room (no surface hides another from
    /// a point inside).
    pub fn is_convex_inside(&self) -> bool {
        self.convex_inside
    }

    /// Whether any light-source triangle is usable.
    pub fn has_light_sources(&self) -> bool {
        self.light_triangle.iter().any(|&l| l)
    }

    /// The plan for rendering this light field, with an optional virtual object
    /// (`object_convex`: whether the object is a convex body; `None`: no object).
    pub fn plan(&self, object_convex: Option<bool>) -> ReaderPlan {
        let mut reasons = Vec::new();
        let n_light = self.light_triangle.iter().filter(|&&l| l).count();
        let light_sources = n_light > 0;
        if light_sources {
            reasons.push(format!(
                "{n_light} light-source triangles with vertex tables ({} vertices): direct light from their anisotropic point lights",
                self.tables.len()
            ));
        } else {
            reasons.push("no light-source triangle with tables: no direct pass".into());
        }
        if self.light_triangles_without_tables > 0 {
            reasons.push(format!(
                "{} flagged light-source triangles lack a vertex table and are resolved from the probes",
                self.light_triangles_without_tables
            ));
        }
        let probes = !self.probes.is_empty();
        reasons.push(if probes {
            format!(
                "{} probes: other surfaces and leaving rays by Eq. 6 from the nearest probes",
                self.probes.len()
            )
        } else {
            "no probes: surfaces other than light sources are black".into()
        });
        let probe_visibility = probes && !self.convex_inside;
        if probes {
            reasons.push(if self.convex_inside {
                "the mesh is a convex room: nothing hides a hit point from a probe, no visibility test".into()
            } else {
                "the mesh is not a convex room: probes are kept only where they see the hit point".into()
            });
        }
        // A convex object cannot shadow its own lit side; a convex room cannot come between
        // two points inside it.
        let can_occlude = !self.convex_inside || object_convex == Some(false);
        let shadow_rays = light_sources && object_convex.is_some() && can_occlude;
        if object_convex.is_some() && light_sources {
            reasons.push(if shadow_rays {
                "something can come between the object and the lights: shadow rays on".into()
            } else {
                "nothing can occlude the lights: no shadow rays".into()
            });
        }
        ReaderPlan {
            light_sources,
            shadow_rays,
            probes,
            probe_visibility,
            distant_lights: false,
            reasons,
        }
    }
}
