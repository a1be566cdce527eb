//! Random streams: one seed, split per (update, stage, chunk) so that results do not depend on
//! the number of threads.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Particles per random stream. Work is split into chunks of this many particles, each with its
/// own stream, whatever the thread count: the chunking, not the scheduling, fixes the numbers.
/// 256: with 1024, 5000 particles made five chunks that split 3 : 2 over two threads, and 1000
/// particles one chunk (a serial motion step); a stream costs a few ns to seed.
pub const CHUNK: usize = 256;

/// What a stream is used for; part of the stream's identity so that stages never share numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stage {
    /// Initialisation of the particle set (Gaussian or uniform).
    Init = 1,
    /// Motion sampling.
    Motion = 2,
    /// Resampling, KLD counting and recovery injection.
    Resample = 3,
}

/// One step of SplitMix64 (Steele, Lea, Flood 2014): advances `state` and returns a well-mixed
/// 64-bit value. Used only to derive seeds.
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The Xoshiro256++ stream for `(seed, epoch, stage, chunk)`. `epoch` counts initialisations and
/// updates, so every update draws fresh numbers.
pub fn stream(seed: u64, epoch: u64, stage: Stage, chunk: u64) -> Xoshiro256PlusPlus {
    // Mix the four words one after the other through SplitMix64, then expand to 256 bits.
    let mut s = seed;
    let mut acc = splitmix64(&mut s);
    for word in [epoch, stage as u64, chunk] {
        let mut t = acc ^ word;
        acc = splitmix64(&mut t);
    }
    let mut state = acc;
    let mut bytes = [0u8; 32];
    for c in bytes.chunks_exact_mut(8) {
        c.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    Xoshiro256PlusPlus::from_seed(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_and_repeat() {
        let a: u64 = stream(1, 2, Stage::Motion, 3).random();
        let b: u64 = stream(1, 2, Stage::Motion, 3).random();
        assert_eq!(a, b);
        let others = [
            stream(0, 2, Stage::Motion, 3).random::<u64>(),
            stream(1, 3, Stage::Motion, 3).random::<u64>(),
            stream(1, 2, Stage::Resample, 3).random::<u64>(),
            stream(1, 2, Stage::Motion, 4).random::<u64>(),
        ];
        assert!(others.iter().all(|&o| o != a));
    }
}
