//! Which light-source triangles make one light ([`LightGroups`]).

use std::collections::BTreeMap;

use crate::mesh::Mesh;

/// Which light each light-source triangle belongs to: light triangles that touch (share a
/// vertex position) and that `same` pairs are one light, of one radiance, directly or through
/// others.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LightGroups {
    /// Per triangle of the mesh: its light, `u32::MAX` when it is not a light source.
    of: Vec<u32>,
    count: usize,
}

impl LightGroups {
    /// Groups `light_triangles` of `mesh` (out-of-range numbers are skipped).
    pub fn new(mesh: &Mesh, light_triangles: &[u32], same: impl Fn(u32, u32) -> bool) -> Self {
        let n = mesh.triangles.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn root(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                let up = parent[parent[x as usize] as usize];
                parent[x as usize] = up;
                x = up;
            }
            x
        }
        let lights: Vec<u32> = light_triangles
            .iter()
            .copied()
            .filter(|&t| (t as usize) < n)
            .collect();
        let mut at: BTreeMap<[u32; 3], Vec<u32>> = BTreeMap::new();
        for &t in &lights {
            for &v in &mesh.triangles[t as usize] {
                if let Some(p) = mesh.positions.get(v as usize) {
                    at.entry(p.to_array().map(f32::to_bits))
                        .or_default()
                        .push(t);
                }
            }
        }
        for tris in at.values() {
            for (k, &a) in tris.iter().enumerate() {
                for &b in &tris[k + 1..] {
                    if same(a, b) {
                        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                        if ra != rb {
                            parent[ra.max(rb) as usize] = ra.min(rb);
                        }
                    }
                }
            }
        }
        let mut of = vec![u32::MAX; n];
        let mut number: BTreeMap<u32, u32> = BTreeMap::new();
        for &t in &lights {
            let r = root(&mut parent, t);
            let next = number.len() as u32;
            of[t as usize] = *number.entry(r).or_insert(next);
        }
        LightGroups {
            of,
            count: number.len(),
        }
    }

    /// The light triangle `t` belongs to; `None` when it is not a light source.
    pub fn group(&self, t: u32) -> Option<u32> {
        self.of.get(t as usize).copied().filter(|&g| g != u32::MAX)
    }

    /// How many lights there are.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The light-source triangles, ascending.
    pub(super) fn light_triangles(&self) -> impl Iterator<Item = u32> + '_ {
        self.of
            .iter()
            .enumerate()
            .filter(|(_, g)| **g != u32::MAX)
            .map(|(t, _)| t as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// Light triangles that touch are one light unless told apart; a triangle elsewhere is
    /// another.
    #[test]
    fn touching_light_triangles_are_grouped() {
        let p = |x: f32, y: f32| Vec3::new(x, y, 0.0);
        // Two triangles sharing an edge through distinct vertices (as an OBJ of two objects
        // gives), and one far away.
        let mesh = Mesh {
            positions: vec![
                p(0.0, 0.0),
                p(1.0, 0.0),
                p(1.0, 1.0),
                p(0.0, 0.0),
                p(1.0, 1.0),
                p(0.0, 1.0),
                p(5.0, 5.0),
                p(6.0, 5.0),
                p(6.0, 6.0),
            ],
            normals: Vec::new(),
            triangles: vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]],
        };
        let g = LightGroups::new(&mesh, &[0, 1, 2], |_, _| true);
        assert_eq!(g.count(), 2);
        assert_eq!(g.group(0), g.group(1));
        assert_ne!(g.group(0), g.group(2));
        let apart = LightGroups::new(&mesh, &[0, 1], |a, b| a == b);
        assert_eq!(apart.count(), 2);
        assert_eq!(apart.group(2), None);
    }
}
