//! The dense clustering (`estimate.rs`): the box of bins a set's particles occupy as a grid of
//! cells, a bit each, whose connected components are labelled run by run (the occupied yaw bins
//! of an x-y bin form runs; touching runs are joined by a union-find).

use super::bins::{find, number_sets, union};
use super::kld::{unpack_bin, YAW_BINS};

/// At least this many x-y bins in the set's box are clustered densely whatever the number of
/// particles (36 yaw bins each: 36 864 cells, a bit each; 16 m × 16 m at 0.5 m). Beyond, the
/// hash table of `Estimator::clusters`: 150-350 µs at 5000 particles where the dense box,
/// labelled run by run, takes 10-30 µs. The limit was 256 while the flood fill packed a cell's
/// coordinates in a byte each.
pub(super) const DENSE_MAX_XY_BINS: i64 = 1024;

/// A larger set's box is clustered densely up to this many x-y bins a particle: the dense box
/// costs a pass over its columns and 16.5 bytes a column (its 36 bits, its mask, where its runs
/// start), the hash table 13 look-ups per occupied bin, each a cache miss once the table
/// outgrows the caches. A global localization's 500 000 particles spread over a building's free
/// space fill most of the bins of their box: on mit-csail (62 m × 86 m) the hash table's
/// look-ups were a quarter of a one-thread run. Sparser boxes, measured against the hash table
/// (the commit that set this says by how much): cheaper at 1.5 and 2 x-y bins a particle, about
/// even at 4.
const DENSE_XY_BINS_PER_PARTICLE: i64 = 2;

/// The box of bins a set's particles occupy, as a dense grid of cells (every yaw
/// bin): occupied cells are bits, and the set is one cluster when they form one component.
/// Cheaper than the hash table of `Estimator::clusters`, which it agrees with.
pub(super) struct DenseBox {
    lo: (i64, i64),
    nx: i64,
    ny: i64,
}

impl DenseBox {
    /// The box from `lo` to `hi` (inclusive) of a set of `particles`, if it has at most
    /// [`DENSE_MAX_XY_BINS`] x-y bins, or [`DENSE_XY_BINS_PER_PARTICLE`] a particle.
    pub(super) fn new(lo: (i64, i64), hi: (i64, i64), particles: usize) -> Option<DenseBox> {
        let (nx, ny) = (hi.0.checked_sub(lo.0)? + 1, hi.1.checked_sub(lo.1)? + 1);
        let particles = i64::try_from(particles).unwrap_or(i64::MAX);
        let most = DENSE_MAX_XY_BINS.max(particles.saturating_mul(DENSE_XY_BINS_PER_PARTICLE));
        (nx >= 1 && ny >= 1 && nx.saturating_mul(ny) <= most).then_some(DenseBox { lo, nx, ny })
    }

    pub(super) fn cells(&self) -> usize {
        (self.nx * self.ny * YAW_BINS) as usize
    }

    pub(super) fn words(&self) -> usize {
        self.cells().div_ceil(64)
    }

    fn cell(&self, cx: i64, cy: i64, t: i64) -> usize {
        ((cx * self.ny + cy) * YAW_BINS + t) as usize
    }

    /// Marks the cell of the bin `key` (inside the box).
    #[inline]
    fn mark(&self, occ: &mut [u64], key: u64) {
        let c = self.cell_of_key(key);
        occ[c >> 6] |= 1 << (c & 63);
    }

    /// Marks the cells of the bins `keys` (inside the box) in `occ`; resampled particles come
    /// in runs of copies, one mark a run.
    pub(super) fn mark_keys(&self, occ: &mut [u64], keys: &[u64]) {
        let mut last = None;
        for &k in keys {
            if last != Some(k) {
                self.mark(occ, k);
                last = Some(k);
            }
        }
    }

