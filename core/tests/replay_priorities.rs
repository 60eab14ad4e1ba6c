//! Prioritized replay: the sum tree's invariants under arbitrary updates (proptest), and proportional
//! sampling checked statistically — a χ² test on 10^5 draws against `p_i / Σ p`, for the tree's own search
//! and for the stratified batches the agents draw.

use decohere_core::learn::prioritized::{PrioritizedConfig, PrioritizedReplay};
use decohere_core::learn::sampler::ReplaySampler;
use decohere_core::learn::sum_tree::SumTree;
use decohere_core::sim::rng::{seeded, uniform01};
use proptest::prelude::*;

/// The 0.999 quantile of χ² with `df` degrees of freedom (Wilson–Hilferty), so a correct sampler fails one
/// seed in a thousand; the seeds below are fixed, so the test is deterministic.
fn chi2_999(df: usize) -> f64 {
    let k = df as f64;
    let z = 3.090_232; // Φ⁻¹(0.999)
    k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
}

fn chi2(counts: &[u64], probs: &[f64]) -> f64 {
    let n: u64 = counts.iter().sum();
    counts
        .iter()
        .zip(probs)
        .filter(|(_, &p)| p > 0.0)
        .map(|(&c, &p)| (c as f64 - n as f64 * p).powi(2) / (n as f64 * p))
        .sum()
}

const N: usize = 13; // not a power of two: the heap's leaves are out of index order

fn priorities() -> [f64; N] {
    // Spread over two orders of magnitude, one slot empty.
    [0.5, 2.0, 0.05, 1.0, 0.0, 3.5, 0.7, 0.2, 1.3, 4.0, 0.1, 0.9, 2.2]
}

#[test]
fn the_tree_finds_slots_in_proportion_to_their_priority() {
    let mut t = SumTree::<N>::new();
    for (i, &p) in priorities().iter().enumerate() {
        t.set(i, p).unwrap();
    }
    let total = t.total();
    let probs: Vec<f64> = priorities().iter().map(|p| p / total).collect();
    let mut counts = [0u64; N];
    let mut rng = seeded(2026);
    for _ in 0..100_000 {
        counts[t.find(uniform01(&mut rng) * total).unwrap()] += 1;
    }
    assert_eq!(counts[4], 0, "a slot of priority 0 was drawn");
    let x = chi2(&counts, &probs);
    let limit = chi2_999(N - 2);
    assert!(x < limit, "χ² = {x:.1} ≥ {limit:.1} (df {}): counts {counts:?}", N - 2);
    // And the statistic has power: the same counts against uniform probabilities fail by far.
    let uniform = vec![1.0 / (N - 1) as f64; N];
    assert!(chi2(&counts, &uniform) > 100.0 * limit);
}

#[test]
fn stratified_batches_draw_each_transition_in_proportion_to_its_priority() {
    let cfg = PrioritizedConfig { alpha: 1.0, epsilon: 1e-12, ..PrioritizedConfig::SCHAUL };
    let mut s = PrioritizedReplay::<16>::new(N, Some(&cfg)).unwrap();
    // 20 pushes into a ring of 13: indices are the oldest-first order after wrapping.
    (0..20).for_each(|_| s.pushed());
    let idx: Vec<usize> = (0..N).collect();
    s.update(&idx, &priorities()).unwrap();
    let total = s.total();
    let probs: Vec<f64> = (0..N).map(|i| s.priority(i).unwrap() / total).collect();
    let mut counts = [0u64; N];
    let mut rng = seeded(7);
    let (mut out, mut w) = ([0usize; 8], [0.0f64; 8]);
    for _ in 0..100_000 / 8 {
        s.sample(&mut rng, N, 0, &mut out, &mut w).unwrap();
        out.iter().for_each(|&i| counts[i] += 1);
    }
    let x = chi2(&counts, &probs);
    assert!(x < chi2_999(N - 1), "χ² = {x:.1}: counts {counts:?}");
}

proptest! {
    /// After any sequence of sets, every internal node is the sum of its children (so the root is the total
    /// within rounding of the plain sum), and a search lands on a slot of positive priority.
    #[test]
    fn sums_stay_the_sums_of_their_subtrees(
        ops in proptest::collection::vec((0usize..N, 0.0f64..10.0, prop::bool::ANY), 1..200),
        u in 0.0f64..1.0,
    ) {
        let mut t = SumTree::<N>::new();
        let mut plain = [0.0f64; N];
        for (slot, p, zero) in ops {
            let p = if zero { 0.0 } else { p };
            t.set(slot, p).unwrap();
            plain[slot] = p;
        }
        prop_assert_eq!(t.priorities(), &plain[..]);
        let sum: f64 = plain.iter().sum();
        prop_assert!((t.total() - sum).abs() <= 1e-12 * sum.max(1.0));
        match t.find(u * t.total()) {
            Some(slot) => prop_assert!(plain[slot] > 0.0),
            None => prop_assert_eq!(sum, 0.0),
        }
    }
}
