//! SplitMix64: the seeded random numbers of `[initial.random]` postures and
//! of basin samples.

/// Deterministic uniform numbers in `[0, 1)`: SplitMix64 (Steele, Lea &
/// Flood 2014), top 53 bits. Fixed here so that seeded postures never change
/// with a dependency's version.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// The generator from `seed` after `draws` numbers have been drawn: lets
    /// parallel workers take disjoint pieces of one stream.
    pub fn skipped(seed: u64, draws: u64) -> Self {
        Self(seed.wrapping_add(draws.wrapping_mul(0x9E37_79B9_7F4A_7C15)))
    }
    /// The next number in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::SplitMix64;

    #[test]
    fn a_skipped_generator_continues_the_stream() {
        let mut one = SplitMix64::new(42);
        let first: Vec<f64> = (0..7).map(|_| one.next_f64()).collect();
        let mut later = SplitMix64::skipped(42, 4);
        assert_eq!(later.next_f64(), first[4]);
        assert_eq!(later.next_f64(), first[5]);
    }

    #[test]
    fn splitmix_is_the_published_sequence() {
        // First output of SplitMix64 seeded with 0 is 0xE220A8397B1DCDAF.
        let mut r = SplitMix64::new(0);
        let expected = (0xE220_A839_7B1D_CDAFu64 >> 11) as f64 / (1u64 << 53) as f64;
        assert_eq!(r.next_f64(), expected);
    }
}
