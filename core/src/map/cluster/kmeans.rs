//! The integer k-means arithmetic both refinements share (Sec. III-C b):
//! cell centres in 1/16-cell fixed point, squared distances, cluster means,
//! and the nearest-centre search that the Lloyd assignment of the level
//! build uses.
//!
//! Integers only, so that clusters are identical on every platform. The
//! nearest-centre search is exact (the full scan's answer, lowest index on
//! ties) but visits the centres outward in x from the cell and stops each
//! side once the x gap alone exceeds the best distance; every search also
//! returns the centres it compared, which the level build charges as work.

/// The centre of cell (`c`, `r`) in 1/16-cell fixed point.
pub(super) fn fixed((c, r): (i32, i32)) -> (i32, i32) {
    (c * 16 + 8, r * 16 + 8)
}

/// The cell index of a cell centre in fixed point (the inverse of
/// [`fixed`] of a `w`-wide grid's coordinates).
pub(super) fn cell_of((x, y): (i32, i32), w: usize) -> usize {
    ((y - 8) / 16) as usize * w + ((x - 8) / 16) as usize
}

/// Squared distance, saturating at `u32::MAX`.
pub(super) fn dist2(a: (i32, i32), b: (i32, i32)) -> u32 {
    let dx = (a.0 - b.0) as i64;
    let dy = (a.1 - b.1) as i64;
    (dx * dx + dy * dy).min(u32::MAX as i64) as u32
}

/// The mean of a cluster's (x sum, y sum, count) in 1/16-cell fixed point,
/// at the cell centre (`+ 8`): the centre update of both Lloyd loops.
pub(super) fn mean((sx, sy, n): (u32, u32, u32)) -> (i32, i32) {
    let n = n.max(1) as u64;
    (
        (sx as u64 * 16 / n) as i32 + 8,
        (sy as u64 * 16 / n) as i32 + 8,
    )
}

/// The squared distance from the centre at `place` in `order` (sorted by
/// x, then index) to its nearest other centre (`u32::MAX` alone), by the
/// outward walk of [`nearest_center`] from there; and the centres it
/// compared.
pub(super) fn separation(centers: &[(i32, i32)], order: &[u16], place: u16) -> (u32, u32) {
    let lo = place as usize;
    let k = order.len();
    let c = centers[order[lo] as usize];
    let mut best = (u32::MAX, u16::MAX);
    let mut offered = 0u32;
    for j in lo + 1..k {
        offered += 1;
        if !offer(c, centers, order[j], &mut best) {
            break;
        }
    }
    for j in (0..lo).rev() {
        offered += 1;
        if !offer(c, centers, order[j], &mut best) {
            break;
        }
    }
    (best.0, offered)
}

/// `order[..k]`: the indices of `centers` sorted by x, then index.
pub(super) fn sort_by_x(centers: &[(i32, i32)], order: &mut [u16]) {
    for (m, o) in order.iter_mut().enumerate() {
        *o = m as u16;
    }
    // Insertion sort: k ≤ M, and the centres move little between
    // iterations, so the order is nearly sorted already.
    for a in 1..order.len() {
        let mut b = a;
        while b > 0 && key(centers, order[b]) < key(centers, order[b - 1]) {
            order.swap(b, b - 1);
            b -= 1;
        }
    }
}

fn key(centers: &[(i32, i32)], m: u16) -> (i32, u16) {
    (centers[m as usize].0, m)
}

