//! Aggregate statistics over seeds, as Agarwal et al. (2021) recommend and their `rliable` library computes
//! them: the interquartile mean, stratified bootstrap 95 % intervals, the probability of improvement and
//! performance profiles. Each function follows rliable's definition (named beside it), so
//! `tests/golden/gen_rliable.py` can feed the same runs to rliable and the tests compare the numbers.
//!
//! The bootstrap draws from a fixed seed: a summary is the same bytes every time it is written.

use decohere_core::sim::rng::{below, seeded, DefaultRng};

/// Bootstrap replicates per interval. rliable defaults to 50 000; 10 000 puts the Monte-Carlo error of a 95 %
/// percentile bound near 0.3 % of the interval's width on the seed counts here, far below the interval itself.
pub const BOOTSTRAP_REPS: usize = 10_000;

/// The bootstrap's seed (any fixed value: it makes summaries reproducible, not better).
const BOOTSTRAP_SEED: u64 = 0x5EED_0B00_7575;

/// The interquartile mean: the mean of the middle half after dropping `⌊n/4⌋` values from each end (rliable's
/// `aggregate_iqm`, `scipy.stats.trim_mean(x, 0.25)`). `None` for no values.
pub fn iqm(x: &[f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 4;
    let mid = &v[cut..v.len() - cut];
    Some(mid.iter().sum::<f64>() / mid.len() as f64)
}

/// `P(X > Y)` for one draw of each, ties counting half: the Mann-Whitney U statistic over `|x|·|y|` (rliable's
/// `probability_of_improvement` for one task). `None` if either is empty.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.is_empty() || y.is_empty() {
        return None;
    }
    let mut u = 0.0;
    for &a in x {
        for &b in y {
            u += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    Some(u / (x.len() * y.len()) as f64)
}

/// The fraction of `x` strictly above `tau` (a point of rliable's performance profile, `np.mean(x > tau)`).
pub fn fraction_above(x: &[f64], tau: f64) -> f64 {
    x.iter().filter(|&&v| v > tau).count() as f64 / x.len().max(1) as f64
}

/// The `q`-th percentile (0–100) of sorted values, interpolating linearly between ranks (NumPy's default).
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let pos = q / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// The 95 % percentile interval of `stat` over [`BOOTSTRAP_REPS`] replicates, each resampling every group of
/// `groups` with replacement, independently of the others (rliable's `StratifiedBootstrap` over tasks, and its
/// `StratifiedIndependentBootstrap` when the groups are two algorithms' runs). `None` if a group is empty.
pub fn bootstrap_ci(groups: &[&[f64]], stat: impl Fn(&[Vec<f64>]) -> Option<f64>) -> Option<(f64, f64)> {
    bootstrap_ci_reps(groups, BOOTSTRAP_REPS, stat)
}

/// [`bootstrap_ci`] with `reps` replicates (`None` for none).
pub fn bootstrap_ci_reps(
    groups: &[&[f64]],
    reps: usize,
    stat: impl Fn(&[Vec<f64>]) -> Option<f64>,
) -> Option<(f64, f64)> {
    if reps == 0 || groups.is_empty() || groups.iter().any(|g| g.is_empty()) {
        return None;
    }
    let mut rng: DefaultRng = seeded(BOOTSTRAP_SEED);
    let mut sample: Vec<Vec<f64>> = groups.iter().map(|g| vec![0.0; g.len()]).collect();
    let mut stats = Vec::with_capacity(reps);
    for _ in 0..reps {
        for (s, g) in sample.iter_mut().zip(groups) {
            for v in s.iter_mut() {
                *v = g[below(&mut rng, g.len())];
            }
        }
        stats.push(stat(&sample)?);
    }
    stats.sort_by(f64::total_cmp);
    Some((percentile(&stats, 2.5), percentile(&stats, 97.5)))
}

/// The IQM of one group of runs with its bootstrap 95 % interval.
pub fn iqm_with_ci(x: &[f64]) -> Option<(f64, (f64, f64))> {
    Some((iqm(x)?, bootstrap_ci(&[x], |s| iqm(&s[0]))?))
}

/// `P(X > Y)` with its bootstrap 95 % interval (the two groups resampled independently).
pub fn improvement_with_ci(x: &[f64], y: &[f64]) -> Option<(f64, (f64, f64))> {
    Some((probability_of_improvement(x, y)?, bootstrap_ci(&[x, y], |s| probability_of_improvement(&s[0], &s[1]))?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_trims_a_quarter_from_each_end_like_scipy() {
        // n = 10: ⌊10/4⌋ = 2 dropped each side, the mean of the middle six.
        let x = [9.0, 1.0, 8.0, 2.0, 7.0, 3.0, 6.0, 4.0, 5.0, 100.0];
        assert_eq!(iqm(&x), Some((3.0 + 4.0 + 5.0 + 6.0 + 7.0 + 8.0) / 6.0));
        // n = 3: nothing is dropped.
        assert_eq!(iqm(&[1.0, 2.0, 6.0]), Some(3.0));
        assert_eq!(iqm(&[]), None);
    }

    #[test]
    fn improvement_counts_pairs_and_half_ties() {
        assert_eq!(probability_of_improvement(&[2.0, 3.0], &[1.0, 2.0]), Some((1.0 + 0.5 + 1.0 + 1.0) / 4.0));
        assert_eq!(probability_of_improvement(&[0.0], &[1.0]), Some(0.0));
        assert_eq!(probability_of_improvement(&[], &[1.0]), None);
        assert_eq!(fraction_above(&[1.0, 2.0, 3.0, 4.0], 2.0), 0.5);
    }

    #[test]
    fn intervals_cover_the_estimate_and_repeat_exactly() {
        let x: Vec<f64> = (0..20).map(|i| (i * 7 % 13) as f64).collect();
        let (m, (lo, hi)) = iqm_with_ci(&x).unwrap();
        assert!(lo <= m && m <= hi && lo < hi, "{lo} {m} {hi}");
        assert_eq!(iqm_with_ci(&x), Some((m, (lo, hi))), "a fixed seed: the same interval every time");
        // Identical groups: every resample ties as often as it wins, so P = 0.5 sits inside its interval.
        let (p, (lo, hi)) = improvement_with_ci(&x, &x).unwrap();
        assert!(p == 0.5 && lo < 0.5 && hi > 0.5, "{lo} {p} {hi}");
        // A constant group has a degenerate interval.
        assert_eq!(iqm_with_ci(&[4.0; 5]), Some((4.0, (4.0, 4.0))));
        assert_eq!(bootstrap_ci(&[&[]], |s| iqm(&s[0])), None);
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 50.0), 2.5);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 100.0), 4.0);
        assert!((percentile(&v, 2.5) - 1.075).abs() < 1e-12);
    }
}
