//! Golden test: decohere's aggregate statistics (std-runner/src/sweep/stats.rs) against rliable's on the same
//! runs — `tests/golden/rliable.json`, written by `gen_rliable.py` from the committed seed-003 sweep
//! (std-runner/docs/seed003-sweep-runs.jsonl). Point estimates (interquartile mean, probability of
//! improvement) are deterministic and must agree to rounding; bootstrap intervals are Monte-Carlo estimates
//! (decohere 10 000 replicates of its own RNG, rliable 10 000 / 5 000 of NumPy's), so each bound must agree
//! within their Monte-Carlo error: a 2.5 % bound is about the 125th–250th order statistic of the replicates,
//! which moves by ±11–16 ranks between independent bootstraps. Measured on this file: IQM bounds differ by at
//! most 5.9 % of the interval's width, probability-of-improvement bounds (a statistic on a lattice of 1/400,
//! rliable with only 5 000 replicates) by 14.3 %. The test allows 10 % and 20 %; a wrong statistic (another
//! trimming, a bootstrap that is not per row) misses by far more.

use decohere::io::read_jsonl;
use decohere::sweep::summary::{improvements, rows};
use decohere::sweep::RunLine;
use serde_json::Value;

fn golden() -> Value {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/golden/rliable.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn runs(g: &Value) -> Vec<RunLine> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(g["source"].as_str().unwrap());
    let lines: Vec<RunLine> = read_jsonl(&path, false).unwrap();
    assert!(!lines.is_empty(), "{} is empty", path.display());
    lines
}

fn interval(v: &Value) -> (f64, f64) {
    (v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

/// Both bounds within the Monte-Carlo tolerance of rliable's; returns the larger relative miss.
fn close(ours: (f64, f64), theirs: (f64, f64), share: f64, what: &str) -> f64 {
    let width = theirs.1 - theirs.0;
    let tol = share * width + 1e-9 * (1.0 + theirs.0.abs().max(theirs.1.abs()));
    let miss = (ours.0 - theirs.0).abs().max((ours.1 - theirs.1).abs());
    assert!(miss <= tol, "{what}: ours {ours:?}, rliable {theirs:?} (miss {miss:.3e} > {tol:.3e})");
    if width > 0.0 {
        miss / width
    } else {
        0.0
    }
}

#[test]
fn interquartile_means_and_intervals_match_rliable() {
    let g = golden();
    let ours = rows(&runs(&g), &[]);
    let golden_rows = g["rows"].as_array().unwrap();
    assert_eq!(golden_rows.len(), ours.len(), "the same rows");
    let mut worst: f64 = 0.0;
    for r in golden_rows {
        let s = |k: &str| r[k].as_str().unwrap().to_string();
        let row = ours
            .iter()
            .find(|o| {
                o.task == s("task")
                    && o.estimator == s("estimator")
                    && o.placement.to_string() == s("placement")
                    && o.p == r["p"].as_f64().unwrap()
                    && o.algo.to_string() == s("algo")
                    && o.model.to_string() == s("model")
            })
            .unwrap_or_else(|| panic!("no row for {r}"));
        let what = format!("{} {} {} p={}", row.task, row.algo, row.model, row.p);
        assert_eq!(row.seeds as u64, r["seeds"].as_u64().unwrap(), "{what}");
        let iqm = r["iqm"].as_f64().unwrap();
        assert!(
            (row.return_iqm.unwrap() - iqm).abs() <= 1e-12 * (1.0 + iqm.abs()),
            "{what}: IQM {:?} vs {iqm}",
            row.return_iqm
        );
        worst = worst.max(close(row.return_iqm_ci.unwrap(), interval(&r["ci"]), 0.10, &what));
    }
    eprintln!("{} rows; largest interval-bound miss {:.1} % of the width", golden_rows.len(), 100.0 * worst);
}

#[test]
fn probabilities_of_improvement_and_intervals_match_rliable() {
    let g = golden();
    let ours = improvements(&runs(&g));
    let pairs = g["improvements"].as_array().unwrap();
    assert!(!pairs.is_empty());
    let mut worst: f64 = 0.0;
    for pair in pairs {
        let s = |k: &str| pair[k].as_str().unwrap().to_string();
        let o = ours
            .iter()
            .find(|o| o.env == s("env") && o.quantum == s("quantum") && o.classical == s("classical"))
            .unwrap_or_else(|| panic!("no pair for {pair}"));
        let what = format!("{} vs {}", o.quantum, o.classical);
        assert!((o.p - pair["p"].as_f64().unwrap()).abs() <= 1e-12, "{what}: {} vs {}", o.p, pair["p"]);
        worst = worst.max(close(o.ci, interval(&pair["ci"]), 0.20, &what));
    }
    eprintln!("{} pairs; largest interval-bound miss {:.1} % of the width", pairs.len(), 100.0 * worst);
}
