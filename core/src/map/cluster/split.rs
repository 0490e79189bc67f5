//! [`Refinement::Split`](super::Refinement::Split): the next level by
//! splitting every cluster in two (a 2-means inside each), `O(|F|)` per
//! iteration whatever `k` is and with no per-cell scratch, and the snap of
//! centroids to member cells that it ends with.

use super::kmeans::{dist2, fixed, mean};
use super::{Clusters, NO_CLUSTER};
use crate::map::grid::GridRef;

/// Which clusters of a level split, and where their halves go.
struct Plan<const M: usize> {
    /// Clusters before the split.
    k: usize,
    /// Clusters after it, before empty halves are dropped.
    total: usize,
    /// The index of each splitting cluster's second half ([`NO_CLUSTER`]:
    /// it does not split).
    second: [u16; M],
    /// The cluster each second half (`k..total`) splits off.
    parent: [u16; M],
}

impl<const N: usize, const M: usize> Clusters<N, M> {
    /// Refine to the next level by splitting clusters in two: every cluster
    /// of at least two cells, largest first (lowest index on ties), while
    /// the count stays within `min(|F|, M)`, so `k` doubles as the paper's
    /// schedule `k_ℓ = min(2^ℓ k0, |F|)` says. Each split is a 2-means
    /// inside the cluster: seeds are the member farthest from the cluster's
    /// mean and the member farthest from that one (lowest index on ties),
    /// then Lloyd iterations between the two halves only. A cell never
    /// changes parent, so every pass is one walk over `F` for all clusters
    /// at once: the cost is `O(|F|)` per iteration whatever `k` is, with no
    /// per-cell scratch (the plain global Lloyd with farthest-point seeding
    /// was `O(k |F|)`: 23 M instructions in one decision on the apartment
    /// at `k = 128`). The first half keeps the parent's index; the
    /// second gets the next free one.
    // Not inlined: its ~5.6 KiB of per-cluster arrays would otherwise be in
    // the frame of every caller of a refinement, used or not.
    #[inline(never)]
    pub fn split(&mut self, grid: GridRef<'_>) {
        let k = self.count as usize;
        let cap = self.cap(grid);
        self.level = self.level.saturating_add(1);
        // Members and coordinate sums per cluster (a sum of x over at most
        // N ≤ 65 536 cells of a grid w wide is below N·w/2 ≤ 2^31).
        let mut sum = [(0u32, 0u32, 0u32); M];
        for i in grid.reachable().iter() {
            let l = self.plane[self.cur][i] as usize;
            if l < k {
                let (c, r) = grid.coords(i);
                sum[l].0 += c as u32;
                sum[l].1 += r as u32;
                sum[l].2 += 1;
            }
        }
        let plan = Plan::new(&sum, k, cap);
        if plan.total == k {
            self.last_level = true;
            return;
        }
        let mut centers = [(0i32, 0i32); M];
        self.split_seeds(grid, &plan, &sum, &mut centers);
        self.two_means(grid, &plan, &mut centers, &mut sum);
        // A half left empty is dropped (as in the level build), keeping the
        // order of the rest.
        let mut remap = [NO_CLUSTER; M];
        let mut kept = 0usize;
        for m in 0..plan.total {
            if sum[m].2 > 0 {
                remap[m] = kept as u16;
                centers[kept] = centers[m];
                kept += 1;
            }
        }
        if kept != plan.total {
            let labels = &mut self.plane[self.cur];
            for i in grid.reachable().iter() {
                labels[i] = remap[labels[i] as usize] as u8;
            }
        }
        self.last_level = kept >= cap;
        self.snap(grid, &centers, kept);
    }

