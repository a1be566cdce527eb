//! Fixed pseudo-random sequences for tests and benches: the unit tests take them through
//! `crate::testing`, the integration tests and benches include this file from
//! `tests/raycast_support` (they cannot see the crate's test-only modules).

/// Uniform numbers in [0, 1) from a 64-bit LCG (Knuth's MMIX constants): fixed, cheap and the
/// same on every platform, for the tests' random inputs.
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Uniform numbers in [0, 1) from Marsaglia's xorshift64 (13, 7, 17), `seed` ≠ 0: the
/// sequence the kernel and combination tests were written against, and the benches' fixed
/// input patterns (their figures are comparable across runs).
pub fn xorshift(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
