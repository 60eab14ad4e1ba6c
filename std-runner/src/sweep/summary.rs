//! Aggregating a sweep over seeds: solved % with a 95 % interval, episodes to solve, returns and path
//! lengths per env × algo × model × estimator × placement × p; as Markdown, CSV and plots.

use super::config::SweepConfig;
use super::record::{RunLine, TimingLine};
use crate::agent::Algo;
use crate::error::Result;
use crate::io::read_jsonl;
use crate::model::ModelKind;
use crate::plot::{Chart, Point, Series};
use serde::Serialize;
use std::path::Path;

/// One row of the summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// Task label.
    pub task: String,
    /// Environment trained on.
    pub env: String,
    /// Environment evaluated on.
    pub eval_env: String,
    /// The learning algorithm.
    pub algo: Algo,
    /// The model.
    pub model: ModelKind,
    /// Estimator.
    pub estimator: String,
    /// Placement.
    pub placement: String,
    /// Noise probability.
    pub p: f64,
    /// Seeds aggregated.
    pub seeds: usize,
    /// Trainable parameters.
    pub params: usize,
    /// Percentage of seeds solved.
    pub solved_pct: f64,
    /// Wilson 95 % interval of the solved percentage.
    pub solved_ci: (f64, f64),
    /// Seeds whose training met the stop rule (converged).
    pub converged: usize,
    /// Median convergence episode over the seeds that converged.
    pub median_episodes_to_solve: Option<f64>,
    /// Mean evaluation success rate (%).
    pub success_pct: f64,
    /// Mean evaluation return.
    pub mean_return: f64,
    /// Standard deviation over seeds of the mean evaluation return.
    pub return_sd: f64,
    /// Mean path length of successful episodes, over seeds that had any.
    pub mean_path_length: Option<f64>,
    /// Median over seeds of the evaluation's median per-step reward (seed 002's statistic).
    pub step_reward_median: Option<f64>,
    /// Median over seeds of the evaluation's interquartile range of per-step rewards.
    pub step_reward_iqr: Option<f64>,
    /// Mean wall time per cell, seconds (absent when timings are missing).
    pub mean_wall_seconds: Option<f64>,
}

/// The Wilson score interval for `k` successes in `n` trials at 95 %, in percent.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 100.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_964);
    let ph = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (ph + z * z / (2.0 * n)) / denom;
    let half = z * (ph * (1.0 - ph) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    (100.0 * (centre - half).max(0.0), 100.0 * (centre + half).min(1.0))
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) })
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Groups result lines (in plan order) into summary rows.
pub fn rows(lines: &[RunLine], timings: &[TimingLine]) -> Vec<Row> {
    let mut out: Vec<(String, Vec<&RunLine>)> = Vec::new();
    for l in lines {
        let k = &l.key;
        let id = format!("{}|{}|{}|{}|{}|{}", k.task, k.estimator, k.placement, k.p, k.algo, k.model);
        match out.iter_mut().find(|(i, _)| *i == id) {
            Some((_, v)) => v.push(l),
            None => out.push((id, vec![l])),
        }
    }
    out.into_iter()
        .map(|(_, group)| {
            let k = &group[0].key;
            let n = group.len();
            let solved = group.iter().filter(|l| l.result.solved).count();
            let returns: Vec<f64> = group.iter().map(|l| l.result.mean_return).collect();
            let m = mean(&returns);
            let sd =
                (returns.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / n.max(2).saturating_sub(1) as f64).sqrt();
            let paths: Vec<f64> = group.iter().filter_map(|l| l.result.mean_success_length).collect();
            let secs: Vec<f64> =
                group.iter().filter_map(|l| timings.iter().find(|t| t.key == l.key).map(|t| t.wall_seconds)).collect();
            Row {
                task: k.task.clone(),
                env: k.env.clone(),
                eval_env: group[0].result.eval_env.clone(),
                algo: k.algo,
                model: k.model,
                estimator: k.estimator.to_string(),
                placement: k.placement.to_string(),
                p: k.p,
                seeds: n,
                params: group[0].result.params,
                solved_pct: 100.0 * solved as f64 / n as f64,
                solved_ci: wilson(solved, n),
                converged: group.iter().filter(|l| l.result.episodes_to_solve.is_some()).count(),
                median_episodes_to_solve: median(
                    group.iter().filter_map(|l| l.result.episodes_to_solve.map(|e| e as f64)).collect(),
                ),
                success_pct: 100.0 * mean(&group.iter().map(|l| l.result.success_rate).collect::<Vec<_>>()),
                mean_return: m,
                return_sd: if n > 1 { sd } else { 0.0 },
                mean_path_length: (!paths.is_empty()).then(|| mean(&paths)),
                step_reward_median: median(group.iter().filter_map(|l| l.result.step_reward_median).collect()),
                step_reward_iqr: median(group.iter().filter_map(|l| l.result.step_reward_iqr).collect()),
                mean_wall_seconds: (secs.len() == n).then(|| mean(&secs)),
            }
        })
        .collect()
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "–".into())
}

