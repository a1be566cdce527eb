//! The clustering's bookkeeping of bins (`estimate.rs`): a union-find over bin ids, and the
//! occupied yaw bins of every x-y bin of a box, which lets the general clustering look up only
//! the neighbouring bins that exist.

use super::kld::{unpack_bin, YAW_BINS};

/// The root of `i`'s set (halving the path on the way).
pub(super) fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let g = parent[parent[i as usize] as usize];
        parent[i as usize] = g;
        i = g;
    }
    i
}

/// Numbers the sets of the union-find `parent` in the order of their first members:
/// `number[root]` for each set's root (`u32::MAX` elsewhere); returns how many sets.
pub(super) fn number_sets(parent: &mut [u32], number: &mut Vec<u32>) -> u32 {
    number.clear();
    number.resize(parent.len(), u32::MAX);
    let mut count = 0u32;
    for i in 0..parent.len() {
        let root = find(parent, i as u32) as usize;
        if number[root] == u32::MAX {
            number[root] = count;
            count += 1;
        }
    }
    count
}

/// Joins the sets of `a` and `b` (the root of the later one goes under the other's).
pub(super) fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

/// The x-y bins a box may have for [`YawMasks`]: 16 MiB of masks (a map of 2 km × 2 km at the
/// 0.5 m bins). Zeroing them is a pass over the box per update; larger boxes go without.
pub const YAW_MASKS_MAX_XY_BINS: i64 = 1 << 21;

/// Per x-y bin of a box, the yaw bins that hold a particle (bit `t` for yaw bin `t`). The
/// general clustering joins each bin with its neighbours at the 13 positive offsets; in a global
/// set of 500 000 particles most of those neighbours are empty, and each look-up in the hash
/// table of some 300 000 bins was a cache miss (mit-csail: the clustering was the largest part
/// of a global-phase update). One mask read, in a table a tenth of the size, says whether a
/// neighbour exists. The same joins: the same clusters, numbered alike.
#[derive(Debug, Clone, Default)]
pub(super) struct YawMasks {
    lo: (i64, i64),
    nx: i64,
    ny: i64,
    masks: Vec<u64>,
    /// Whether the masks cover the current box.
    valid: bool,
}

impl YawMasks {
    /// The masks of the bins `keys` in the box `lo..=hi` of their x-y coordinates; none (every
    /// neighbour looked up) when the box has more than [`YAW_MASKS_MAX_XY_BINS`] x-y bins.
    pub(super) fn build(&mut self, lo: (i64, i64), hi: (i64, i64), keys: &[u64]) {
        let (nx, ny) = (hi.0.saturating_sub(lo.0) + 1, hi.1.saturating_sub(lo.1) + 1);
        self.valid = nx >= 1 && ny >= 1 && nx.saturating_mul(ny) <= YAW_MASKS_MAX_XY_BINS;
        if !self.valid {
            return;
        }
        (self.lo, self.nx, self.ny) = (lo, nx, ny);
        self.masks.clear();
        self.masks.resize((nx * ny) as usize, 0);
        for &k in keys {
            let (ix, iy, it) = unpack_bin(k);
            match self.column(ix, iy) {
                Some(c) => self.masks[c] |= 1 << it,
                // A bin outside the box given: no masks rather than wrong ones.
                None => {
                    self.valid = false;
                    return;
                }
            }
        }
    }

    fn column(&self, ix: i64, iy: i64) -> Option<usize> {
        let (cx, cy) = (ix.checked_sub(self.lo.0)?, iy.checked_sub(self.lo.1)?);
        let inside = (0..self.nx).contains(&cx) && (0..self.ny).contains(&cy);
        inside.then(|| (cx * self.ny + cy) as usize)
    }

    /// Whether bin `(ix, iy, it)` may hold a particle: false only when the masks say it holds
    /// none (true wherever there are no masks).
    #[inline]
    pub(super) fn may_hold(&self, ix: i64, iy: i64, it: i64) -> bool {
        if !self.valid {
            return true;
        }
        debug_assert!((0..YAW_BINS).contains(&it));
        self.column(ix, iy).is_some_and(|c| self.masks[c] >> it & 1 != 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::kld::pack_bin;

    #[test]
    fn masks_say_which_bins_exist_and_nothing_beyond_the_box() {
        let bins = [(3, -2, 0), (3, -2, 35), (5, 1, 7), (4, -1, 12)];
        let keys: Vec<u64> = bins.iter().map(|&(x, y, t)| pack_bin(x, y, t)).collect();
        let mut m = YawMasks::default();
        m.build((3, -2), (5, 1), &keys);
        for x in 2..=6 {
            for y in -3..=2 {
                for t in 0..YAW_BINS {
                    assert_eq!(m.may_hold(x, y, t), bins.contains(&(x, y, t)), "{x} {y} {t}");
                }
            }
        }
        // A box too large, or keys outside it: no masks, every bin may exist.
        m.build((0, 0), (1 << 20, 1 << 20), &keys);
        assert!(m.may_hold(100, 100, 3));
        m.build((4, -1), (5, 1), &keys);
        assert!(m.may_hold(9, 9, 0));
    }
}
