//! [`Digest`]: the hash that golden tests keep of results that must stay the same bits.

/// FNV-1a over 64-bit words: a golden test feeds it the bits of its results and compares the
/// value with one committed from the code it pins.
#[derive(Clone, Copy, Debug)]
pub struct Digest(u64);

impl Digest {
    /// The empty digest (FNV-1a's offset basis).
    pub fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    /// Adds a word, byte by byte in little-endian order.
    pub fn word(&mut self, word: u64) {
        for byte in word.to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Adds the bits of a float.
    pub fn float(&mut self, value: f64) {
        self.word(value.to_bits());
    }

    /// The digest so far.
    pub fn value(&self) -> u64 {
        self.0
    }
}

impl Default for Digest {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_is_fnv_1a_and_sees_every_bit() {
        // FNV-1a of the eight zero bytes of the word 0.
        let mut zero = Digest::new();
        zero.word(0);
        assert_eq!(zero.value(), 0xa8c7_f832_281a_39c5);
        let (mut positive, mut negative) = (Digest::new(), Digest::new());
        positive.float(0.0);
        negative.float(-0.0);
        assert_ne!(positive.value(), negative.value());
    }
}
