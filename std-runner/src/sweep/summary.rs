//! Aggregating a sweep over seeds: solved % with a 95 % interval, episodes to solve, returns (mean and
//! interquartile mean with a bootstrap interval) and path lengths per env × algo × model × estimator ×
//! placement × p; the probability that each quantum row improves on each classical one; as Markdown, CSV and
//! plots (performance profiles, and learning curves with bootstrap bands), with the provenance of every
//! invocation that wrote the results.

use super::config::SweepConfig;
use super::curves;
use super::record::{RunLine, TimingLine};
use super::run::PROVENANCE;
use super::stats;
use crate::agent::Algo;
use crate::error::Result;
use crate::io::read_jsonl;
use crate::model::ModelKind;
use crate::plot::{Chart, Point, Series};
use crate::provenance::Provenance;
use crate::spec::Placement;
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
    pub placement: Placement,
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
    /// Interquartile mean over seeds of the evaluation return ([`stats::iqm`]).
    pub return_iqm: Option<f64>,
    /// Its bootstrap 95 % interval.
    pub return_iqm_ci: Option<(f64, f64)>,
    /// The source commits that ran the row's cells (space-separated; `unknown` for cells timed without one).
    pub commits: String,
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

/// The result lines of each row (the seeds of one task × estimator × placement × p × algo × model), in plan
/// order.
fn grouped(lines: &[RunLine]) -> Vec<Vec<&RunLine>> {
    let mut out: Vec<(String, Vec<&RunLine>)> = Vec::new();
    for l in lines {
        let k = &l.key;
        let id = format!("{}|{}|{}|{}|{}|{}", k.task, k.estimator, k.placement, k.p, k.algo, k.model);
        match out.iter_mut().find(|(i, _)| *i == id) {
            Some((_, v)) => v.push(l),
            None => out.push((id, vec![l])),
        }
    }
    out.into_iter().map(|(_, v)| v).collect()
}

/// Groups result lines (in plan order) into summary rows.
pub fn rows(lines: &[RunLine], timings: &[TimingLine]) -> Vec<Row> {
    grouped(lines)
        .into_iter()
        .map(|group| {
            let k = &group[0].key;
            let n = group.len();
            let solved = group.iter().filter(|l| l.result.solved).count();
            let returns: Vec<f64> = group.iter().map(|l| l.result.mean_return).collect();
            let m = mean(&returns);
            let sd =
                (returns.iter().map(|r| (r - m) * (r - m)).sum::<f64>() / n.max(2).saturating_sub(1) as f64).sqrt();
            let paths: Vec<f64> = group.iter().filter_map(|l| l.result.mean_success_length).collect();
            let timed: Vec<&TimingLine> =
                group.iter().filter_map(|l| timings.iter().find(|t| t.key == l.key)).collect();
            let secs: Vec<f64> = timed.iter().map(|t| t.wall_seconds).collect();
            let mut commits: Vec<&str> = timed.iter().map(|t| t.commit.as_deref().unwrap_or("unknown")).collect();
            commits.sort_unstable();
            commits.dedup();
            let iqm = stats::iqm_with_ci(&returns);
            Row {
                task: k.task.clone(),
                env: k.env.clone(),
                eval_env: group[0].result.eval_env.clone(),
                algo: k.algo,
                model: k.model,
                estimator: k.estimator.to_string(),
                placement: k.placement,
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
                return_iqm: iqm.map(|x| x.0),
                return_iqm_ci: iqm.map(|x| x.1),
                commits: commits.join(" "),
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
        "# Sweep `{name}`\n\nSolved % is over seeds, with a Wilson 95 % interval. p is the channel's probability \
         per qubit per moment (per-moment placement) or per gate; under the hardware placement it is the factor \
         scaling every channel of the hardware-like model (×1: Skolik et al.'s defaults). Solved means the greedy evaluation met the \
         environment's threshold; converged, that training met the task's stop rule (the median episode is over \
         those seeds; the converged fraction has its Wilson 95 % interval). The IQM is the interquartile mean of \
         the seeds' evaluation returns with a stratified-bootstrap 95 % interval (Agarwal et al. 2021, as \
         rliable computes it; {reps} replicates).\n\n\
         | task | env → eval | algo | model | params | estimator | placement | p (%, or ×scale) | seeds | solved % | 95 % CI | median ep. to solve (converged) | success % | mean return ± sd | return IQM (95 % CI) | path length | step reward median (IQR) | s/cell |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        reps = stats::BOOTSTRAP_REPS
    );
    for r in rows {
        let env = if r.env == r.eval_env { r.env.clone() } else { format!("{} → {}", r.env, r.eval_env) };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} | {:.0}–{:.0} | {} | {:.1} | {:.2} ± {:.2} | {} | {} | {} | {} |\n",
            r.task,
            env,
            r.algo,
            r.model,
            r.params,
            r.estimator,
            r.placement,
            r.placement.level(r.p),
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
            match (r.return_iqm, r.return_iqm_ci) {
                (Some(m), Some((lo, hi))) => format!("{m:.2} ({lo:.2} – {hi:.2})"),
                _ => "–".into(),
            },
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

/// The summary as CSV.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "task,env,eval_env,algo,model,params,estimator,placement,p,seeds,solved_pct,solved_ci_lo,solved_ci_hi,converged,median_episodes_to_solve,success_pct,mean_return,return_sd,mean_path_length,step_reward_median,step_reward_iqr,return_iqm,return_iqm_ci_lo,return_iqm_ci_hi,commits,mean_wall_seconds\n",
    );
    let o = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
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
            o(r.return_iqm),
            o(r.return_iqm_ci.map(|c| c.0)),
            o(r.return_iqm_ci.map(|c| c.1)),
            r.commits,
            o(r.mean_wall_seconds)
        ));
    }
    s
}