    /// Labels the components of the occupied cells `occ` (cells that touch: the 26
    /// neighbours, yaw wrapping around, as `Estimator::clusters` joins bins), numbered as
    /// found scanning the cells in order, run by run in `runs` ([`label`](Self::label) reads
    /// an occupied cell's); returns how many there are.
    ///
    /// Run by run, not cell by cell: each x-y bin's 36 yaw bins are one mask, split into runs
    /// of occupied yaw bins (the run through bin 35 and bin 0 is one). Two runs of
    /// neighbouring x-y bins touch when one, widened by a yaw bin each way, meets the other;
    /// a union-find joins them. On `sievemcl bench`'s walk the cloud splits into 7-17
    /// components of ~700 cells in ~240 runs: 11-27 µs an update on one thread, where the flood
    /// fill of the cells took 39-76 µs (warehouse, willow).
    pub(super) fn components(&self, occ: &[u64], runs: &mut Runs) -> u32 {
        let columns = (self.nx * self.ny) as usize;
        runs.split(occ, columns);
        let ny = self.ny as usize;
        // Join each run with the touching runs of the x-y bins after its own: (x, y + 1),
        // (x + 1, y − 1), (x + 1, y), (x + 1, y + 1). Every touching pair meets once.
        for col in 0..columns {
            let (cx, cy) = (col / ny, col % ny);
            for r in runs.of(col) {
                let wide = widen(runs.mask[r]);
                // The runs of column `other` that the widened run meets, one look-up each.
                let mut join = |other: usize| {
                    let mut meet = wide & runs.column[other];
                    while meet != 0 {
                        let t = meet.trailing_zeros();
                        let q = runs.first[other] as usize + run_of(runs.column[other], t);
                        union(&mut runs.parent, r as u32, q as u32);
                        meet &= !runs.mask[q];
                    }
                };
                if cy + 1 < ny {
                    join(col + 1);
                }
                if cx + 1 < self.nx as usize {
                    let next = col + ny;
                    if cy > 0 {
                        join(next - 1);
                    }
                    join(next);
                    if cy + 1 < ny {
                        join(next + 1);
                    }
                }
            }
        }
        // Runs are in scan order of their first cells, so a component's number is the rank of
        // its first run.
        let count = number_sets(&mut runs.parent, &mut runs.number);
        runs.label.clear();
        for r in 0..runs.mask.len() {
            let label = runs.number[find(&mut runs.parent, r as u32) as usize];
            runs.label.push(label);
        }
        count
    }

    /// The component of the occupied cell of the bin `key`, as the last
    /// [`components`](Self::components) labelled it in `runs`.
    #[inline]
    pub(super) fn label(&self, runs: &Runs, key: u64) -> u32 {
        let c = self.cell_of_key(key);
        let (col, t) = (c / YAW_BINS as usize, (c % YAW_BINS as usize) as u32);
        runs.label[runs.first[col] as usize + run_of(runs.column[col], t)]
    }

    /// The cell of the bin `key` (inside the box).
    #[inline]
    fn cell_of_key(&self, key: u64) -> usize {
        let (ix, iy, it) = unpack_bin(key);
        self.cell(ix - self.lo.0, iy - self.lo.1, it)
    }
}

/// A mask of all [`YAW_BINS`] yaw bins.
const YAW_MASK: u64 = (1 << YAW_BINS) - 1;

/// The run of the column mask `m` that holds its occupied yaw bin `t`, counted as
/// [`Runs::split`] numbers them: from the lowest bin, the run through bins 35 and 0 being the
/// first. Read off the mask (the runs that start at or below `t`), not stored per cell.
#[inline]
fn run_of(m: u64, t: u32) -> usize {
    // A run starts where a bin is occupied and the one below is not (bin 0: always).
    let starts = m & !(m << 1);
    let k = (starts & ((2u64 << t) - 1)).count_ones() - 1;
    let wraps = m & 1 == 1 && m >> (YAW_BINS - 1) & 1 == 1;
    let last = starts.count_ones() - 1;
    (if wraps && k == last { 0 } else { k }) as usize
}

/// The yaw bins of `m` and their neighbours, wrapping around.
#[inline]
fn widen(m: u64) -> u64 {
    let up = (m << 1 | m >> (YAW_BINS - 1)) & YAW_MASK;
    let down = (m >> 1 | m << (YAW_BINS - 1)) & YAW_MASK;
    m | up | down
}

/// Scratch of [`DenseBox::components`]: the runs of occupied yaw bins of a box's x-y bins.
#[derive(Debug, Clone, Default)]
pub(super) struct Runs {
    /// Per run, its yaw bins.
    mask: Vec<u64>,
    /// Column `c`'s runs are `first[c]..first[c + 1]`, in the order of their lowest yaw bin.
    first: Vec<u32>,
    /// Each column's occupied yaw bins.
    column: Vec<u64>,
    parent: Vec<u32>,
    number: Vec<u32>,
    /// Per run, its component.
    label: Vec<u32>,
}

