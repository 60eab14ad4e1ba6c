//! Measurement: Z-basis samples with readout error, and shot estimates of Pauli expectations.

use crate::error::{Error, Result};
use crate::sim::rng::{uniform01, Rng};
use crate::Real;

/// Draws a basis-state index from probabilities that sum to 1 (the last index absorbs rounding).
pub fn sample_index<T: Real, R: Rng + ?Sized>(probabilities: &[T], rng: &mut R) -> Result<usize> {
    if probabilities.is_empty() {
        return Err(Error::ZeroCount);
    }
    let u = uniform01(rng);
    let mut acc = 0.0;
    for (i, p) in probabilities.iter().enumerate() {
        acc += p.as_f64();
        if u < acc {
            return Ok(i);
        }
    }
    Ok(probabilities.len() - 1)
}

/// Flips each of the `n` measured bits of `index` independently with probability `p` (readout error).
pub fn apply_readout_error<R: Rng + ?Sized>(index: usize, n: usize, p: f64, rng: &mut R) -> usize {
    let mut out = index;
    if p > 0.0 {
        for q in 0..n {
            if uniform01(rng) < p {
                out ^= 1 << q;
            }
        }
    }
    out
}

/// An `S`-shot estimate of `⟨P⟩` given its exact value, for a Pauli string on `support` qubits measured in
/// its eigenbasis, each measured bit flipped with probability `readout`.
///
/// Each shot's parity is +1 with probability `(1 + ⟨P⟩)/2`, and the flips of the `k` bits the parity reads
/// are independent of it: the observed parity is +1 with probability `(1 + ⟨P⟩(1−2r)^k)/2`. Drawing that
/// Bernoulli `S` times is exactly the distribution of measuring the state `S` times.
pub fn shot_estimate<T: Real, R: Rng + ?Sized>(
    exact: T,
    support: u32,
    shots: u32,
    readout: f64,
    rng: &mut R,
) -> Result<T> {
    if shots == 0 {
        return Err(Error::ZeroCount);
    }
    crate::error::check_probability("readout", readout, 1.0)?;
    let damp = libm_powi(1.0 - 2.0 * readout, support);
    let p_plus = 0.5 * (1.0 + exact.as_f64() * damp);
    let plus = binomial(shots, p_plus, rng);
    Ok(T::of((2.0 * plus as f64 - shots as f64) / shots as f64))
}

/// The number of successes in `n` Bernoulli(`p`) trials, exactly as `n` comparisons `uniform01 < p` would
/// count them, 64 trials at a time. A trial's uniform number is a 53-bit integer `k`, and `k·2⁻⁵³ < p` exactly
/// when `k < t = ⌈p·2⁵³⌉`; reading `k` from its top bit, the first bit where it differs from `t` decides, so
/// a block of 64 trials needs about log₂64 + 2 random words instead of 64 (1000 shots: ≈ 130 words).
pub fn binomial<R: Rng + ?Sized>(n: u32, p: f64, rng: &mut R) -> u32 {
    // NaN counts as 0 (never below it), like the comparison.
    if p.is_nan() || p <= 0.0 {
        return 0;
    }
    if p >= 1.0 {
        return n;
    }
    let t = crate::sim::rng::threshold53(p);
    let mut successes = 0u32;
    let mut left = n;
    while left > 0 {
        let lanes = left.min(64);
        left -= lanes;
        let mut open = if lanes == 64 { u64::MAX } else { (1u64 << lanes) - 1 };
        let mut below = 0u64;
        for bit in (0..53).rev() {
            let r = rng.next_u64();
            if (t >> bit) & 1 == 1 {
                // t has a 1 here: lanes drawing 0 are below t, lanes drawing 1 stay level with it.
                below |= open & !r;
                open &= r;
            } else {
                // t has a 0: lanes drawing 1 are above t.
                open &= !r;
            }
            if open == 0 {
                break;
            }
        }
        // Lanes still level equal t: not below it.
        successes += below.count_ones();
    }
    successes
}

