//! SplitMix64, the seeded generator behind initialisation, the validation split and shuffling,
//! and the workspace's one generator wherever a reproducible stream is needed.
//!
//! SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
//! OOPSLA 2014) passes BigCrush, needs one `u64` of state and is fully reproducible across
//! platforms, which is all this crate asks of a generator.

/// Reproducible 64-bit pseudorandom stream.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// Seeded: the same seed gives the same stream on every platform.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(Self::GOLDEN_GAMMA);
        Self::mix(self.state)
    }

    /// The state increment of each step: 2⁶⁴ divided by the golden ratio, made odd.
    pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

    /// The output function: a bijective mix of 64 bits in which every input bit affects
    /// every output bit; also a good hash of a seed.
    pub fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn unit_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[0, 1)` with 24 random bits, every value exact in `f32`.
    pub fn unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[-half_width, half_width)`.
    pub fn symmetric(&mut self, half_width: f64) -> f64 {
        (2.0 * self.unit_f64() - 1.0) * half_width
    }

    /// Uniform in `0..n` by multiply-shift; the bias is below `n / 2^64`, far under anything a
    /// shuffle of a few thousand patterns could show.
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i + 1);
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::SplitMix64;

    #[test]
    fn splitmix64_matches_the_reference_sequence_for_seed_1234567() {
        // Reference values: Rosetta Code, "Pseudo-random numbers/Splitmix64" (first five
        // outputs for seed 1234567).
        let mut rng = SplitMix64::new(1_234_567);
        let expected = [
            6_457_827_717_110_365_317,
            3_203_168_211_198_807_973,
            9_817_491_932_198_370_423,
            4_593_380_528_125_082_431,
            16_408_922_859_458_223_821,
        ];
        for value in expected {
            assert_eq!(rng.next_u64(), value);
        }
    }

    #[test]
    fn the_unit_draws_are_the_top_bits_of_the_stream() {
        let (mut a, mut b) = (SplitMix64::new(42), SplitMix64::new(42));
        for _ in 0..1000 {
            let bits = b.next_u64();
            assert_eq!(a.unit_f32(), (bits >> 40) as f32 / 16_777_216.0);
        }
        assert_eq!(SplitMix64::mix(SplitMix64::GOLDEN_GAMMA), SplitMix64::new(0).next_u64());
    }

    #[test]
    fn a_shuffle_is_a_permutation() {
        let mut rng = SplitMix64::new(9);
        let mut items: Vec<usize> = (0..100).collect();
        rng.shuffle(&mut items);
        assert_ne!(items, (0..100).collect::<Vec<_>>());
        items.sort_unstable();
        assert_eq!(items, (0..100).collect::<Vec<_>>());
    }
}
