//! The current level as the policies see it: each cell's label (`u8`
//! planes, [`NO_CLUSTER`] outside `F`), each cluster's centroid cell, and
//! the admissible mask `M_ℓ` (the unvisited centroids, Sec. III-C b) with
//! its bookkeeping.

use super::{ClusterConfig, Clusters, NONE8, NO_CLUSTER};

impl<const N: usize, const M: usize> Clusters<N, M> {
    /// A borrowed, capacity-free view for the policies.
    pub fn view(&self) -> ClustersRef<'_> {
        let n = self.count as usize;
        ClustersRef {
            label: &self.plane[self.cur],
            centroid: &self.centroid[..n],
            visited: &self.visited[..n],
            level: self.level,
            last_level: self.last_level,
            cfg: self.cfg,
        }
    }

    /// Number of clusters at this level.
    pub fn len(&self) -> usize {
        self.count as usize
    }
    /// Whether there are no clusters.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The refinement level `ℓ`.
    pub fn level(&self) -> u8 {
        self.level
    }
    /// Whether no finer level exists.
    pub fn is_last_level(&self) -> bool {
        self.last_level
    }
    /// See [`ClustersRef::label`].
    pub fn label(&self, cell: usize) -> u16 {
        self.view().label(cell)
    }
    /// See [`ClustersRef::centroid`].
    pub fn centroid(&self, m: usize) -> Option<usize> {
        self.view().centroid(m)
    }
    /// See [`ClustersRef::is_admissible`].
    pub fn is_admissible(&self, m: usize) -> bool {
        self.view().is_admissible(m)
    }
    /// See [`ClustersRef::admissible`].
    pub fn admissible(&self) -> impl Iterator<Item = usize> + '_ {
        self.view().admissible()
    }
    /// See [`ClustersRef::admissible_count`].
    pub fn admissible_count(&self) -> usize {
        self.view().admissible_count()
    }

    /// Mark cluster `m` visited (e.g. its centroid was reached or found
    /// unreachable).
    pub fn mark_visited(&mut self, m: usize) {
        if m < self.len() {
            self.visited[m] = true;
        }
    }
    /// Mark every centroid located at `cell` visited. Returns whether any was.
    pub fn visit_cell(&mut self, cell: usize) -> bool {
        let mut any = false;
        for m in 0..self.len() {
            if self.centroid[m] as usize == cell && !self.visited[m] {
                self.visited[m] = true;
                any = true;
            }
        }
        any
    }
}

/// A borrowed, capacity-free view of [`Clusters`]: labels, centroids and the
/// admissible mask of the current level.
#[derive(Clone, Copy, Debug)]
pub struct ClustersRef<'a> {
    label: &'a [u8],
    centroid: &'a [u16],
    visited: &'a [bool],
    level: u8,
    last_level: bool,
    cfg: ClusterConfig,
}

impl<'a> ClustersRef<'a> {
    /// Number of clusters at this level.
    pub fn len(&self) -> usize {
        self.centroid.len()
    }
    /// Whether there are no clusters.
    pub fn is_empty(&self) -> bool {
        self.centroid.is_empty()
    }
    /// The refinement level `ℓ`.
    pub fn level(&self) -> u8 {
        self.level
    }
    /// Whether no finer level exists.
    pub fn is_last_level(&self) -> bool {
        self.last_level
    }
    /// The configuration of the last build.
    pub fn config(&self) -> ClusterConfig {
        self.cfg
    }
    /// Cluster label of a cell, or [`NO_CLUSTER`].
    pub fn label(&self, cell: usize) -> u16 {
        match self.label.get(cell) {
            Some(&l) if l != NONE8 => l as u16,
            _ => NO_CLUSTER,
        }
    }
    /// The snapped centroid cell of cluster `m`.
    pub fn centroid(&self, m: usize) -> Option<usize> {
        if m < self.len() {
            Some(self.centroid[m] as usize)
        } else {
            None
        }
    }
    /// Whether cluster `m` is in the admissible mask `M_ℓ`.
    pub fn is_admissible(&self, m: usize) -> bool {
        m < self.len() && !self.visited[m]
    }
    /// Admissible cluster indices, ascending.
    pub fn admissible(&self) -> impl Iterator<Item = usize> + 'a {
        let visited = self.visited;
        (0..visited.len()).filter(move |&m| !visited[m])
    }
    /// Number of admissible clusters.
    pub fn admissible_count(&self) -> usize {
        self.admissible().count()
    }
}
