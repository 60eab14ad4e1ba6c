//! Learning curves over seeds: the mean of each seed's smoothed return with a bootstrap band, the way
//! Agarwal et al. (2021) ask curves to carry their uncertainty.

use super::stats;
use crate::plot::Point;

/// Each seed's curve is the mean of its last this many episodes (fewer at the start).
pub const WINDOW: usize = 10;

/// At most this many episodes carry a point (evenly spaced, the first and last included).
pub const POINTS: usize = 100;

/// Bootstrap replicates per point: a sweep draws hundreds of curves of a hundred points, and a band is
/// read by eye, so a tenth of the summary statistics' replicates.
pub const BAND_REPS: usize = stats::BOOTSTRAP_REPS / 10;

/// Each episode's mean over its last [`WINDOW`] episodes (fewer at the start); non-finite returns are left
/// out, and a window with none left is NaN.
fn trailing_means(returns: &[f64]) -> Vec<f64> {
    (0..returns.len())
        .map(|i| {
            let (sum, n) = returns[(i + 1).saturating_sub(WINDOW)..=i]
                .iter()
                .filter(|x| x.is_finite())
                .fold((0.0, 0usize), |(s, n), &x| (s + x, n + 1));
            if n == 0 {
                f64::NAN
            } else {
                sum / n as f64
            }
        })
        .collect()
}

/// The learning curve of one row's seeds (`curves[s]` is seed `s`'s episode returns): at up to [`POINTS`]
/// episodes, the mean over seeds of their [`WINDOW`]-episode averages, with a 95 % percentile-bootstrap band
/// over seeds. A seed that stopped early keeps its last average (it had converged). Episodes count from 1.
pub fn with_band(curves: &[&[f64]]) -> Vec<Point> {
    let smoothed: Vec<Vec<f64>> = curves.iter().map(|c| trailing_means(c)).collect();
    let len = smoothed.iter().map(Vec::len).max().unwrap_or(0);
    let at: Vec<usize> = if len <= POINTS {
        (0..len).collect()
    } else {
        let mut v: Vec<usize> = (0..POINTS).map(|i| i * (len - 1) / (POINTS - 1)).collect();
        v.dedup();
        v
    };
    at.into_iter()
        .filter_map(|i| {
            let ys: Vec<f64> =
                smoothed.iter().filter_map(|s| s.get(i).or(s.last()).copied()).filter(|y| y.is_finite()).collect();
            if ys.is_empty() {
                return None;
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            let interval = stats::bootstrap_ci_reps(&[&ys], BAND_REPS, |s| Some(mean(&s[0])));
            Some(Point { x: (i + 1) as f64, y: mean(&ys), interval })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trailing_means_start_short_and_skip_non_finite() {
        let r: Vec<f64> = (1..=12).map(f64::from).collect();
        let m = trailing_means(&r);
        assert_eq!((m[0], m[1], m[9], m[11]), (1.0, 1.5, 5.5, 7.5));
        let m = trailing_means(&[f64::NAN, 2.0]);
        assert!(m[0].is_nan() && m[1] == 2.0);
    }

    #[test]
    fn band_is_over_seeds_and_holds_the_mean() {
        // Three seeds of constant returns 0, 3, 6; one stops after 5 episodes and keeps its last average.
        let (a, b, c) = (vec![0.0; 250], vec![3.0; 5], vec![6.0; 250]);
        let pts = with_band(&[&a, &b, &c]);
        assert_eq!(pts.len(), POINTS);
        assert_eq!((pts[0].x, pts[POINTS - 1].x), (1.0, 250.0));
        for p in &pts {
            assert_eq!(p.y, 3.0);
            let (lo, hi) = p.interval.unwrap();
            // Resampled means of {0, 3, 6} span 0–6; the 95 % band is strictly inside and holds the mean.
            assert!((0.0..3.0).contains(&lo) && (3.0..=6.0).contains(&hi) && hi > 3.0, "{lo} {hi}");
        }
        // One seed: no spread, a band of zero width.
        assert_eq!(with_band(&[&a])[0].interval, Some((0.0, 0.0)));
        assert!(with_band(&[]).is_empty());
    }
}