fn libm_powi(x: f64, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, _| acc * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::seeded;

    #[test]
    fn shot_estimates_are_unbiased_within_their_standard_error() {
        let mut rng = seeded(3);
        for exact in [-0.9, -0.2, 0.0, 0.5, 1.0] {
            let s = 20_000;
            let e: f64 = shot_estimate(exact, 2, s, 0.0, &mut rng).unwrap();
            let se = ((1.0 - exact * exact) / s as f64).sqrt();
            assert!((e - exact).abs() <= 4.0 * se + 1e-12, "{e} vs {exact}");
        }
        // Readout error shrinks the signal by (1 − 2r)^k.
        let e: f64 = shot_estimate(1.0, 2, 100_000, 0.1, &mut rng).unwrap();
        assert!((e - 0.64).abs() < 0.01, "{e}");
    }

    /// The word-parallel sampler counts what trial-by-trial comparisons would, in distribution: its mean and
    /// variance match n·p and n·p(1−p) over many draws, at the edges too.
    #[test]
    fn binomial_counts_follow_n_p() {
        let mut rng = seeded(9);
        for (n, p) in [(1000u32, 0.5), (1000, 0.03), (1000, 0.97), (64, 0.5), (65, 0.25), (1, 0.7), (130, 1e-9)] {
            let draws = 4000;
            let xs: [f64; 4000] = core::array::from_fn(|_| binomial(n, p, &mut rng) as f64);
            let mean = xs.iter().sum::<f64>() / draws as f64;
            let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (draws - 1) as f64;
            let (m, v) = (n as f64 * p, n as f64 * p * (1.0 - p));
            assert!((mean - m).abs() <= 5.0 * (v / draws as f64).sqrt() + 1e-9, "n {n} p {p}: mean {mean} vs {m}");
            assert!((var - v).abs() <= 0.15 * v + 1e-6, "n {n} p {p}: variance {var} vs {v}");
            assert!(xs.iter().all(|&x| x <= n as f64));
        }
        assert_eq!(binomial(1000, 0.0, &mut rng), 0);
        assert_eq!(binomial(1000, 1.0, &mut rng), 1000);
        assert_eq!(binomial(1000, f64::NAN, &mut rng), 0);
        assert_eq!(binomial(0, 0.5, &mut rng), 0);
    }

    /// Exactly the comparisons `k·2⁻⁵³ < p`: with a known stream of words, lane `i` reads `k_i` from bit `i` of
    /// successive words (top bit first), and the count is the number of lanes with `k_i·2⁻⁵³ < p`.
    #[test]
    fn binomial_decides_like_the_comparison() {
        struct Replay<'a>(&'a [u64], usize);
        impl rand_core::TryRng for Replay<'_> {
            type Error = core::convert::Infallible;
            fn try_next_u32(&mut self) -> core::result::Result<u32, Self::Error> {
                Ok(self.try_next_u64()? as u32)
            }
            fn try_next_u64(&mut self) -> core::result::Result<u64, Self::Error> {
                self.1 += 1;
                Ok(self.0[self.1 - 1])
            }
            fn try_fill_bytes(&mut self, _: &mut [u8]) -> core::result::Result<(), Self::Error> {
                Ok(())
            }
        }
        let mut rng = seeded(2);
        for p in [0.5, 0.25, 0.75, 0.1, 0.9, 1e-3, 0.3333333333333333, 1.0 - 1e-15] {
            let words: [u64; 53] = core::array::from_fn(|_| rng.next_u64());
            let expected = (0..64)
                .filter(|&i| {
                    let k = words.iter().fold(0u64, |k, w| (k << 1) | ((w >> i) & 1));
                    (k as f64) * (1.0 / (1u64 << 53) as f64) < p
                })
                .count() as u32;
            assert_eq!(binomial(64, p, &mut Replay(&words, 0)), expected, "p = {p}");
        }
        // Word all ones: every lane reads k = 2⁵³ − 1, below p only when p > 1 − 2⁻⁵³.
        assert_eq!(binomial(64, 0.999, &mut Replay(&[u64::MAX; 53], 0)), 0);
        // Word zero: every lane reads k = 0, below any p > 0.
        assert_eq!(binomial(64, 1e-12, &mut Replay(&[0; 53], 0)), 64);
    }

    #[test]
    fn bad_counts_and_probabilities_are_errors() {
        let mut rng = seeded(1);
        assert_eq!(shot_estimate(0.0f64, 1, 0, 0.0, &mut rng), Err(Error::ZeroCount));
        assert!(shot_estimate(0.0f64, 1, 10, 1.5, &mut rng).is_err());
        assert_eq!(sample_index::<f64, _>(&[], &mut rng), Err(Error::ZeroCount));
    }

    #[test]
    fn samples_follow_probabilities() {
        let mut rng = seeded(5);
        let p = [0.1f64, 0.2, 0.3, 0.4];
        let mut counts = [0u32; 4];
        for _ in 0..40_000 {
            counts[sample_index(&p, &mut rng).unwrap()] += 1;
        }
        for (c, p) in counts.iter().zip(p) {
            assert!((*c as f64 / 40_000.0 - p).abs() < 0.01);
        }
        assert_eq!(apply_readout_error(0b101, 3, 0.0, &mut rng), 0b101);
        assert_eq!(apply_readout_error(0b101, 3, 1.0, &mut rng), 0b010);
    }
}
