//! The tests' random numbers: a small deterministic generator
//! (xorshift64*), so that the tests need no seed file and a failure names
//! a case that can be run again, the same everywhere.

/// The generator's state.
pub(super) struct Bits(pub(super) u64);

impl Bits {
    /// The next 64 random bits.
    pub(super) fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Any f32 bit pattern.
    pub(super) fn f32(&mut self) -> f32 {
        f32::from_bits((self.next() >> 32) as u32)
    }
    /// A finite f64 of any sign and exponent.
    pub(super) fn any_finite(&mut self) -> f64 {
        loop {
            let x = f64::from_bits(self.next());
            if x.is_finite() {
                return x;
            }
        }
    }
    /// An f64 of either sign with an exponent within `spread` binades of 1.
    pub(super) fn near_one(&mut self, spread: u64) -> f64 {
        let b = self.next();
        let e = 1023 - spread + b % (2 * spread + 1);
        f64::from_bits((b & 0x800f_ffff_ffff_ffff) | (e << 52))
    }
}
