//! A small deterministic noise source (xorshift), so the simulator needs no RNG crate and a
//! seeded run repeats itself.

/// Xorshift64* noise.
#[derive(Debug, Clone)]
pub struct Noise(u64);

impl Noise {
    /// A source from a seed (0 is replaced, xorshift cannot leave it).
    pub fn new(seed: u64) -> Noise {
        Noise(seed.max(1))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A value uniformly in `-amplitude..=amplitude`.
    pub fn jitter(&mut self, amplitude: i32) -> i32 {
        if amplitude <= 0 {
            return 0;
        }
        let span = u64::from((2 * amplitude + 1).unsigned_abs());
        // The modulo keeps the value below `span`, which fits an i32.
        i32::try_from(self.next_u64() % span).unwrap_or(0) - amplitude
    }
}
