//! A uniform bin grid over the static primitives, walked along each ray (Amanatides & Woo 1987),
//! so that a ray tests only the primitives in the bins it crosses. The answer is exactly that of a
//! brute-force test over every primitive (the bins only prune; `index_matches_brute_force`
//! below and `tests/sim_geometry.rs` check it).

use super::shapes::{ray_circle, ray_segment, Circle, Segment};

/// Most bins along one axis.
const MAX_BINS_PER_AXIS: usize = 1024;

/// A primitive of the static geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Primitive {
    Segment(Segment),
    Circle(Circle),
}

impl Primitive {
    fn bbox(&self) -> (f64, f64, f64, f64) {
        match self {
            Primitive::Segment(s) => {
                (s.ax.min(s.bx), s.ay.min(s.by), s.ax.max(s.bx), s.ay.max(s.by))
            }
            Primitive::Circle(c) => (c.cx - c.r, c.cy - c.r, c.cx + c.r, c.cy + c.r),
        }
    }

    #[inline]
    pub(crate) fn ray(&self, ox: f64, oy: f64, dx: f64, dy: f64) -> Option<f64> {
        match self {
            Primitive::Segment(s) => ray_segment(ox, oy, dx, dy, s),
            Primitive::Circle(c) => ray_circle(ox, oy, dx, dy, c),
        }
    }
}

