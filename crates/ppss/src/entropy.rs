//! Adaptive binary models over `constriction`'s range coder (section 3.4's "compact
//! encoding"), and the binarisation of the quantised displacements and octree masks.
//!
//! The range coder is `constriction`'s queue coder (`DefaultRangeEncoder`: 32-bit words,
//! 64-bit state). The models are ours: a binary decision with a 16-bit probability that
//! adapts after every symbol, at a rate that starts fast (1/2) and settles at 1/2⁶, so that
//! a context learns from its first few symbols and then tracks slow drift. Everything is
//! integer arithmetic, so encoder and decoder models evolve identically on every CPU.

use std::borrow::Borrow;
use std::num::NonZeroU32;

use constriction::stream::model::{DecoderModel, EncoderModel, EntropyModel};
use constriction::stream::queue::{DefaultRangeDecoder, DefaultRangeEncoder};
use constriction::stream::{Decode, Encode};

use crate::error::PpssError;

/// Fixed-point precision of the models' probabilities.
const PRECISION: usize = 16;
/// "Probability one" at [`PRECISION`].
const ONE: u32 = 1 << PRECISION;
/// The smallest probability a symbol keeps, so that no symbol becomes impossible.
const FLOOR: u32 = 48;
/// The slowest adaptation: the probability moves 1/2^`MAX_SHIFT` of the way per symbol.
const MAX_SHIFT: u8 = 6;

/// One adaptive binary decision: P(bit = 0) in 16-bit fixed point, and how many symbols it
/// has seen (up to where its rate settles).
#[derive(Clone, Copy, Debug)]
pub struct BitModel {
    p0: u32,
    shift: u8,
}

impl Default for BitModel {
    fn default() -> Self {
        BitModel {
            p0: ONE / 2,
            shift: 1,
        }
    }
}

impl BitModel {
    /// Moves the probability toward the symbol seen.
    fn update(&mut self, bit: bool) {
        if bit {
            self.p0 -= self.p0 >> self.shift;
        } else {
            self.p0 += (ONE - self.p0) >> self.shift;
        }
        self.p0 = self.p0.clamp(FLOOR, ONE - FLOOR);
        if self.shift < MAX_SHIFT {
            self.shift += 1;
        }
    }

    /// The model's current state as a `constriction` entropy model.
    fn frozen(&self) -> Frozen {
        Frozen(self.p0)
    }
}

/// A [`BitModel`]'s probability, fixed for one symbol.
#[derive(Clone, Copy, Debug)]
struct Frozen(u32);

impl EntropyModel<PRECISION> for Frozen {
    type Symbol = bool;
    type Probability = u32;
}

impl EncoderModel<PRECISION> for Frozen {
    fn left_cumulative_and_probability(
        &self,
        symbol: impl Borrow<bool>,
    ) -> Option<(u32, NonZeroU32)> {
        let (left, p) = if *symbol.borrow() {
            (self.0, ONE - self.0)
        } else {
            (0, self.0)
        };
        NonZeroU32::new(p).map(|p| (left, p))
    }
}

impl DecoderModel<PRECISION> for Frozen {
    fn quantile_function(&self, quantile: u32) -> (bool, u32, NonZeroU32) {
        // p0 is within [FLOOR, ONE − FLOOR], so both probabilities are non-zero.
        let nz = |p: u32| NonZeroU32::new(p).unwrap_or(NonZeroU32::MIN);
        if quantile < self.0 {
            (false, 0, nz(self.0))
        } else {
            (true, self.0, nz(ONE - self.0))
        }
    }
}

/// Bits of a magnitude's exponent class: magnitudes up to 2³¹.
pub const EXPONENT_CLASSES: usize = 32;

/// The adaptive models of one context of signed integers: zero flag, sign, the unary
/// exponent of the magnitude (Elias-γ style), and the mantissa bits by exponent and position.
#[derive(Clone, Debug)]
pub struct IntegerModels {
    zero: BitModel,
    sign: BitModel,
    exponent: [BitModel; EXPONENT_CLASSES],
    /// The top two mantissa bits below the leading one, by exponent; the others by position.
    mantissa: Vec<BitModel>,
}

impl Default for IntegerModels {
    fn default() -> Self {
        IntegerModels {
            zero: BitModel::default(),
            sign: BitModel::default(),
            exponent: [BitModel::default(); EXPONENT_CLASSES],
            mantissa: vec![BitModel::default(); EXPONENT_CLASSES * EXPONENT_CLASSES],
        }
    }
}

/// The exponent class of a magnitude m ≥ 1: ⌊log₂ m⌋.
fn exponent_of(m: u32) -> usize {
    (31 - m.leading_zeros()) as usize
}

/// A magnitude's class for contexts: 0 for zero, else 1 + ⌊log₂ |k|⌋.
pub fn magnitude_class(k: i32) -> usize {
    match k.unsigned_abs() {
        0 => 0,
        m => 1 + exponent_of(m),
    }
}

/// Writes adaptive binary decisions into a range-coded stream.
pub struct BitWriter {
    coder: DefaultRangeEncoder,
}

impl Default for BitWriter {
    fn default() -> Self {
        BitWriter {
            coder: DefaultRangeEncoder::new(),
        }
    }
}

