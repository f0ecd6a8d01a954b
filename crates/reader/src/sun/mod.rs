//! Where a compact distant light (the sun) falls: a surface point is sunlit when rays from it
//! towards the distant-light map's sun cells leave the mesh for at least half of the sun's
//! light.
//!
//! A sunlit patch on the floor has an edge as sharp as a lamp's, hundreds of times brighter
//! on one side. A probe pixel whose footprint on the floor straddles it holds a blend, and
//! read for a point just outside the patch (or just inside) it puts the edge a probe pixel
//! off. So a surface point is read, where it can be, from probe pixels whose whole footprint
//! agrees with it: all sunlit for a sunlit point, all in shadow for a shadowed one
//! (`Resolver`'s selection, `crate::radiance`).

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU8, Ordering};

use glam::Vec3;
use sslf_model::RayCaster;

use crate::distant::DistantMap;
use crate::scene::LightFieldScene;

mod fit;

/// A map cell is part of the sun when its luminance is this many times the median of the
/// seen cells': a sun's radiance is its irradiance over a disc 0.5° wide, orders of magnitude
/// above any part of a sky.
pub const SUN_CONTRAST: f32 = 100.0;
/// Most sun cells kept (the brightest): a sun spans a few cells of the 512 × 256 map.
pub const MAX_SUN_CELLS: usize = 16;
/// Sub-rays per side through a probe pixel to find whether its footprint is all sunlit, all
/// in shadow, or both.
const FOOTPRINT_SUB: u32 = 4;
/// How far along its normal a surface point is moved before its ray towards the sun, scene
/// units (a metre-scale room: 0.1 mm), so it does not meet its own triangle.
pub(crate) const SURFACE_OFFSET: f32 = 1e-4;

/// What a probe pixel's footprint holds of the sun's light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SunState {
    /// Every sub-ray's surface point is sunlit.
    Lit,
    /// None is.
    Shadow,
    /// Some are, some are not (or a sub-ray leaves the mesh or meets nothing usable).
    Mixed,
}

impl SunState {
    fn code(self) -> u8 {
        match self {
            SunState::Lit => 1,
            SunState::Shadow => 2,
            SunState::Mixed => 3,
        }
    }
    fn from_code(c: u8) -> Option<Self> {
        match c {
            1 => Some(SunState::Lit),
            2 => Some(SunState::Shadow),
            3 => Some(SunState::Mixed),
            _ => None,
        }
    }
}

/// The sun's directions and, per probe pixel asked about, its [`SunState`] (kept).
#[derive(Debug)]
pub struct Sun {
    /// The distant-light map's cells that hold the sun's light, sorted.
    cells: Vec<u32>,
    dirs: Vec<Vec3>,
    /// Each direction's share of the sun's light (summing to 1).
    shares: Vec<f32>,
    pixels: Vec<OnceLock<Vec<AtomicU8>>>,
}

impl Sun {
    /// The sun of `map`, the distant-light map of `scene`: its brightest cells' centre of
    /// light, moved to where the sun patches' edges in the probes put it (`fit::refine`);
    /// the cells themselves where the probes show no such edge. `None` when no cell stands
    /// out [`SUN_CONTRAST`] times above the median.
    pub fn from_map(map: &DistantMap, scene: &LightFieldScene) -> Option<Sun> {
        let mut ids = map.bright_cell_indices(SUN_CONTRAST, MAX_SUN_CELLS);
        let cells = map.disc(&ids);
        ids.sort_unstable();
        let centre = cells
            .iter()
            .fold(Vec3::ZERO, |a, (d, share)| a + *d * *share)
            .try_normalize()?;
        let (dirs, shares): (Vec<Vec3>, Vec<f32>) = match fit::refine(scene, centre) {
            Some(d) => (vec![d], vec![1.0]),
            None => cells.into_iter().unzip(),
        };
        Some(Sun {
            cells: ids,
            dirs,
            shares,
            pixels: (0..scene.probes.len()).map(|_| OnceLock::new()).collect(),
        })
    }

    /// The sun's directions: the fitted one, or the map's cells brightest first.
    pub fn directions(&self) -> &[Vec3] {
        &self.dirs
    }

    /// Each of [`Self::directions`]' share of the sun's light (summing to 1).
    pub fn shares(&self) -> &[f32] {
        &self.shares
    }

    /// The distant-light map's cells that hold the sun's light (sorted cell indices).
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// The share of the sun's light that leaves the mesh from `p` (rays towards
    /// [`Self::directions`], weighted by [`Self::shares`]).
    pub fn open_share(&self, caster: &RayCaster, p: Vec3) -> f32 {
        self.dirs
            .iter()
            .zip(&self.shares)
            .filter(|(s, _)| !caster.occluded(p, **s, f32::INFINITY))
            .map(|(_, share)| share)
            .sum()
    }

    /// Whether surface point `p` of unit normal `n` (facing the side it is seen from) is
    /// sunlit: rays towards the sun cells it faces leave the mesh for at least half of the
    /// sun's light. The map cannot place a sun finer than a probe pixel and spreads it over
    /// cells up to a degree apart; with any cell counting, the lit patch grew by that spread
    /// (the sample's floor patch a probe pixel wider than the truth's, seen from its low
    /// held-out views), and half the light puts its edge where the sun's centre of light is.
    pub fn lit(&self, caster: &RayCaster, p: Vec3, n: Vec3) -> bool {
        let origin = p + n * SURFACE_OFFSET;
        let mut open = 0.0;
        for (&s, &share) in self.dirs.iter().zip(&self.shares) {
            if n.dot(s) > 0.0 && !caster.occluded(origin, s, f32::INFINITY) {
                open += share;
            }
            if open >= 0.5 {
                return true;
            }
        }
        false
    }

    /// The sun state of the surface seen through pixel `(i, j)` of probe `probe`
    /// (`FOOTPRINT_SUB`² sub-rays), measured the first time it is asked about; `None` for a
    /// probe or pixel that does not exist.
    pub fn pixel_state(
        &self,
        scene: &LightFieldScene,
        probe: u32,
        i: u32,
        j: u32,
    ) -> Option<SunState> {
        let info = scene.probes.get(probe as usize)?;
        let (w, h) = (info.width, info.height);
        if i >= w || j >= h {
            return None;
        }
        let cells = self.pixels.get(probe as usize)?.get_or_init(|| {
            (0..w as usize * h as usize)
                .map(|_| AtomicU8::new(0))
                .collect()
        });
        let cell = &cells[(j * w + i) as usize];
        if let Some(s) = SunState::from_code(cell.load(Ordering::Relaxed)) {
            return Some(s);
        }
        let pos = info.pose.position;
        let (mut lit, mut dark) = (false, false);
        for d in info.projection.sub_pixel_dirs(i, j, w, h, FOOTPRINT_SUB) {
            let wd = info.pose.dir_to_world(d);
            match scene.caster.closest_hit(pos, wd, f32::INFINITY) {
                Some(hit) => {
                    let n = if hit.geometric_normal.dot(wd) < 0.0 {
                        hit.geometric_normal
                    } else {
                        -hit.geometric_normal
                    };
                    if self.lit(&scene.caster, hit.point, n) {
                        lit = true;
                    } else {
                        dark = true;
                    }
                }
                None => {
                    lit = true;
                    dark = true;
                }
            }
        }
        let state = match (lit, dark) {
            (true, false) => SunState::Lit,
            (false, true) => SunState::Shadow,
            _ => SunState::Mixed,
        };
        cell.store(state.code(), Ordering::Relaxed);
        Some(state)
    }
}