/// [`nearest_center`] started from a known centre: `best` is the centre at
/// `place` in `order` and its squared distance to `p`, and the walk goes
/// outward from that place. Exact from any start: on each side the x gap
/// first shrinks towards `p` (never above the bound, which comes from
/// centres further back on that side, or the start) and then grows, where
/// the stop is the usual one. A good start (the cell's cluster so far)
/// closes both sides after a few centres.
pub(super) fn nearest_from(
    p: (i32, i32),
    centers: &[(i32, i32)],
    order: &[u16],
    place: usize,
    mut best: (u32, u16),
) -> (u16, u32) {
    let k = order.len();
    let mut offered = 0u32;
    for &m in &order[(place + 1).min(k)..] {
        offered += 1;
        if !offer(p, centers, m, &mut best) {
            break;
        }
    }
    for &m in order[..place.min(k)].iter().rev() {
        offered += 1;
        if !offer(p, centers, m, &mut best) {
            break;
        }
    }
    (best.1, offered)
}

/// The index of the centre nearest `p` (squared distance, then lowest
/// index), as a scan of all centres would find it, but visiting centres
/// outward from `p`'s x in `order` (sorted by x) and stopping each side once
/// the x distance alone exceeds the best squared distance: a centre further
/// out in x cannot be nearer, nor tie. Also returns how many centres it
/// compared (the work it did).
pub(super) fn nearest_center(p: (i32, i32), centers: &[(i32, i32)], order: &[u16]) -> (u16, u32) {
    let k = order.len();
    // First position whose centre has x ≥ p.x.
    let (mut lo, mut hi) = (0usize, k);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if centers[order[mid] as usize].0 < p.0 {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let mut best = (u32::MAX, u16::MAX);
    let (mut left, mut right) = (lo, lo);
    let (mut left_open, mut right_open) = (left > 0, right < k);
    let mut offered = 0u32;
    while left_open || right_open {
        if right_open {
            offered += 1;
            right_open = offer(p, centers, order[right], &mut best);
            if right_open {
                right += 1;
                right_open = right < k;
            }
        }
        if left_open {
            offered += 1;
            left_open = offer(p, centers, order[left - 1], &mut best);
            if left_open {
                left -= 1;
                left_open = left > 0;
            }
        }
    }
    (best.1, offered)
}

/// Offer centre `m` to `best` (squared distance, index) in the outward
/// walk of [`nearest_center`]; `false` when its x gap alone exceeds the best
/// distance, which closes that side of the walk.
fn offer(p: (i32, i32), centers: &[(i32, i32)], m: u16, best: &mut (u32, u16)) -> bool {
    let c = centers[m as usize];
    let dx = (c.0 - p.0) as i64;
    if (dx * dx).min(u32::MAX as i64) as u32 > best.0 {
        return false;
    }
    let d = dist2(p, c);
    if (d, m) < *best {
        *best = (d, m);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The pruned nearest-centre search is the full scan (distance, then
        /// lowest index), ties and duplicates included.
        #[test]
        fn nearest_center_is_the_full_scan(
            centers in proptest::collection::vec((0i32..40, 0i32..40), 1..60),
            p in (0i32..40, 0i32..40),
        ) {
            // Coarse coordinates make ties and duplicate centres common.
            let n = centers.len();
            let mut fixed_centers = [(0i32, 0i32); 60];
            for (f, &(x, y)) in fixed_centers.iter_mut().zip(centers.iter()) {
                *f = (x * 16, y * 16);
            }
            let centers = &fixed_centers[..n];
            let p = (p.0 * 16 + 8, p.1 * 16);
            let mut order = [0u16; 60];
            let order = &mut order[..n];
            sort_by_x(centers, order);
            let mut want = (u32::MAX, 0u16);
            for (m, &c) in centers.iter().enumerate() {
                let d = dist2(p, c);
                if d < want.0 {
                    want = (d, m as u16);
                }
            }
            prop_assert_eq!(nearest_center(p, centers, order).0, want.1);
        }
    }

    /// [`cell_of`] inverts [`fixed`] for every cell of grids of any width.
    #[test]
    fn cell_of_inverts_fixed() {
        for w in 1..40usize {
            for cell in 0..40 * w {
                let (c, r) = ((cell % w) as i32, (cell / w) as i32);
                assert_eq!(cell_of(fixed((c, r)), w), cell);
            }
        }
    }
}