    /// The two seeds of each splitting cluster: the member farthest from
    /// its mean (`centers[m]`), then the member farthest from that one
    /// (`centers[second[m]]`); a cluster that does not split keeps its
    /// mean.
    fn split_seeds(
        &self,
        grid: GridRef<'_>,
        plan: &Plan<M>,
        sum: &[(u32, u32, u32); M],
        centers: &mut [(i32, i32); M],
    ) {
        let (k, second) = (plan.k, &plan.second);
        for m in 0..k {
            centers[m] = mean(sum[m]);
        }
        let mut from = *centers;
        for round in 0..2 {
            // With two or more distinct members, some member is at a
            // positive distance, so `far` is a member.
            let mut far = [(0u32, 0u32); M];
            for i in grid.reachable().iter() {
                let m = self.plane[self.cur][i] as usize;
                if m < k && second[m] != NO_CLUSTER {
                    let d = dist2(fixed(grid.coords(i)), from[m]);
                    if d > far[m].1 {
                        far[m] = (i as u32, d);
                    }
                }
            }
            for m in 0..k {
                let s = second[m] as usize;
                if s != NO_CLUSTER as usize {
                    let seed = fixed(grid.coords(far[m].0 as usize));
                    if round == 0 {
                        centers[m] = seed;
                        from[m] = seed;
                    } else {
                        centers[s] = seed;
                    }
                }
            }
        }
    }

    /// Lloyd iterations inside each splitting cluster, between its two
    /// halves only (at most [`ClusterConfig::max_iterations`](super::ClusterConfig::max_iterations),
    /// until no cell changes half). Leaves the last iteration's member sums
    /// in `sum` and the halves' means in `centers`.
    fn two_means(
        &mut self,
        grid: GridRef<'_>,
        plan: &Plan<M>,
        centers: &mut [(i32, i32); M],
        sum: &mut [(u32, u32, u32); M],
    ) {
        let (k, second, parent) = (plan.k, &plan.second, &plan.parent);
        let labels = &mut self.plane[self.cur];
        for _ in 0..self.cfg.max_iterations.max(1) {
            let mut changed = false;
            *sum = [(0, 0, 0); M];
            for i in grid.reachable().iter() {
                let l = labels[i] as u16;
                let m = if (l as usize) < k {
                    l
                } else {
                    parent[l as usize]
                } as usize;
                let s = second[m];
                let p = fixed(grid.coords(i));
                let l2 = if s != NO_CLUSTER && dist2(p, centers[s as usize]) < dist2(p, centers[m])
                {
                    s
                } else {
                    m as u16
                };
                if l2 != l {
                    labels[i] = l2 as u8;
                    changed = true;
                }
                let (c, r) = grid.coords(i);
                let a = &mut sum[l2 as usize];
                a.0 += c as u32;
                a.1 += r as u32;
                a.2 += 1;
            }
            for (m, a) in sum.iter().enumerate().take(plan.total) {
                if a.2 > 0 {
                    centers[m] = mean(*a);
                }
            }
            if !changed {
                break;
            }
        }
    }

    /// Centroids: per cluster, the member cell nearest its mean (lowest
    /// index on ties), all clusters in one pass over `F`; every cluster
    /// unvisited.
    fn snap(&mut self, grid: GridRef<'_>, centers: &[(i32, i32)], k: usize) {
        self.count = k as u16;
        let mut snap = [(0usize, u32::MAX); M];
        for i in grid.reachable().iter() {
            let m = self.plane[self.cur][i] as usize;
            if m < k {
                let d = dist2(fixed(grid.coords(i)), centers[m]);
                if d < snap[m].1 {
                    snap[m] = (i, d);
                }
            }
        }
        for m in 0..k {
            self.centroid[m] = snap[m].0 as u16;
            self.visited[m] = false;
        }
    }
}

impl<const M: usize> Plan<M> {
    /// The splits of the `k` clusters with member sums `sum`, largest
    /// first, within `cap` clusters.
    fn new(sum: &[(u32, u32, u32); M], k: usize, cap: usize) -> Self {
        let mut order = [0u16; M];
        for (m, o) in order.iter_mut().enumerate().take(k) {
            *o = m as u16;
        }
        order[..k].sort_unstable_by_key(|&m| (core::cmp::Reverse(sum[m as usize].2), m));
        let mut plan = Plan {
            k,
            total: k,
            second: [NO_CLUSTER; M],
            parent: [NO_CLUSTER; M],
        };
        for &m in &order[..k] {
            if plan.total >= cap || sum[m as usize].2 < 2 {
                break;
            }
            plan.second[m as usize] = plan.total as u16;
            plan.parent[plan.total] = m;
            plan.total += 1;
        }
        plan
    }
}