impl Runs {
    /// The runs of the `columns` columns of `occ` (36 bits a column, in order).
    fn split(&mut self, occ: &[u64], columns: usize) {
        self.mask.clear();
        self.first.clear();
        self.column.clear();
        let bins = YAW_BINS as usize;
        for col in 0..columns {
            self.first.push(self.mask.len() as u32);
            let (w, o) = ((col * bins) >> 6, (col * bins) & 63);
            let high = if o + bins > 64 { occ[w + 1] << (64 - o) } else { 0 };
            let m = (occ[w] >> o | high) & YAW_MASK;
            self.column.push(m);
            let start = self.mask.len();
            let mut rest = m;
            while rest != 0 {
                // The lowest run: adding its lowest bit carries through it.
                let low = rest & rest.wrapping_neg();
                let run = rest & !(rest + low);
                rest &= !run;
                self.mask.push(run);
            }
            // Yaw bins 35 and 0 touch: the last run joins the first (which has the lowest bin).
            let end = self.mask.len();
            if end - start > 1 && m & 1 == 1 && m >> (bins - 1) & 1 == 1 {
                let last = self.mask[end - 1];
                self.mask[start] |= last;
                self.mask.pop();
            }
        }
        self.first.push(self.mask.len() as u32);
        self.parent.clear();
        self.parent.extend(0..self.mask.len() as u32);
    }