/// The summary as a Markdown table.
pub fn markdown(name: &str, rows: &[Row]) -> String {
    let mut s = format!(
        "# Sweep `{name}`\n\nSolved % is over seeds, with a Wilson 95 % interval. p is the depolarizing probability \
         per qubit per moment (per-moment placement) or per gate. Solved means the greedy evaluation met the \
         environment's threshold; converged, that training met the task's stop rule (the median episode is over \
         those seeds; the converged fraction has its Wilson 95 % interval).\n\n\
         | task | env → eval | algo | model | params | estimator | placement | p (%) | seeds | solved % | 95 % CI | median ep. to solve (converged) | success % | mean return ± sd | path length | step reward median (IQR) | s/cell |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for r in rows {
        let env = if r.env == r.eval_env { r.env.clone() } else { format!("{} → {}", r.env, r.eval_env) };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {:.0}–{:.0} | {} | {:.1} | {:.2} ± {:.2} | {} | {} | {} |\n",
            r.task,
            env,
            r.algo,
            r.model,
            r.params,
            r.estimator,
            r.placement,
            trim(r.p * 100.0),
            r.seeds,
            r.solved_pct,
            r.solved_ci.0,
            r.solved_ci.1,
            {
                let (lo, hi) = wilson(r.converged, r.seeds);
                format!("{} ({}/{}, {lo:.0}–{hi:.0} %)", opt(r.median_episodes_to_solve, 0), r.converged, r.seeds)
            },
            r.success_pct,
            r.mean_return,
            r.return_sd,
            opt(r.mean_path_length, 1),
            match (r.step_reward_median, r.step_reward_iqr) {
                (Some(m), Some(q)) => format!("{m:.3} ({q:.3})"),
                _ => "–".into(),
            },
            opt(r.mean_wall_seconds, 1),
        ));
    }
    s
}

fn trim(x: f64) -> String {
    let s = format!("{x:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The summary as CSV.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "task,env,eval_env,algo,model,params,estimator,placement,p,seeds,solved_pct,solved_ci_lo,solved_ci_hi,converged,median_episodes_to_solve,success_pct,mean_return,return_sd,mean_path_length,step_reward_median,step_reward_iqr,mean_wall_seconds\n",
    );
    let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.task,
            r.env,
            r.eval_env,
            r.algo,
            r.model,
            r.params,
            r.estimator,
            r.placement,
            r.p,
            r.seeds,
            r.solved_pct,
            r.solved_ci.0,
            r.solved_ci.1,
            r.converged,
            o(r.median_episodes_to_solve),
            r.success_pct,
            r.mean_return,
            r.return_sd,
            o(r.mean_path_length),
            o(r.step_reward_median),
            o(r.step_reward_iqr),
            o(r.mean_wall_seconds)
        ));
    }
    s
}

fn file_safe(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect()
}

/// Series of one metric against p per algo/model/estimator/placement of one environment. Classical reference
/// rows (no quantum noise) are drawn flat across the p range.
fn series_for(rows: &[&Row], ps: &[f64], metric: impl Fn(&Row) -> Option<(f64, Option<(f64, f64)>)>) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for r in rows {
        let name = if r.model.is_quantum() {
            format!("{} {} {} {} ({} params)", r.algo, r.model, r.estimator, r.placement, r.params)
        } else {
            format!("{} {} ({} params, noiseless reference)", r.algo, r.model, r.params)
        };
        let Some((y, interval)) = metric(r) else { continue };
        let xs: Vec<f64> = if r.model.is_quantum() { vec![r.p * 100.0] } else { ps.to_vec() };
        let s = match out.iter_mut().position(|s| s.name == name) {
            Some(i) => &mut out[i],
            None => {
                out.push(Series { name, points: vec![] });
                out.last_mut().expect("just pushed")
            }
        };
        for x in xs {
            s.points.push(Point { x, y, interval });
        }
    }
    out
}

