//! The random numbers of the reference: PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast
//! Space-Efficient Statistically Good Algorithms for Random Number Generation", the
//! `pcg32_random_r` XSH-RR 64/32 generator of the minimal C library), seeded per batch through
//! SplitMix64 so that runs are reproducible for a seed whatever the thread count.

/// The LCG multiplier of PCG32 (Knuth's MMIX constant, as in the PCG reference code).
const PCG_MULTIPLIER: u64 = 6_364_136_223_846_793_005;

/// PCG32: 64-bit LCG state, 32-bit permuted output, one of 2^63 streams.
#[derive(Debug, Clone)]
pub struct Pcg32 {
    state: u64,
    increment: u64,
}

impl Pcg32 {
    /// `pcg32_srandom_r(seed, stream)` of the PCG reference code.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = Self { state: 0, increment: (stream << 1) | 1 };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(seed);
        rng.next_u32();
        rng
    }

    /// The generator for batch `batch` of a run seeded with `seed`: state and stream both
    /// derived by SplitMix64, so neighbouring batches share neither.
    pub fn for_batch(seed: u64, batch: u64) -> Self {
        let key = splitmix64(seed ^ splitmix64(batch));
        Self::new(key, splitmix64(key))
    }

    /// The next 32 uniform bits (`pcg32_random_r`).
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULTIPLIER).wrapping_add(self.increment);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// A uniform number in `[0, 1)` with 53 random bits (two outputs).
    pub fn next_f64(&mut self) -> f64 {
        let bits = ((u64::from(self.next_u32()) << 32) | u64::from(self.next_u32())) >> 11;
        bits as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// SplitMix64's output function (Steele, Lea and Flood 2014, "Fast Splittable Pseudorandom Number
/// Generators"): a bijective 64-bit mixer, used to derive seeds.
fn splitmix64(x: u64) -> u64 {
    cumulus_core::rng::SplitMix64(x).next_u64()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs of `pcg32-demo` from the PCG reference code (`pcg32_srandom_r(&rng, 42u,
    /// 54u)`).
    #[test]
    fn pcg32_matches_reference_sequence() {
        let mut rng = Pcg32::new(42, 54);
        let out: Vec<u32> = (0..6).map(|_| rng.next_u32()).collect();
        assert_eq!(out, [0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e]);
    }

    #[test]
    fn pcg32_uniforms_are_in_range_with_mean_one_half() {
        let mut rng = Pcg32::for_batch(7, 3);
        let n = 100_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let u = rng.next_f64();
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        // Standard error of the mean: 1/sqrt(12 n) = 9e-4.
        assert!((sum / f64::from(n) - 0.5).abs() < 5e-3);
    }
}