/// One quantum row against one classical row of the same environment: `P(quantum return > classical return)`
/// for a seed of each, with its bootstrap 95 % interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Improvement {
    /// The environments trained and evaluated on.
    pub env: String,
    /// The quantum row (task, algo, model, estimator, placement, p).
    pub quantum: String,
    /// The classical row (task, algo, model).
    pub classical: String,
    /// The probability of improvement.
    pub p: f64,
    /// Its interval.
    pub ci: (f64, f64),
}

/// A noise level with its unit, for legends and row names: `p = 0.3 %`, or hardware noise's scale `×0.25`.
fn noise_label(placement: Placement, p: f64) -> String {
    match placement {
        Placement::Hardware => placement.level(p),
        _ => format!("p = {} %", placement.level(p)),
    }
}

/// The noise axis of an environment's plots: p in percent, hardware noise's scale, or (a sweep with both)
/// each row's own.
fn noise_axis(rows: &[&Row]) -> &'static str {
    let quantum = || rows.iter().filter(|r| r.model.is_quantum());
    if quantum().all(|r| r.placement != Placement::Hardware) {
        "p (%)"
    } else if quantum().all(|r| r.placement == Placement::Hardware) {
        "hardware noise scale (× Skolik et al.'s defaults)"
    } else {
        "p (%), or scale for the hardware placement"
    }
}

/// A row's name in the improvement table and the profile legends: the task, algorithm and model, and for a
/// quantum row its estimator, placement and p (a classical row is the noiseless reference).
fn row_label(k: &super::record::CellKey) -> String {
    if k.model.is_quantum() {
        format!("{} {} {} {} {} {}", k.task, k.algo, k.model, k.estimator, k.placement, noise_label(k.placement, k.p))
    } else {
        format!("{} {} {}", k.task, k.algo, k.model)
    }
}

/// Every quantum row against every classical row trained and evaluated on the same environments.
pub fn improvements(lines: &[RunLine]) -> Vec<Improvement> {
    let groups = grouped(lines);
    let returns = |g: &[&RunLine]| g.iter().map(|l| l.result.mean_return).collect::<Vec<f64>>();
    let envs = |g: &[&RunLine]| (g[0].key.env.clone(), g[0].result.eval_env.clone());
    let mut out = Vec::new();
    for q in groups.iter().filter(|g| g[0].key.model.is_quantum()) {
        for c in groups.iter().filter(|g| !g[0].key.model.is_quantum() && envs(g) == envs(q)) {
            let (k, kc) = (&q[0].key, &c[0].key);
            let Some((p, ci)) = stats::improvement_with_ci(&returns(q), &returns(c)) else { continue };
            let (env, eval) = envs(q);
            out.push(Improvement {
                env: if env == eval { env } else { format!("{env} → {eval}") },
                quantum: row_label(k),
                classical: row_label(kc),
                p,
                ci,
            });
        }
    }
    out
}

