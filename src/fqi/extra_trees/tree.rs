//! One fitted tree of an Extra Trees forest as three flat arrays (feature, left child,
//! threshold-or-value): the two children of a node are adjacent, so the right child is
//! `left + 1`. This file owns that representation: inspection ([`Node`], paths, depth), the
//! routing of rows to leaves (one at a time, or `LANES` in lockstep for the forest's block
//! predictions) and the structural checks a deserialised tree must pass. Trees are built
//! only by `grow`, which writes the arrays directly.

use serde::{Deserialize, Serialize};

/// `feature` value marking a leaf.
pub(super) const LEAF: u32 = u32::MAX;

/// Rows routed through a tree in lockstep.
pub(super) const LANES: usize = 8;

/// One fitted tree as flat node arrays. Node 0 is the root; an internal node k sends a row
/// with `row[feature[k]] ≤ value[k]` to `left[k]`, otherwise to `left[k] + 1`; a leaf
/// (`feature[k] == u32::MAX`) predicts `value[k]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    pub(super) feature: Vec<u32>,
    pub(super) left: Vec<u32>,
    pub(super) value: Vec<f64>,
}

/// A node of a [`Tree`], for inspection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Node {
    Leaf {
        value: f64,
    },
    Split {
        feature: usize,
        threshold: f64,
        left: usize,
        right: usize,
    },
}

impl Tree {
    /// Number of nodes (internal and leaves).
    pub fn node_count(&self) -> usize {
        self.feature.len()
    }

    /// Node `k` (`k < node_count()`).
    pub fn node(&self, k: usize) -> Node {
        if self.feature[k] == LEAF {
            Node::Leaf {
                value: self.value[k],
            }
        } else {
            let left = self.left[k] as usize;
            Node::Split {
                feature: self.feature[k] as usize,
                threshold: self.value[k],
                left,
                right: left + 1,
            }
        }
    }

    /// The leaf `row` falls into, and the nodes on its path from the root (root first).
    pub fn path(&self, row: &[f64]) -> Vec<usize> {
        let mut k = 0;
        let mut path = vec![0];
        while self.feature[k] != LEAF {
            k = self.child(k, row);
            path.push(k);
        }
        path
    }

    /// Longest root-to-leaf path, in edges (a single leaf has depth 0).
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((k, depth)) = stack.pop() {
            deepest = deepest.max(depth);
            if self.feature[k] != LEAF {
                let l = self.left[k] as usize;
                stack.push((l, depth + 1));
                stack.push((l + 1, depth + 1));
            }
        }
        deepest
    }

    /// The leaves of `LANES` rows (row-major, `d` per row), routed in lockstep: the lanes'
    /// descents are independent, so their loads and comparisons overlap instead of each
    /// level waiting on the previous (and on a mispredicted branch).
    pub(super) fn leaves_of_group(&self, group: &[f64], d: usize) -> [usize; LANES] {
        let mut k = [0usize; LANES];
        loop {
            let mut moved = false;
            for (l, k) in k.iter_mut().enumerate() {
                let f = self.feature[*k];
                if f != LEAF {
                    let goes_left = group[l * d + f as usize] <= self.value[*k];
                    *k = self.left[*k] as usize + 1 - goes_left as usize;
                    moved = true;
                }
            }
            if !moved {
                return k;
            }
        }
    }

    /// This tree's prediction for `row`.
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        let mut k = 0;
        while self.feature[k] != LEAF {
            k = self.child(k, row);
        }
        self.value[k]
    }

    /// The child of internal node k that `row` goes to: `left` if `x ≤ threshold`, else the
    /// adjacent right child.
    #[inline]
    fn child(&self, k: usize, row: &[f64]) -> usize {
        let l = self.left[k] as usize;
        if row[self.feature[k] as usize] <= self.value[k] {
            l
        } else {
            l + 1
        }
    }

    /// Structural checks for a deserialised tree: equal array lengths, children after their
    /// parent and in range (so every path ends), features in range, finite values.
    pub(super) fn check(&self, n_features: usize) -> Result<(), String> {
        let len = self.feature.len();
        if len == 0 || self.left.len() != len || self.value.len() != len {
            return Err(format!(
                "node arrays of lengths {}, {}, {}",
                len,
                self.left.len(),
                self.value.len()
            ));
        }
        for k in 0..len {
            if !self.value[k].is_finite() {
                return Err(format!("node {k} holds {}", self.value[k]));
            }
            if self.feature[k] == LEAF {
                continue;
            }
            let l = self.left[k] as usize;
            if l <= k || l + 1 >= len {
                return Err(format!(
                    "node {k} has children {l}, {} of {len} nodes",
                    l + 1
                ));
            }
            if self.feature[k] as usize >= n_features {
                return Err(format!(
                    "node {k} splits on feature {} of {n_features}",
                    self.feature[k]
                ));
            }
        }
        Ok(())
    }
}