/// Writes summary.md, summary.csv and the plots from the directory's results.
pub fn write_summary(cfg: &SweepConfig, dir: &Path) -> Result<()> {
    let lines: Vec<RunLine> = read_jsonl(&dir.join("runs.jsonl"), false)?;
    let timings: Vec<TimingLine> = read_jsonl(&dir.join("timings.jsonl"), false)?;
    let rows = rows(&lines, &timings);
    crate::io::write_atomic(&dir.join("summary.md"), markdown(&cfg.name, &rows).as_bytes())?;
    crate::io::write_atomic(&dir.join("summary.csv"), csv(&rows).as_bytes())?;
    let plots = dir.join("plots");
    let mut envs: Vec<String> = rows.iter().map(|r| r.env.clone()).collect();
    envs.dedup();
    envs.sort();
    envs.dedup();
    let ps: Vec<f64> = {
        let mut v: Vec<f64> = cfg.noise.iter().map(|p| p * 100.0).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    for env in &envs {
        let er: Vec<&Row> = rows.iter().filter(|r| &r.env == env).collect();
        let f = file_safe(env);
        // Say where the agents were evaluated when that is another environment (CartPole-v0 → v1).
        let shown = match er.first().map(|r| &r.eval_env) {
            Some(e) if e != env && er.iter().all(|r| &r.eval_env == e) => format!("{env} → {e}"),
            _ => env.clone(),
        };
        let solved = series_for(&er, &ps, |r| Some((r.solved_pct, Some(r.solved_ci))));
        crate::plot::line_chart(
            &plots.join(format!("solved-{f}")),
            &Chart {
                title: &format!("{shown}: seeds solved vs depolarizing noise"),
                x_label: "p (%)",
                y_label: "solved (% of seeds, 95 % CI)",
                series: &solved,
                x_log: true,
                y_range: Some((0.0, 100.0)),
            },
        )?;
        let ret = series_for(&er, &ps, |r| {
            Some((r.mean_return, Some((r.mean_return - r.return_sd, r.mean_return + r.return_sd))))
        });
        crate::plot::line_chart(
            &plots.join(format!("return-{f}")),
            &Chart {
                title: &format!("{shown}: evaluation return vs noise"),
                x_label: "p (%)",
                y_label: "mean return (± sd over seeds)",
                series: &ret,
                x_log: true,
                y_range: None,
            },
        )?;
        if env.parse::<crate::envs::EnvSpec>().is_ok_and(|s| s.kind().has_goal()) {
            let path = series_for(&er, &ps, |r| r.mean_path_length.map(|l| (l, None)));
            crate::plot::line_chart(
                &plots.join(format!("path-{f}")),
                &Chart {
                    title: &format!("{shown}: path length to the goal vs noise"),
                    x_label: "p (%)",
                    y_label: "mean steps of successful episodes",
                    series: &path,
                    x_log: true,
                    y_range: None,
                },
            )?;
        }
    }
    // Learning curves: the mean over seeds, one line per p, per task × estimator × placement.
    let mut groups: Vec<(String, Vec<&RunLine>)> = Vec::new();
    for l in &lines {
        let id = format!("{}-{}-{}", l.key.task, l.key.estimator, l.key.placement);
        match groups.iter_mut().find(|(i, _)| *i == id) {
            Some((_, v)) => v.push(l),
            None => groups.push((id, vec![l])),
        }
    }
    for (id, group) in groups {
        let mut runs: Vec<(String, Vec<f64>)> = Vec::new();
        let mut by_p: Vec<(f64, Vec<&RunLine>)> = Vec::new();
        for l in group {
            match by_p.iter_mut().find(|(p, _)| *p == l.key.p) {
                Some((_, v)) => v.push(l),
                None => by_p.push((l.key.p, vec![l])),
            }
        }
        for (p, ls) in by_p {
            let len = ls.iter().map(|l| l.result.curve.len()).max().unwrap_or(0);
            // Seeds that stopped early keep their last return (they had converged).
            let curve: Vec<f64> = (0..len)
                .map(|i| {
                    mean(
                        &ls.iter()
                            .map(|l| *l.result.curve.get(i).or(l.result.curve.last()).unwrap_or(&0.0))
                            .collect::<Vec<_>>(),
                    )
                })
                .collect();
            runs.push((format!("p = {} %", trim(p * 100.0)), curve));
        }
        crate::plot::learning_curves(
            &plots.join(format!("curves-{}", file_safe(&id))),
            &format!("learning curves: {id} (mean over seeds)"),
            &runs,
            10,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_is_sane() {
        let (lo, hi) = wilson(5, 5);
        assert!(lo > 50.0 && lo < 60.0 && hi == 100.0, "{lo} {hi}");
        let (lo, hi) = wilson(0, 5);
        assert!(lo == 0.0 && hi > 40.0 && hi < 50.0, "{lo} {hi}");
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![]), None);
    }
}