/// The probability-of-improvement section of summary.md.
fn improvement_markdown(rows: &[Improvement]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Probability of improvement\n\nP(quantum > classical): the chance that a seed of the quantum row ends \
         with a higher mean evaluation return than a seed of the classical row (ties count half; Mann-Whitney U \
         over all pairs), with a bootstrap 95 % interval resampling both rows' seeds independently (rliable's \
         probability of improvement). Above 0.5 favours the quantum row; an interval containing 0.5 does not \
         separate them.\n\n| env → eval | quantum row | classical row | P(quantum > classical) | 95 % CI |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2}–{:.2} |\n",
            r.env, r.quantum, r.classical, r.p, r.ci.0, r.ci.1
        ));
    }
    s
}

/// The probabilities of improvement as CSV.
pub fn improvement_csv(rows: &[Improvement]) -> String {
    let mut s = String::from("env,quantum,classical,p_improvement,ci_lo,ci_hi\n");
    for r in rows {
        s.push_str(&format!("{},{},{},{},{},{}\n", r.env, r.quantum, r.classical, r.p, r.ci.0, r.ci.1));
    }
    s
}

/// The provenance section of summary.md: every invocation that wrote the results.
fn provenance_markdown(records: &[Provenance]) -> String {
    let mut s = String::from("\n## Provenance\n\n");
    if records.is_empty() {
        s.push_str(&format!(
            "No `{PROVENANCE}` beside these results: they were written before decohere recorded provenance.\n"
        ));
        return s;
    }
    s.push_str(
        "Every invocation that wrote these results (`provenance.jsonl`); the `commits` column of summary.csv \
         names the one that ran each row's cells. An invocation that was killed has its start line only: its \
         cells finished before the kill are in the results, its times are unknown.\n\n\
         | action | commit | started (UTC) | ended (UTC) | wall s | CPU s | machine | command |\n|---|---|---|---|---|---|---|---|\n",
    );
    for (i, p) in records.iter().enumerate() {
        let killed = !p.finished;
        if killed && records[i + 1..].iter().any(|q| q.finished && q.same_invocation(p)) {
            continue; // the start line of an invocation whose finished line follows
        }
        let (ended, wall, cpu) = if killed {
            ("killed (no end recorded)".to_string(), "–".to_string(), "–".to_string())
        } else {
            (p.ended.clone(), format!("{:.0}", p.wall_seconds), opt(p.cpu_seconds, 0))
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} ({} cores, {}{}) | `{}` |\n",
            p.action,
            p.commit_label(),
            p.started,
            ended,
            wall,
            cpu,
            p.cpu.as_deref().unwrap_or("unknown CPU"),
            p.cores,
            p.os,
            p.isa.as_deref().map(|i| format!(", {i} kernels")).unwrap_or_default(),
            p.command.join(" ")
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
        let xs: Vec<f64> = if r.model.is_quantum() { vec![r.placement.axis(r.p)] } else { ps.to_vec() };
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

/// Performance profiles of one environment's rows (Agarwal et al. 2021, Fig. 3): the fraction of seeds whose
/// mean evaluation return exceeds τ, over 41 values of τ spanning the returns seen.
fn performance_profiles(lines: &[RunLine], env: &str) -> Vec<Series> {
    let groups: Vec<Vec<&RunLine>> = grouped(lines).into_iter().filter(|g| g[0].key.env == env).collect();
    let all: Vec<f64> = groups.iter().flatten().map(|l| l.result.mean_return).collect();
    let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    if !(lo.is_finite() && hi.is_finite()) {
        return vec![];
    }
    let taus: Vec<f64> = (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).collect();
    groups
        .iter()
        .map(|g| {
            let k = &g[0].key;
            let returns: Vec<f64> = g.iter().map(|l| l.result.mean_return).collect();
            // The task names the row too: an environment can have several classical baselines (seed 003's
            // CartPole MLPs of 93 and 95 parameters) or quantum shapes.
            let name =
                if k.model.is_quantum() { row_label(k) } else { format!("{} (noiseless reference)", row_label(k)) };
            let points =
                taus.iter().map(|&t| Point { x: t, y: stats::fraction_above(&returns, t), interval: None }).collect();
            Series { name, points }
        })
        .collect()
}

/// Writes summary.md, summary.csv and the plots from the directory's results.
pub fn write_summary(cfg: &SweepConfig, dir: &Path) -> Result<()> {
    let lines: Vec<RunLine> = read_jsonl(&dir.join("runs.jsonl"), false)?;
    let timings: Vec<TimingLine> = read_jsonl(&dir.join("timings.jsonl"), false)?;
    let records: Vec<Provenance> = read_jsonl(&dir.join(PROVENANCE), false)?;
    let rows = rows(&lines, &timings);
    let improvements = improvements(&lines);
    let md = markdown(&cfg.name, &rows) + &improvement_markdown(&improvements) + &provenance_markdown(&records);
    crate::io::write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    crate::io::write_atomic(&dir.join("summary.csv"), csv(&rows).as_bytes())?;
    if !improvements.is_empty() {
        crate::io::write_atomic(&dir.join("improvement.csv"), improvement_csv(&improvements).as_bytes())?;
    }
    let plots = dir.join("plots");
    let mut envs: Vec<String> = rows.iter().map(|r| r.env.clone()).collect();
    envs.dedup();
    envs.sort();
    envs.dedup();
    for env in &envs {
        let er: Vec<&Row> = rows.iter().filter(|r| &r.env == env).collect();
        // Where the classical reference lines run: the quantum rows' noise levels (the sweep's, if none).
        let ps: Vec<f64> = {
            let quantum: Vec<f64> = er.iter().filter(|r| r.model.is_quantum()).map(|r| r.placement.axis(r.p)).collect();
            let mut v = if quantum.is_empty() { cfg.noise.iter().map(|p| p * 100.0).collect() } else { quantum };
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let x = noise_axis(&er);
        let f = file_safe(env);
        // Say where the agents were evaluated when that is another environment (CartPole-v0 → v1).
        let shown = match er.first().map(|r| &r.eval_env) {
            Some(e) if e != env && er.iter().all(|r| &r.eval_env == e) => format!("{env} → {e}"),
            _ => env.clone(),
        };
        // One chart per metric, named `<stem>-<env>`.
        let draw = |stem: &str, title: &str, x_label: &str, y_label: &str, series: &[Series], x_log: bool, y_range| {
            crate::plot::line_chart(
                &plots.join(format!("{stem}-{f}")),
                &Chart { title: &format!("{shown}: {title}"), x_label, y_label, series, x_log, y_range },
            )
        };
        let solved = series_for(&er, &ps, |r| Some((r.solved_pct, Some(r.solved_ci))));
        let solved_label = "solved (% of seeds, 95 % CI)";
        draw("solved", "seeds solved vs noise", x, solved_label, &solved, true, Some((0.0, 100.0)))?;
        let ret = series_for(&er, &ps, |r| {
            Some((r.mean_return, Some((r.mean_return - r.return_sd, r.mean_return + r.return_sd))))
        });
        draw("return", "evaluation return vs noise", x, "mean return (± sd over seeds)", &ret, true, None)?;
        let profiles = performance_profiles(&lines, env);
        if !profiles.is_empty() {
            let y_label = "fraction of seeds with return > τ";
            draw(
                "profile",
                "performance profiles",
                "evaluation return τ",
                y_label,
                &profiles,
                false,
                Some((0.0, 1.0)),
            )?;
        }
        if env.parse::<crate::envs::EnvSpec>().is_ok_and(|s| s.kind().has_goal()) {
            let path = series_for(&er, &ps, |r| r.mean_path_length.map(|l| (l, None)));
            let y_label = "mean steps of successful episodes";
            draw("path", "path length to the goal vs noise", x, y_label, &path, true, None)?;
        }
    }
    // Learning curves: the mean over seeds with a bootstrap band, one line per p, per task × estimator ×
    // placement.
    let mut groups: Vec<(String, Vec<&RunLine>)> = Vec::new();
    for l in &lines {
        let id = format!("{}-{}-{}", l.key.task, l.key.estimator, l.key.placement);
        match groups.iter_mut().find(|(i, _)| *i == id) {
            Some((_, v)) => v.push(l),
            None => groups.push((id, vec![l])),
        }
    }
    for (id, group) in groups {
        let placement = group[0].key.placement;
        let mut runs: Vec<Series> = Vec::new();
        let mut by_p: Vec<(f64, Vec<&RunLine>)> = Vec::new();
        for l in group {
            match by_p.iter_mut().find(|(p, _)| *p == l.key.p) {
                Some((_, v)) => v.push(l),
                None => by_p.push((l.key.p, vec![l])),
            }
        }
        for (p, ls) in by_p {
            let curves: Vec<&[f64]> = ls.iter().map(|l| l.result.curve.as_slice()).collect();
            runs.push(Series { name: noise_label(placement, p), points: curves::with_band(&curves) });
        }
        let title = format!("{id}: return of the last {} episodes, seed mean, 95 % bootstrap band", curves::WINDOW);
        crate::plot::line_chart(
            &plots.join(format!("curves-{}", file_safe(&id))),
            &Chart {
                title: &title,
                x_label: "episode",
                y_label: "episode return",
                series: &runs,
                x_log: false,
                y_range: None,
            },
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
