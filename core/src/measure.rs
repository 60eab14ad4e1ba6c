//! Measurement: Z-basis samples with readout error, and shot estimates of Pauli expectations.

use crate::error::{Error, Result};
use crate::rng::{uniform01, Rng};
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
    let mut plus = 0u32;
    for _ in 0..shots {
        if uniform01(rng) < p_plus {
            plus += 1;
        }
    }
    Ok(T::of((2.0 * plus as f64 - shots as f64) / shots as f64))
}

fn libm_powi(x: f64, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, _| acc * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::seeded;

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