/// The static primitives binned on a uniform grid (CSR layout: `starts[bin]..starts[bin + 1]`
/// indexes `items`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BinIndex {
    prims: Vec<Primitive>,
    x0: f64,
    y0: f64,
    bin: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl BinIndex {
    /// Bins `prims` with about 2 primitives per bin on average.
    pub(crate) fn new(prims: Vec<Primitive>) -> BinIndex {
        if prims.is_empty() {
            return BinIndex {
                prims,
                x0: 0.0,
                y0: 0.0,
                bin: 1.0,
                nx: 0,
                ny: 0,
                starts: vec![0],
                items: Vec::new(),
            };
        }
        let (mut xmin, mut ymin, mut xmax, mut ymax) =
            (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &prims {
            let b = p.bbox();
            xmin = xmin.min(b.0);
            ymin = ymin.min(b.1);
            xmax = xmax.max(b.2);
            ymax = ymax.max(b.3);
        }
        let (w, h) = ((xmax - xmin).max(1e-6), (ymax - ymin).max(1e-6));
        let target_bins = (prims.len() as f64 / 2.0).max(1.0);
        let mut bin = (w * h / target_bins).sqrt();
        bin = bin.max(w.max(h) / MAX_BINS_PER_AXIS as f64).max(1e-3);
        // A small pad keeps primitives on the far boundary inside the last bin.
        let (x0, y0) = (xmin - 1e-6, ymin - 1e-6);
        let nx = (((w + 2e-6) / bin).ceil() as usize).clamp(1, MAX_BINS_PER_AXIS);
        let ny = (((h + 2e-6) / bin).ceil() as usize).clamp(1, MAX_BINS_PER_AXIS);
        let bin = ((w + 2e-6) / nx as f64).max((h + 2e-6) / ny as f64);

        let cell_range = |lo: f64, hi: f64, origin: f64, n: usize| {
            let a = (((lo - origin) / bin).floor().max(0.0) as usize).min(n - 1);
            let b = (((hi - origin) / bin).floor().max(0.0) as usize).min(n - 1);
            (a, b)
        };
        let mut counts = vec![0u32; nx * ny];
        let mut spans = Vec::with_capacity(prims.len());
        for p in &prims {
            let b = p.bbox();
            let (c0, c1) = cell_range(b.0, b.2, x0, nx);
            let (r0, r1) = cell_range(b.1, b.3, y0, ny);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    counts[r * nx + c] += 1;
                }
            }
            spans.push((c0, c1, r0, r1));
        }
        let mut starts = vec![0u32; nx * ny + 1];
        for i in 0..nx * ny {
            starts[i + 1] = starts[i] + counts[i];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; starts[nx * ny] as usize];
        for (id, &(c0, c1, r0, r1)) in spans.iter().enumerate() {
            for r in r0..=r1 {
                for c in c0..=c1 {
                    let k = r * nx + c;
                    items[fill[k] as usize] = id as u32;
                    fill[k] += 1;
                }
            }
        }
        BinIndex { prims, x0, y0, bin, nx, ny, starts, items }
    }

    /// All primitives (for brute-force cross-checks).
    pub(crate) fn primitives(&self) -> &[Primitive] {
        &self.prims
    }

    /// Distance [m] to the first primitive along the ray from `(ox, oy)` with unit direction
    /// `(dx, dy)`, if one is hit within `max_t`.
    pub(crate) fn ray(&self, ox: f64, oy: f64, dx: f64, dy: f64, max_t: f64) -> Option<f64> {
        if self.nx == 0 {
            return None;
        }
        let w = self.nx as f64 * self.bin;
        let h = self.ny as f64 * self.bin;
        // Clip the ray to the grid's box (slab method).
        let (mut t0, mut t1) = (0.0f64, max_t);
        for (o, d, lo, hi) in [(ox, dx, self.x0, self.x0 + w), (oy, dy, self.y0, self.y0 + h)] {
            if d == 0.0 {
                if o < lo || o > hi {
                    return None;
                }
            } else {
                let (a, b) = ((lo - o) / d, (hi - o) / d);
                let (a, b) = if a < b { (a, b) } else { (b, a) };
                t0 = t0.max(a);
                t1 = t1.min(b);
            }
        }
        if t0 > t1 {
            return None;
        }
        let px = ox + t0 * dx;
        let py = oy + t0 * dy;
        let mut col =
            (((px - self.x0) / self.bin).floor().max(0.0) as usize).min(self.nx - 1) as i64;
        let mut row =
            (((py - self.y0) / self.bin).floor().max(0.0) as usize).min(self.ny - 1) as i64;
        let (step_c, step_r) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
        let next_boundary = |idx: i64, step: i64, origin: f64| {
            origin + (idx + if step > 0 { 1 } else { 0 }) as f64 * self.bin
        };
        let mut t_max_x =
            if dx != 0.0 { (next_boundary(col, step_c, self.x0) - ox) / dx } else { f64::INFINITY };
        let mut t_max_y =
            if dy != 0.0 { (next_boundary(row, step_r, self.y0) - oy) / dy } else { f64::INFINITY };
        let t_dx = if dx != 0.0 { self.bin / dx.abs() } else { f64::INFINITY };
        let t_dy = if dy != 0.0 { self.bin / dy.abs() } else { f64::INFINITY };
        let mut best = f64::INFINITY;
        loop {
            let k = row as usize * self.nx + col as usize;
            for &id in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                if let Some(t) = self.prims[id as usize].ray(ox, oy, dx, dy) {
                    if t < best {
                        best = t;
                    }
                }
            }
            let t_exit = t_max_x.min(t_max_y);
            // A hit inside the bins walked so far cannot be beaten by a later bin.
            if best <= t_exit || t_exit > t1 {
                break;
            }
            if t_max_x < t_max_y {
                col += step_c;
                t_max_x += t_dx;
            } else {
                row += step_r;
                t_max_y += t_dy;
            }
            if col < 0 || row < 0 || col >= self.nx as i64 || row >= self.ny as i64 {
                break;
            }
        }
        (best <= max_t).then_some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [0, 1) for the cross-check (a tiny LCG).
    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn index_matches_brute_force() {
        let mut st = 7u64;
        let mut prims = Vec::new();
        for _ in 0..300 {
            let (x, y) = (lcg(&mut st) * 20.0 - 10.0, lcg(&mut st) * 20.0 - 10.0);
            if lcg(&mut st) < 0.7 {
                let (u, v) = (lcg(&mut st) * 2.0 - 1.0, lcg(&mut st) * 2.0 - 1.0);
                prims.push(Primitive::Segment(Segment { ax: x, ay: y, bx: x + u, by: y + v }));
            } else {
                prims.push(Primitive::Circle(Circle {
                    cx: x,
                    cy: y,
                    r: 0.05 + lcg(&mut st) * 0.3,
                }));
            }
        }
        let idx = BinIndex::new(prims.clone());
        assert!(idx.nx > 1 && idx.ny > 1);
        for _ in 0..5000 {
            let (ox, oy) = (lcg(&mut st) * 30.0 - 15.0, lcg(&mut st) * 30.0 - 15.0);
            let th = lcg(&mut st) * std::f64::consts::TAU;
            let (dy, dx) = th.sin_cos();
            let brute = prims
                .iter()
                .filter_map(|p| p.ray(ox, oy, dx, dy))
                .filter(|&t| t <= 8.0)
                .fold(None, |b: Option<f64>, t| Some(b.map_or(t, |b| b.min(t))));
            assert_eq!(idx.ray(ox, oy, dx, dy, 8.0), brute, "ray ({ox}, {oy}, {th})");
        }
        // Axis-aligned rays exercise the zero-direction branches.
        for &(dx, dy) in &[(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            for i in 0..200 {
                let (ox, oy) = (-12.0 + i as f64 * 0.12, -12.0 + i as f64 * 0.12);
                let brute = prims
                    .iter()
                    .filter_map(|p| p.ray(ox, oy, dx, dy))
                    .filter(|&t| t <= 30.0)
                    .fold(None, |b: Option<f64>, t| Some(b.map_or(t, |b| b.min(t))));
                assert_eq!(idx.ray(ox, oy, dx, dy, 30.0), brute);
            }
        }
    }
}