    /// The runs of column `col`.
    fn of(&self, col: usize) -> std::ops::Range<usize> {
        self.first[col] as usize..self.first[col + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::kld::pack_bin;

    /// Each cell's component as [`DenseBox::label`] reads it after [`DenseBox::components`]
    /// (`u32::MAX` where empty).
    fn cell_labels(b: &DenseBox, occ: &[u64], runs: &Runs) -> Vec<u32> {
        let bits = YAW_BINS as usize;
        (0..b.cells())
            .map(|c| {
                let (col, t) = (c / bits, c % bits);
                let (cx, cy) = (col as i64 / b.ny, col as i64 % b.ny);
                let key = pack_bin(b.lo.0 + cx, b.lo.1 + cy, t as i64);
                if occ[c >> 6] >> (c & 63) & 1 == 1 {
                    b.label(runs, key)
                } else {
                    u32::MAX
                }
            })
            .collect()
    }

    /// The cell-by-cell flood fill that [`DenseBox::components`] replaced: its reference.
    fn flood_fill(b: &DenseBox, occ: &[u64], labels: &mut Vec<u32>) -> u32 {
        let mut stack = Vec::new();
        let stack = &mut stack;
        let bit = |c: usize| occ[c >> 6] >> (c & 63) & 1 == 1;
        labels.clear();
        labels.resize(b.cells(), u32::MAX);
        // The stack holds cells with their coordinates (x, y < 256: the box has at most 256
        // x-y bins), so that a cell's neighbours cost no division.
        let pack = |cx: i64, cy: i64, t: i64| ((cx << 16) | (cy << 8) | t) as u32;
        let (yaw_bins, row) = (YAW_BINS, b.ny * YAW_BINS);
        let mut count = 0u32;
        for (wi, &word) in occ.iter().enumerate() {
            let mut word = word;
            while word != 0 {
                let start = wi * 64 + word.trailing_zeros() as usize;
                word &= word - 1;
                if labels[start] != u32::MAX {
                    continue;
                }
                labels[start] = count;
                stack.clear();
                let s = start as i64;
                stack.push(pack(s / row, s / yaw_bins % b.ny, s % yaw_bins));
                while let Some(p) = stack.pop() {
                    let (cx, cy, t) = ((p >> 16) as i64, (p >> 8 & 0xFF) as i64, (p & 0xFF) as i64);
                    // The yaw neighbours, wrapping around.
                    let ts = [
                        if t == 0 { yaw_bins - 1 } else { t - 1 },
                        t,
                        if t + 1 == yaw_bins { 0 } else { t + 1 },
                    ];
                    for nx in (cx - 1).max(0)..=(cx + 1).min(b.nx - 1) {
                        for ny in (cy - 1).max(0)..=(cy + 1).min(b.ny - 1) {
                            let base = nx * row + ny * yaw_bins;
                            for &nt in &ts {
                                let o = (base + nt) as usize;
                                if bit(o) && labels[o] == u32::MAX {
                                    labels[o] = count;
                                    stack.push(pack(nx, ny, nt));
                                }
                            }
                        }
                    }
                }
                count += 1;
            }
        }
        count
    }

    #[test]
    fn the_run_components_are_the_flood_fills() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let (mut runs, mut want) = (Runs::default(), Vec::new());
        let mut cases = 0;
        for (nx, ny) in [(1, 1), (1, 7), (7, 1), (2, 3), (5, 5), (16, 16), (3, 85), (256, 1)] {
            let b = DenseBox::new((-3, 2), (-3 + nx - 1, 2 + ny - 1), 0).unwrap();
            for density in [0.0, 0.02, 0.1, 0.3, 0.5, 0.8, 0.97, 1.0] {
                for _ in 0..6 {
                    let mut occ = vec![0u64; b.words()];
                    for c in 0..b.cells() {
                        if rng.random::<f64>() < density {
                            occ[c >> 6] |= 1 << (c & 63);
                        }
                    }
                    // Some whole columns, and runs through yaw bins 35 and 0.
                    for _ in 0..rng.random_range(0..3) {
                        let col = rng.random_range(0..(nx * ny) as usize) * 36;
                        let (a, z) = (rng.random_range(0..36), rng.random_range(0..36));
                        for t in 0..36 {
                            if t <= a || t >= z {
                                occ[(col + t) >> 6] |= 1 << ((col + t) & 63);
                            }
                        }
                    }
                    let n = b.components(&occ, &mut runs);
                    assert_eq!(n, flood_fill(&b, &occ, &mut want), "{nx}×{ny}, {density}");
                    assert_eq!(cell_labels(&b, &occ, &runs), want, "{nx}×{ny}, {density}");
                    cases += 1;
                }
            }
        }
        assert_eq!(cases, 8 * 8 * 6);
    }

    #[test]
    fn dense_components_by_hand() {
        let b = DenseBox::new((-1, 4), (1, 5), 0).unwrap();
        assert_eq!((b.nx, b.ny, b.cells()), (3, 2, 216));
        let key = |ix, iy, it| pack_bin(ix, iy, it);
        let mut runs = Runs::default();
        let mut count = |keys: &[u64]| {
            let mut occ = vec![0u64; b.words()];
            keys.iter().for_each(|&k| b.mark(&mut occ, k));
            let n = b.components(&occ, &mut runs);
            // Every occupied cell has a component's label.
            assert!(cell_labels(&b, &occ, &runs).iter().all(|&l| l == u32::MAX || l < n));
            n
        };
        let mut one = |keys: &[u64]| count(keys) == 1;
        // Yaw bins 0 and 35 touch; diagonal neighbours touch; a gap of one bin splits.
        assert!(one(&[key(-1, 4, 0), key(-1, 4, 35)]));
        assert!(one(&[key(-1, 4, 3), key(0, 5, 4), key(1, 4, 5)]));
        assert!(!one(&[key(-1, 4, 3), key(1, 4, 3)]));
        assert!(!one(&[key(-1, 4, 3), key(-1, 4, 5)]));
        assert!(one(&[key(0, 5, 17)]));
        // Three components: a yaw-wrapped pair, a diagonal pair, a lone cell.
        let three = [key(-1, 4, 0), key(-1, 4, 35), key(1, 5, 9), key(0, 4, 10), key(1, 4, 20)];
        assert_eq!(count(&three), 3);
        // The box's limit: 1024 x-y bins, or two a particle.
        assert!(DenseBox::new((0, 0), (31, 31), 0).is_some());
        assert!(DenseBox::new((0, 0), (32, 31), 527).is_none());
        assert!(DenseBox::new((0, 0), (63, 63), 2048).is_some());
        assert!(DenseBox::new((0, 0), (64, 63), 2048).is_none());
        assert!(DenseBox::new((i64::MIN, 0), (i64::MAX, 0), usize::MAX).is_none());
    }
}
