//! SplitMix64 (Steele, Lea & Flood 2014): a tiny, fully specified generator,
//! so no committed vector depends on a crate's RNG version, and host and
//! Cortex-M draw the same numbers. The one generator of every seeded test,
//! benchmark and golden file in the workspace (`ualfd_test_vectors::rng`
//! re-exports it); it lives here because every crate that needs it already
//! depends on mdn-core.

/// SplitMix64 state; `SplitMix64(seed)` starts a stream.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, from the top 24 bits (an f32 mantissa's worth).
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`, from the top 24 bits (an f32 mantissa's worth).
    pub fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_stream() {
        // The first outputs for seed 0 of the reference implementation
        // (Vigna's splitmix64.c).
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let u = SplitMix64(7).uniform(-2.0, 3.0);
        assert!((-2.0..3.0).contains(&u));
    }

    /// `uniform(lo, hi)` is `lo + (hi − lo) · unit()`, and `unit` is the top
    /// 24 bits over 2²⁴.
    #[test]
    fn uniform_scales_the_top_24_bits() {
        let (mut a, mut b) = (SplitMix64(3), SplitMix64(3));
        for _ in 0..100 {
            let top = (b.clone().next_u64() >> 40) as f32;
            assert_eq!(b.unit(), top / 16_777_216.0);
            let u = a.uniform(-2.0, 3.0);
            assert_eq!(u, -2.0 + 5.0 * (top / 16_777_216.0));
            assert!((-2.0..3.0).contains(&u));
        }
    }
}
