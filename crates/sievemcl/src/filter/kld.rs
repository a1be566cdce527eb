//! KLD-sampling (Fox 2003) and the pose histogram it counts bins in.

use crate::error::{Error, Result};

/// Side of a histogram bin along x and y [m] (amcl's kd-tree leaf size).
pub const BIN_XY: f64 = 0.5;
/// Side of a histogram bin along yaw [rad]: 10°, 36 bins a turn (amcl's).
pub const BIN_YAW: f64 = std::f64::consts::PI / 18.0;
/// Number of yaw bins per turn.
pub const YAW_BINS: i64 = 36;

/// Fox's KLD-sampling bound (Fox 2003, eq. 9; Probabilistic Robotics table 8.4): the number of
/// particles needed so that, with probability `1 − δ`, the Kullback-Leibler divergence between the
/// particle approximation and the true posterior stays below `err`, when the particles occupy
/// `bins` histogram bins:
///
/// `n = ⌈ (k − 1) / (2ε) · (1 − 2/(9(k − 1)) + sqrt(2/(9(k − 1))) · z)³ ⌉`, `k = bins`,
/// `z` the upper `1 − δ` quantile of the standard normal (3.0 ≈ δ = 0.00135; 2.326 ≈ δ = 0.01).
///
/// - `bins` ≥ 1; with a single bin the divergence is 0 and the bound is 1.
/// - `err` = ε in (0, 1) (nav2 `pf_err`, ROS 1 `kld_err`);
/// - `z` finite and > 0 (nav2 `pf_z`, ROS 1 `kld_z`). amcl's files carry 0.99 there, which amcl
///   also uses as `z` (not as a probability): we accept and use it the same way.
///
/// Saturates at `usize::MAX` for absurd inputs rather than overflowing.
pub fn kld_sample_bound(bins: usize, err: f64, z: f64) -> Result<usize> {
    if bins == 0 {
        return Err(Error::arg("bins", "must be >= 1, got 0"));
    }
    if !(err.is_finite() && err > 0.0 && err < 1.0) {
        return Err(Error::arg("err", format!("must be in (0, 1), got {err}")));
    }
    if !(z.is_finite() && z > 0.0) {
        return Err(Error::arg("z", format!("must be finite and > 0, got {z}")));
    }
    Ok(kld_bound_unchecked(bins, err, z))
}

/// [`kld_sample_bound`] without the checks, for validated parameters.
#[inline]
pub(crate) fn kld_bound_unchecked(bins: usize, err: f64, z: f64) -> usize {
    if bins <= 1 {
        return 1;
    }
    let k1 = (bins - 1) as f64;
    let b = 2.0 / (9.0 * k1);
    let x = 1.0 - b + b.sqrt() * z;
    let n = (k1 / (2.0 * err) * x * x * x).ceil();
    if n >= usize::MAX as f64 {
        usize::MAX
    } else {
        n.max(1.0) as usize
    }
}

/// Integer histogram coordinates of a pose: `(⌊x/0.5⌋, ⌊y/0.5⌋, ⌊yaw/10°⌋ mod 36)`.
#[inline]
pub(crate) fn bin_coords(x: f64, y: f64, yaw: f64) -> (i64, i64, i64) {
    // `floor_i64`: `f64::floor` is a libm call on baseline x86-64 (2 % of an update).
    use crate::math::floor_i64;
    (floor_i64(x / BIN_XY), floor_i64(y / BIN_XY), floor_i64(yaw / BIN_YAW).rem_euclid(YAW_BINS))
}

/// Packs bin coordinates into one key: 28 bits per position coordinate (±67 000 km at 0.5 m),
/// 8 bits of yaw. Coordinates wrap beyond that range, which merges bins 67 000 km apart.
#[inline]
pub(crate) fn pack_bin(ix: i64, iy: i64, iyaw: i64) -> u64 {
    const M: u64 = (1 << 28) - 1;
    ((ix as u64 & M) << 36) | ((iy as u64 & M) << 8) | (iyaw as u64 & 0xFF)
}

/// The bin coordinates of a key: the inverse of [`pack_bin`] (the 28-bit position fields sign
/// extended).
#[inline]
pub(crate) fn unpack_bin(key: u64) -> (i64, i64, i64) {
    let ix = ((key >> 36) as i64) << 36 >> 36;
    let iy = (((key >> 8) & ((1 << 28) - 1)) as i64) << 36 >> 36;
    (ix, iy, (key & 0xFF) as i64)
}

/// The bin key of a pose.
#[inline]
pub(crate) fn bin_key(x: f64, y: f64, yaw: f64) -> u64 {
    let (ix, iy, it) = bin_coords(x, y, yaw);
    pack_bin(ix, iy, it)
}

