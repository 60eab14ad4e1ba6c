//! A learner's whole state as a sequence of 64-bit words, for resuming training to the same bits.
//!
//! One function per type walks its state in a fixed order and hands every word to a [`StateVisitor`]: a
//! saving visitor reads each word, a loading one overwrites it. Saving and loading are the same walk, so they
//! cannot drift apart as fields are added. Containers of run-time length (the replay ring, the rollout) visit
//! their length first and refuse a loaded length beyond their capacity before visiting the items, so a
//! visitor that feeds arbitrary words can make a walk fail but never panic or overrun.
//!
//! Reals are stored as their f64 bit patterns (an f32 widens exactly and narrows back to itself), flags as
//! 0/1, counts as `u64`.

use crate::error::{Error, Result};
use crate::sim::rng::{DefaultRng, SeedableRng};
use crate::Real;

/// Receives every word of a state walk; a saving visitor reads `*word`, a loading one writes it.
pub trait StateVisitor {
    /// The next word of the walk.
    fn word(&mut self, word: &mut u64);
}

/// A type whose whole learning state (everything that a continued run reads again) can be walked.
pub trait Resumable {
    /// Visits every word of the state in a fixed order. A loading walk fails with an error (and leaves the
    /// state partly overwritten: rebuild before using it) when a loaded count exceeds a capacity.
    fn visit_state(&mut self, v: &mut dyn StateVisitor) -> Result<()>;
}

/// A value that walks its own words (an action of either policy head).
pub trait StateWords {
    /// Visits its words; a loaded value out of range is refused.
    fn visit_words(&mut self, v: &mut dyn StateVisitor) -> Result<()>;
}

/// A discrete action, at most the largest output count a model has.
impl StateWords for usize {
    fn visit_words(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        count(v, self, crate::model::MAX_OUTPUTS)
    }
}

/// A continuous action.
impl<T: Real, const N: usize> StateWords for [T; N] {
    fn visit_words(&mut self, v: &mut dyn StateVisitor) -> Result<()> {
        reals(v, self);
        Ok(())
    }
}

/// A real number, as the bit pattern of its f64 value.
pub fn real<T: Real>(v: &mut dyn StateVisitor, x: &mut T) {
    let mut w = x.as_f64().to_bits();
    v.word(&mut w);
    *x = T::of(f64::from_bits(w));
}

/// A slice of reals.
pub fn reals<T: Real>(v: &mut dyn StateVisitor, xs: &mut [T]) {
    xs.iter_mut().for_each(|x| real(v, x));
}

/// An f64 (ε, a log-std) as its bits.
pub fn float(v: &mut dyn StateVisitor, x: &mut f64) {
    let mut w = x.to_bits();
    v.word(&mut w);
    *x = f64::from_bits(w);
}

/// A flag, as 0 or 1 (any non-zero word loads as true).
pub fn flag(v: &mut dyn StateVisitor, b: &mut bool) {
    let mut w = u64::from(*b);
    v.word(&mut w);
    *b = w != 0;
}

/// A counter.
pub fn counter(v: &mut dyn StateVisitor, x: &mut u64) {
    v.word(x);
}

/// A length or index that must stay at most `max`; a larger loaded value is refused.
pub fn count(v: &mut dyn StateVisitor, x: &mut usize, max: usize) -> Result<()> {
    let mut w = *x as u64;
    v.word(&mut w);
    if w > max as u64 {
        return Err(Error::CapacityExceeded { capacity: max });
    }
    *x = w as usize;
    Ok(())
}

/// A size the state was saved with, which must equal the size of the value loading it (`expected`): a state
/// of another model shape is refused, not poured into this one's slots.
pub fn size(v: &mut dyn StateVisitor, expected: usize) -> Result<()> {
    let mut w = expected as u64;
    v.word(&mut w);
    if w != expected as u64 {
        return Err(Error::LengthMismatch { got: usize::try_from(w).unwrap_or(usize::MAX), expected });
    }
    Ok(())
}

/// The random stream, as its four state words (xoshiro256++'s `s`).
pub fn rng(v: &mut dyn StateVisitor, r: &mut DefaultRng) {
    let bytes = r.state();
    let mut words = [0u64; 4];
    for (w, chunk) in words.iter_mut().zip(bytes.chunks_exact(8)) {
        let mut b = [0u8; 8];
        b.copy_from_slice(chunk);
        *w = u64::from_le_bytes(b);
    }
    words.iter_mut().for_each(|w| v.word(w));
    let mut seed = [0u8; 32];
    for (chunk, w) in seed.chunks_exact_mut(8).zip(words) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    // An all-zero state cannot be reached from a seed; `from_seed` maps it to a valid stream rather than a
    // stuck one, so even a fabricated state gives a working generator.
    *r = DefaultRng::from_seed(seed);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::{seeded, Rng};

    /// Collects the words of a walk.
    pub(crate) struct Save<const N: usize> {
        pub words: [u64; N],
        pub len: usize,
    }
    impl<const N: usize> StateVisitor for Save<N> {
        fn word(&mut self, w: &mut u64) {
            self.words[self.len] = *w;
            self.len += 1;
        }
    }
    /// Feeds saved words back.
    pub(crate) struct Load<'a> {
        pub words: &'a [u64],
        pub at: usize,
    }
    impl StateVisitor for Load<'_> {
        fn word(&mut self, w: &mut u64) {
            *w = self.words[self.at];
            self.at += 1;
        }
    }

    #[test]
    fn a_random_stream_continues_where_it_was_saved() {
        let mut a = seeded(7);
        a.next_u64();
        let mut save = Save::<4> { words: [0; 4], len: 0 };
        rng(&mut save, &mut a);
        let mut b = seeded(99);
        rng(&mut Load { words: &save.words, at: 0 }, &mut b);
        for _ in 0..10 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn reals_flags_and_counts_round_trip_and_counts_are_bounded() {
        let (mut x32, mut x64, mut b, mut n) = (0.1f32, -2.5e-300f64, true, 5usize);
        let mut save = Save::<4> { words: [0; 4], len: 0 };
        real(&mut save, &mut x32);
        real(&mut save, &mut x64);
        flag(&mut save, &mut b);
        count(&mut save, &mut n, 5).unwrap();
        let (mut y32, mut y64, mut c, mut m) = (0f32, 0f64, false, 0usize);
        let mut load = Load { words: &save.words, at: 0 };
        real(&mut load, &mut y32);
        real(&mut load, &mut y64);
        flag(&mut load, &mut c);
        count(&mut load, &mut m, 5).unwrap();
        assert_eq!((y32.to_bits(), y64.to_bits(), c, m), (x32.to_bits(), x64.to_bits(), b, n));
        let mut m = 0usize;
        let e = count(&mut Load { words: &[6], at: 0 }, &mut m, 5);
        assert_eq!(e, Err(Error::CapacityExceeded { capacity: 5 }));
        assert_eq!(m, 0);
    }
}
