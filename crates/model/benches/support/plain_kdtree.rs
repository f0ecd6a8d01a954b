//! A plain kd-tree written the textbook way, the bench's second reference for the probe
//! kd-tree: explicit nodes, buckets of up to 8 points, median split on the widest axis, a
//! depth-first search that prunes on the distance to the splitting plane. Bench code only: it
//! answers the same 3-NN queries so the bench can check and time them side by side.

/// One node: a bucket of points or a split.
enum Node {
    Leaf {
        start: u32,
        end: u32,
    },
    Split {
        axis: u8,
        value: f32,
        left: u32,
        right: u32,
    },
}

/// The tree: nodes, and the points reordered so each bucket is contiguous.
pub struct PlainKdTree {
    nodes: Vec<Node>,
    pts: Vec<[f32; 3]>,
    ids: Vec<u32>,
}

const BUCKET: usize = 8;

impl PlainKdTree {
    pub fn build(points: &[[f32; 3]]) -> PlainKdTree {
        let mut ids: Vec<u32> = (0..points.len() as u32).collect();
        let mut nodes = Vec::new();
        build(points, &mut ids, 0, &mut nodes);
        let pts = ids.iter().map(|&i| points[i as usize]).collect();
        PlainKdTree { nodes, pts, ids }
    }

    /// The 3 nearest points of `q` (point number, squared distance), nearest first.
    pub fn knn3(&self, q: [f32; 3]) -> [(f32, u32); 3] {
        let mut best = [(f32::INFINITY, u32::MAX); 3];
        if !self.nodes.is_empty() {
            self.search(0, q, &mut best);
        }
        best
    }

    fn search(&self, node: usize, q: [f32; 3], best: &mut [(f32, u32); 3]) {
        match self.nodes[node] {
            Node::Leaf { start, end } => {
                for s in start as usize..end as usize {
                    let p = self.pts[s];
                    let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2);
                    if d < best[2].0 {
                        best[2] = (d, self.ids[s]);
                        if best[2].0 < best[1].0 {
                            best.swap(1, 2);
                            if best[1].0 < best[0].0 {
                                best.swap(0, 1);
                            }
                        }
                    }
                }
            }
            Node::Split {
                axis,
                value,
                left,
                right,
            } => {
                let diff = q[axis as usize] - value;
                let (near, far) = if diff <= 0.0 {
                    (left, right)
                } else {
                    (right, left)
                };
                self.search(near as usize, q, best);
                if diff * diff < best[2].0 {
                    self.search(far as usize, q, best);
                }
            }
        }
    }
}

fn build(points: &[[f32; 3]], ids: &mut [u32], offset: usize, nodes: &mut Vec<Node>) -> u32 {
    let me = nodes.len() as u32;
    if ids.len() <= BUCKET {
        nodes.push(Node::Leaf {
            start: offset as u32,
            end: (offset + ids.len()) as u32,
        });
        return me;
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for &i in ids.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(points[i as usize][k]);
            hi[k] = hi[k].max(points[i as usize][k]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let m = ids.len() / 2;
    ids.select_nth_unstable_by(m, |&a, &b| {
        points[a as usize][axis].total_cmp(&points[b as usize][axis])
    });
    let value = points[ids[m] as usize][axis];
    nodes.push(Node::Split {
        axis: axis as u8,
        value,
        left: 0,
        right: 0,
    });
    let (l, r) = ids.split_at_mut(m);
    let left = build(points, l, offset, nodes);
    let right = build(points, r, offset + m, nodes);
    nodes[me as usize] = Node::Split {
        axis: axis as u8,
        value,
        left,
        right,
    };
    me
}