/// An open-addressing hash map from bin keys to dense ids `0, 1, 2, …` in insertion order.
/// Cleared in O(1) with a generation stamp, so the filter reuses one table (and its memory)
/// for every update.
#[derive(Debug, Clone, Default)]
pub(crate) struct BinTable {
    /// A slot's key, id and stamp side by side: a probe reads one cache line, not one in each
    /// of three arrays. A global set of 500 000 particles has some 300 000 bins, and the
    /// clustering's 13 neighbour look-ups a bin, each a miss in a table of megabytes, were the
    /// largest part of mit-csail's global-phase updates.
    slots: Vec<Slot>,
    generation: u32,
    shift: u32,
    /// Keys in insertion order (`keys_in_order[id]`).
    pub(crate) order: Vec<u64>,
}

#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(16))]
struct Slot {
    key: u64,
    id: u32,
    /// The table's generation when the slot was filled; any other value: empty.
    stamp: u32,
}

impl BinTable {
    /// Empties the table and makes room for at least `n` distinct keys at load ≤ 1/2.
    pub(crate) fn reset(&mut self, n: usize) {
        let want = (2 * n.max(8)).next_power_of_two();
        if self.slots.len() < want {
            self.slots = vec![Slot::default(); want];
            self.generation = 0;
            self.shift = 64 - want.trailing_zeros();
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.slots.iter_mut().for_each(|s| s.stamp = 0);
            self.generation = 1;
        }
        self.order.clear();
    }

    #[inline]
    fn slot(&self, key: u64) -> usize {
        (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    /// Inserts `key` and returns `(id, newly_inserted)`. The table must have been reset with a
    /// capacity of at least the number of distinct keys inserted.
    #[inline]
    pub(crate) fn insert(&mut self, key: u64) -> (u32, bool) {
        let mask = self.slots.len() - 1;
        let mut i = self.slot(key);
        loop {
            let s = &mut self.slots[i];
            if s.stamp != self.generation {
                let id = self.order.len() as u32;
                *s = Slot { key, id, stamp: self.generation };
                self.order.push(key);
                return (id, true);
            }
            if s.key == key {
                return (s.id, false);
            }
            i = (i + 1) & mask;
        }
    }

    /// The id of `key`, if present.
    #[inline]
    pub(crate) fn get(&self, key: u64) -> Option<u32> {
        let mask = self.slots.len().wrapping_sub(1);
        if self.slots.is_empty() {
            return None;
        }
        let mut i = self.slot(key);
        loop {
            let s = &self.slots[i];
            if s.stamp != self.generation {
                return None;
            }
            if s.key == key {
                return Some(s.id);
            }
            i = (i + 1) & mask;
        }
    }

    /// Number of distinct keys.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.order.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_by_hand() {
        // k = 2, ε = 0.05, z = 3: b = 2/9, x = 1 − 2/9 + √(2/9)·3 = 2.1920…,
        // n = 1/(0.1) · x³ = 105.33… → 106.
        let x: f64 = 1.0 - 2.0 / 9.0 + (2.0f64 / 9.0).sqrt() * 3.0;
        assert_eq!(kld_sample_bound(2, 0.05, 3.0).unwrap(), (10.0 * x.powi(3)).ceil() as usize);
        assert_eq!(kld_sample_bound(2, 0.05, 3.0).unwrap(), 106);
        assert_eq!(kld_sample_bound(1, 0.05, 3.0).unwrap(), 1);
        assert!(kld_sample_bound(0, 0.05, 3.0).is_err());
        assert!(kld_sample_bound(5, 0.0, 3.0).is_err());
        assert!(kld_sample_bound(5, 0.05, -1.0).is_err());
    }

    #[test]
    fn bins_wrap_in_yaw() {
        let (_, _, a) = bin_coords(0.0, 0.0, std::f64::consts::PI);
        let (_, _, b) = bin_coords(0.0, 0.0, -std::f64::consts::PI);
        assert_eq!(a, b);
        assert_eq!(bin_coords(-0.01, 0.49, 0.0), (-1, 0, 0));
    }

    #[test]
    fn table_inserts_and_resets() {
        let mut t = BinTable::default();
        t.reset(4);
        assert_eq!(t.insert(7), (0, true));
        assert_eq!(t.insert(9), (1, true));
        assert_eq!(t.insert(7), (0, false));
        assert_eq!(t.get(9), Some(1));
        assert_eq!(t.len(), 2);
        t.reset(4);
        assert_eq!(t.get(7), None);
        // Many colliding-ish keys.
        t.reset(1000);
        for k in 0..1000u64 {
            assert!(t.insert(k << 36).1);
        }
        for k in 0..1000u64 {
            assert_eq!(t.get(k << 36), Some(k as u32));
        }
    }
}
