//! Point location over a table's stored triangles: a uniform grid of triangle lists over the
//! disk (a table rebuilt from its plain-data form has triangles but no spade triangulation).

use glam::DVec2;

use super::geometry::c64;

/// Uniform grid of triangle lists over the coordinates' bounding box.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Grid {
    lo: DVec2,
    inv_cell: DVec2,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    pub(super) fn new(coords: &[[f32; 2]], triangles: &[[u32; 3]]) -> Grid {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for t in triangles {
            for &v in t {
                let p = c64(coords[v as usize]);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let side = ((triangles.len() as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 256);
        let ext = (hi - lo).max(DVec2::splat(1e-12));
        let inv_cell = DVec2::new(side as f64 / ext.x, side as f64 / ext.y);
        let (nx, ny) = (side, side);
        let cell_range = |t: &[u32; 3]| {
            let mut a = DVec2::splat(f64::INFINITY);
            let mut b = DVec2::splat(f64::NEG_INFINITY);
            for &v in t {
                let p = c64(coords[v as usize]);
                a = a.min(p);
                b = b.max(p);
            }
            // Pad by a hair so points on shared edges find both triangles.
            let pad = 1e-9;
            let cx = |x: f64| {
                ((x - lo.x) * inv_cell.x)
                    .floor()
                    .clamp(0.0, (nx - 1) as f64) as usize
            };
            let cy = |y: f64| {
                ((y - lo.y) * inv_cell.y)
                    .floor()
                    .clamp(0.0, (ny - 1) as f64) as usize
            };
            (cx(a.x - pad), cx(b.x + pad), cy(a.y - pad), cy(b.y + pad))
        };
        let mut counts = vec![0u32; nx * ny + 1];
        for t in triangles {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[y * nx + x + 1] += 1;
                }
            }
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; *counts.last().unwrap_or(&0) as usize];
        for (ti, t) in triangles.iter().enumerate() {
            let (x0, x1, y0, y1) = cell_range(t);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[fill[c] as usize] = ti as u32;
                    fill[c] += 1;
                }
            }
        }
        Grid {
            lo,
            inv_cell,
            nx,
            ny,
            start: counts,
            items,
        }
    }

    /// Triangles whose bounding box touches the cell containing `p` (empty outside the grid).
    pub(super) fn candidates(&self, p: DVec2) -> &[u32] {
        let fx = (p.x - self.lo.x) * self.inv_cell.x;
        let fy = (p.y - self.lo.y) * self.inv_cell.y;
        let eps = 1e-6;
        if !(fx >= -eps && fy >= -eps && fx <= self.nx as f64 + eps && fy <= self.ny as f64 + eps) {
            return &[];
        }
        let x = (fx.floor().max(0.0) as usize).min(self.nx - 1);
        let y = (fy.floor().max(0.0) as usize).min(self.ny - 1);
        let c = y * self.nx + x;
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}