impl BitWriter {
    /// Codes `bit` with `model`, then adapts the model.
    pub fn bit(&mut self, model: &mut BitModel, bit: bool) {
        // The models never give a symbol probability zero, so encoding cannot fail.
        let coded = self.coder.encode_symbol(bit, model.frozen());
        debug_assert!(coded.is_ok());
        model.update(bit);
    }

    /// Codes a signed integer with the models of its context.
    pub fn integer(&mut self, models: &mut IntegerModels, k: i32) {
        self.bit(&mut models.zero, k == 0);
        if k == 0 {
            return;
        }
        self.bit(&mut models.sign, k < 0);
        let m = k.unsigned_abs();
        let e = exponent_of(m);
        for i in 0..e {
            self.bit(&mut models.exponent[i], true);
        }
        if e + 1 < EXPONENT_CLASSES {
            self.bit(&mut models.exponent[e], false);
        }
        for b in (0..e).rev() {
            let slot = e * EXPONENT_CLASSES + b;
            self.bit(&mut models.mantissa[slot], (m >> b) & 1 == 1);
        }
    }

    /// The compressed bytes (little-endian 32-bit words).
    pub fn finish(self) -> Vec<u8> {
        let words = self.coder.into_compressed().unwrap_or_default();
        words.iter().flat_map(|w| w.to_le_bytes()).collect()
    }
}

/// A decoded integer does not fit an `i32`: the stream is not one the encoder wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Overflow;

/// Reads adaptive binary decisions from a range-coded stream; the mirror of [`BitWriter`].
pub struct BitReader {
    coder: DefaultRangeDecoder,
}

impl BitReader {
    /// A reader over `bytes`, which must be whole 32-bit words; `what` names the stream in
    /// errors.
    pub fn new(bytes: &[u8], what: &'static str) -> Result<Self, PpssError> {
        if bytes.len() % 4 != 0 {
            return Err(PpssError::Corrupt {
                what,
                reason: format!("{} bytes is not a whole number of words", bytes.len()),
            });
        }
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let coder =
            DefaultRangeDecoder::from_compressed(words).map_err(|_| PpssError::Corrupt {
                what,
                reason: "the range coder's stream does not start with a valid state".into(),
            })?;
        Ok(BitReader { coder })
    }

    /// Decodes one bit with `model`, then adapts the model. A stream that runs out decodes
    /// as zeros; the callers' counts bound how much is read.
    pub fn bit(&mut self, model: &mut BitModel) -> bool {
        let bit = self.coder.decode_symbol(model.frozen()).unwrap_or(false);
        model.update(bit);
        bit
    }

    /// Decodes a signed integer with the models of its context; [`Overflow`] where the
    /// stream spells a magnitude beyond 2³¹.
    pub fn integer(&mut self, models: &mut IntegerModels) -> Result<i32, Overflow> {
        if self.bit(&mut models.zero) {
            return Ok(0);
        }
        let negative = self.bit(&mut models.sign);
        let mut e = 0;
        while e + 1 < EXPONENT_CLASSES && self.bit(&mut models.exponent[e]) {
            e += 1;
        }
        let mut m: u32 = 1;
        for b in (0..e).rev() {
            let slot = e * EXPONENT_CLASSES + b;
            m = (m << 1) | u32::from(self.bit(&mut models.mantissa[slot]));
        }
        let m = i32::try_from(m).map_err(|_| Overflow)?;
        Ok(if negative { -m } else { m })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn integers_round_trip_in_several_contexts() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let values: Vec<(usize, i32)> = (0..20_000)
            .map(|i| {
                let k = match i % 5 {
                    0 => 0,
                    1 => rng.random_range(-3..=3),
                    2 => rng.random_range(-1000..=1000),
                    3 => i32::MAX - rng.random_range(0..5),
                    _ => -(1 << rng.random_range(0..31)),
                };
                (i % 3, k)
            })
            .collect();
        let mut models = vec![IntegerModels::default(); 3];
        let mut w = BitWriter::default();
        for &(c, k) in &values {
            w.integer(&mut models[c], k);
        }
        let bytes = w.finish();
        let mut models = vec![IntegerModels::default(); 3];
        let mut r = BitReader::new(&bytes, "test").unwrap();
        for &(c, k) in &values {
            assert_eq!(r.integer(&mut models[c]), Ok(k));
        }
    }

    #[test]
    fn a_skewed_source_costs_near_its_entropy() {
        // P(1) = 0.05: entropy 0.286 bits a symbol; an adaptive model should be within 5%.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 200_000;
        let mut model = BitModel::default();
        let mut w = BitWriter::default();
        for _ in 0..n {
            w.bit(&mut model, rng.random_bool(0.05));
        }
        let bits = w.finish().len() as f64 * 8.0 / n as f64;
        let entropy = -(0.05f64 * 0.05f64.log2() + 0.95 * 0.95f64.log2());
        assert!(
            bits < entropy * 1.05,
            "{bits} bits a symbol, entropy {entropy}"
        );
    }

    #[test]
    fn garbage_decodes_without_panic() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for len in [0usize, 4, 8, 64] {
            let bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            if let Ok(mut r) = BitReader::new(&bytes, "garbage") {
                let mut m = IntegerModels::default();
                for _ in 0..1000 {
                    let _ = r.integer(&mut m);
                }
            }
        }
        assert!(BitReader::new(&[1, 2, 3], "odd").is_err());
    }
}
