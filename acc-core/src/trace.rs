//! The trace hash: a fingerprint of a closed-loop run that host and target must agree on.

/// FNV-1a (64-bit) over the exact bytes of a closed-loop trace: per step the action (`i32` LE)
/// and the plant's `v` and `d` (`f32` bits, LE). The same on host and target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceHash(pub u64);

impl Default for TraceHash {
    fn default() -> Self {
        TraceHash(0xcbf2_9ce4_8422_2325)
    }
}

impl TraceHash {
    /// Feeds bytes.
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Feeds one step.
    pub fn step(&mut self, action_mm: i32, v: f32, d: f32) {
        self.update(&action_mm.to_le_bytes());
        self.update(&v.to_bits().to_le_bytes());
        self.update(&d.to_bits().to_le_bytes());
    }
}
