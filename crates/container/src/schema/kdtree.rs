//! The probe kd-tree in the pointer-free `implicit-median-v1` layout (conventions §6), searchable
//! straight from the mapped arrays.

use std::borrow::Cow;
use std::io::Write;

use crate::error::{ContainerError, Result};
use crate::reader::Container;
use crate::section::{DType, kinds};
use crate::writer::{ContainerWriter, Storage};

use super::count_mismatch;

/// A kd-tree to write: slot arrays in tree order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KdTreeData {
    /// Probe number at each slot (a permutation of the probes).
    pub index: Vec<u32>,
    /// Position at each slot (the probe's position).
    pub positions: Vec<[f32; 3]>,
    /// Split axis at each slot (0, 1 or 2).
    pub axes: Vec<u8>,
}

/// A kd-tree read from a container; the arrays are borrowed from the map.
#[derive(Clone, Debug)]
pub struct KdTreeArrays<'a> {
    /// Probe number at each slot.
    pub index: Cow<'a, [u32]>,
    /// Position at each slot.
    pub positions: Cow<'a, [[f32; 3]]>,
    /// Split axis at each slot.
    pub axes: Cow<'a, [u8]>,
}

impl KdTreeData {
    /// Writes the three slot arrays, uncompressed.
    pub fn write<W: Write>(&self, w: &mut ContainerWriter<W>) -> Result<()> {
        if self.positions.len() != self.index.len() || self.axes.len() != self.index.len() {
            return Err(ContainerError::InvalidInput(
                "kd-tree arrays differ in length".into(),
            ));
        }
        check_layout(&self.index, &self.positions, &self.axes)
            .map_err(|e| ContainerError::InvalidInput(e.to_string()))?;
        w.write_section(
            kinds::KDTREE_INDEX,
            DType::U32,
            1,
            &self.index,
            Storage::Raw,
        )?;
        w.write_section(
            kinds::KDTREE_POSITIONS,
            DType::F32,
            3,
            &self.positions,
            Storage::Raw,
        )?;
        w.write_section(kinds::KDTREE_AXES, DType::U8, 1, &self.axes, Storage::Raw)
    }
}

/// Checks the layout rules of conventions §6: `index` is a permutation, axes are 0–2, and every
/// node separates its two subtrees on its axis. Costs O(n log n).
pub fn check_layout(index: &[u32], positions: &[[f32; 3]], axes: &[u8]) -> Result<()> {
    const W: &str = "kdtree";
    let n = index.len();
    let mut seen = vec![false; n];
    for (s, &p) in index.iter().enumerate() {
        if p as usize >= n || std::mem::replace(&mut seen[p as usize], true) {
            return Err(ContainerError::format(
                W,
                0,
                format!("slot {s}: probe {p} is out of range or repeated"),
            ));
        }
    }
    if let Some(s) = axes.iter().position(|&a| a > 2) {
        return Err(ContainerError::format(
            W,
            0,
            format!("slot {s}: axis {} is not 0, 1 or 2", axes[s]),
        ));
    }
    if let Some(s) = positions
        .iter()
        .position(|p| p.iter().any(|v| !v.is_finite()))
    {
        return Err(ContainerError::format(
            W,
            0,
            format!("slot {s}: position is not finite"),
        ));
    }
    let mut stack = vec![(0usize, n)];
    while let Some((lo, hi)) = stack.pop() {
        if lo >= hi {
            continue;
        }
        let m = lo + (hi - lo) / 2;
        let a = axes[m] as usize;
        let split = positions[m][a];
        let left_ok = positions[lo..m].iter().all(|p| p[a] <= split);
        let right_ok = positions[m + 1..hi].iter().all(|p| p[a] >= split);
        if !(left_ok && right_ok) {
            return Err(ContainerError::format(
                W,
                0,
                format!("node at slot {m} does not separate slots [{lo}, {hi}) on axis {a}"),
            ));
        }
        stack.push((lo, m));
        stack.push((m + 1, hi));
    }
    Ok(())
}

impl Container {
    /// The probe kd-tree, or `None` when absent. Lengths are checked here; the layout rules by
    /// [`Container::validate`].
    pub fn kdtree(&self) -> Result<Option<KdTreeArrays<'_>>> {
        if self.section(kinds::KDTREE_INDEX).is_none() {
            return Ok(None);
        }
        let index: Cow<'_, [u32]> = self.read_all(kinds::KDTREE_INDEX)?;
        let positions: Cow<'_, [[f32; 3]]> = self.read_all(kinds::KDTREE_POSITIONS)?;
        let axes: Cow<'_, [u8]> = self.read_all(kinds::KDTREE_AXES)?;
        let n = index.len() as u64;
        if positions.len() as u64 != n || axes.len() as u64 != n {
            return Err(count_mismatch(
                "kdtree",
                "kdtree.positions/axes",
                positions.len() as u64,
                "kdtree.index",
                n,
            ));
        }
        Ok(Some(KdTreeArrays {
            index,
            positions,
            axes,
        }))
    }
}
