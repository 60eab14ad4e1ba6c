//! Running cells: in parallel, each written to `runs.jsonl` as one whole line the moment it finishes, so a
//! sweep killed at any point resumes where it stopped and repeats nothing; a long cell keeps its training
//! state in `cells/`, so even the cells a kill interrupted continue from their last save.

use super::config::SweepConfig;
use super::plan::{plan, Cell, Shard};
use super::record::{CellResult, RunLine, TimingLine};
use crate::bail;
use crate::error::{CliError, Result};
use crate::io::{append_line, read_jsonl};
use crate::provenance::{Provenance, Started};
use crate::resume::STATE_FILE;
use crate::train::Progress;
use rayon::prelude::*;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Where a cell keeps its training state while it runs.
pub fn cell_state_path(dir: &Path, cell: &Cell) -> PathBuf {
    dir.join("cells").join(format!("cell-{:05}.{STATE_FILE}", cell.index))
}

/// Trains and evaluates one cell; with `state = (path, every)`, continues from the state file at `path` (if it
/// holds this cell) and saves its state there whenever `every` of wall time has passed since the last save
/// (when it saves does not change the results), so a killed sweep continues a long cell rather than
/// restarting it.
pub fn run_cell(cell: &Cell, state: Option<(&Path, std::time::Duration)>) -> Result<(CellResult, f64)> {
    let cfg = &cell.config;
    let fresh = || -> Result<_> { Ok((crate::agent::build(&cfg.agent_spec())?, Progress::start(cfg))) };
    let (mut agent, progress) = match state.map(|s| s.0).filter(|p| p.exists()) {
        None => fresh()?,
        Some(path) => match crate::resume::load(path) {
            Ok(r) if r.config == *cfg => {
                eprintln!(
                    "cell {} continues after episode {} from {}",
                    cell.index,
                    r.progress.curve.len(),
                    path.display()
                );
                (r.agent, r.progress)
            }
            Ok(_) => {
                eprintln!("ignoring {}: it holds another configuration; the cell starts over", path.display());
                fresh()?
            }
            Err(e) => {
                eprintln!("ignoring {e}; the cell starts over");
                fresh()?
            }
        },
    };
    let mut last_save = std::time::Instant::now();
    let o = crate::train::train_from(&mut *agent, cfg, progress, &mut |agent, p| {
        if let Some((path, _)) = state.filter(|(_, every)| !p.finished && last_save.elapsed() >= *every) {
            crate::resume::save(path, &cell.key.id(), cfg, agent, p)?;
            last_save = std::time::Instant::now();
        }
        Ok(())
    })?;
    let result = CellResult {
        solved: o.eval.solved,
        episodes_trained: o.curve.len(),
        episodes_to_solve: o.episodes_to_solve,
        eval_env: cell.config.eval_spec().to_string(),
        eval_episodes: o.eval.episodes,
        success_rate: o.eval.success_rate,
        mean_return: o.eval.mean_return,
        std_return: o.eval.std_return,
        mean_length: o.eval.mean_length,
        mean_success_length: o.eval.mean_success_length,
        step_reward_median: o.eval.step_reward_median,
        step_reward_iqr: o.eval.step_reward_iqr,
        params: agent.param_len(),
        curve: o.curve.iter().map(|r| r.episode_return).collect(),
    };
    Ok((result, o.wall_seconds))
}

/// Options of a sweep run.
pub struct RunOptions {
    /// Output directory.
    pub dir: PathBuf,
    /// Parallel cells.
    pub jobs: usize,
    /// Only this part of the grid.
    pub shard: Option<Shard>,
    /// Draw a progress bar.
    pub progress: bool,
    /// How often a cell still training saves its state.
    pub state_every: std::time::Duration,
}

/// Runs (or resumes) a sweep into `opts.dir` and writes its summary.
pub fn run_sweep(cfg: &SweepConfig, opts: &RunOptions) -> Result<()> {
    let provenance = Started::start("sweep");
    let commit = provenance.commit_label();
    let dir = &opts.dir;
    std::fs::create_dir_all(dir).map_err(|e| CliError(format!("cannot create {}: {e}", dir.display())))?;
    let cfg_path = dir.join("sweep.toml");
    let text = toml::to_string(cfg).map_err(|e| CliError(format!("cannot encode sweep config: {e}")))?;
    if let Ok(old) = std::fs::read_to_string(&cfg_path) {
        if SweepConfig::from_toml(&old).ok().as_ref() != Some(cfg) {
            bail!("{} holds results of a different sweep configuration: use another --out or remove it", dir.display());
        }
    } else {
        crate::io::write_atomic(&cfg_path, text.as_bytes())?;
    }
    let cells: Vec<Cell> = plan(cfg)?.into_iter().filter(|c| opts.shard.is_none_or(|s| s.contains(c))).collect();
    let runs_path = dir.join("runs.jsonl");
    let done: HashSet<String> = read_jsonl::<RunLine>(&runs_path, true)?.into_iter().map(|l| l.key.id()).collect();
    read_jsonl::<TimingLine>(&dir.join("timings.jsonl"), true)?;
    // Only once the directory's results have been read: a refused run leaves no line.
    append_provenance(dir, &provenance.begun())?;
    let pending: Vec<&Cell> = cells.iter().filter(|c| !done.contains(&c.key.id())).collect();
    crate::io::remove_temporaries(&dir.join("cells"));
    print_plan(cfg, &cells, pending.len(), opts);

    let bar = if opts.progress && !pending.is_empty() {
        indicatif::ProgressBar::new(pending.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cells [{elapsed_precise} < {eta_precise}] {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let writer = Mutex::new(());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .stack_size(crate::agent::AGENT_STACK)
        .build()
        .map_err(|e| CliError(format!("cannot start {} worker threads: {e}", opts.jobs)))?;
    pool.install(|| {
        pending.par_iter().try_for_each(|cell| -> Result<()> {
            let state = cell_state_path(dir, cell);
            let (result, secs) = run_cell(cell, Some((&state, opts.state_every)))
                .map_err(|e| CliError(format!("cell {} failed: {e}", cell.key.id())))?;
            let line = serde_json::to_string(&RunLine { key: cell.key.clone(), result })
                .map_err(|e| CliError(format!("cannot encode result: {e}")))?;
            let timing = serde_json::to_string(&TimingLine {
                key: cell.key.clone(),
                wall_seconds: secs,
                commit: Some(commit.clone()),
            })
            .map_err(|e| CliError(format!("cannot encode timing: {e}")))?;
            let _guard = writer.lock().unwrap_or_else(|p| p.into_inner());
            append_line(&runs_path, &line)?;
            append_line(&dir.join("timings.jsonl"), &timing)?;
            // The result is on disk: the cell's state is no longer needed.
            let _ = std::fs::remove_file(&state);
            bar.inc(1);
            let k = &cell.key;
            bar.set_message(format!("{} {} {} p={} seed {}", k.env, k.algo, k.model, k.p, k.seed));
            Ok(())
        })
    })?;
    bar.finish_and_clear();
    canonicalise(cfg, dir)?;
    append_provenance(dir, &provenance.finish())?;
    super::summary::write_summary(cfg, dir)
}

/// Appends an invocation's record to the directory's `provenance.jsonl`.
pub fn append_provenance(dir: &Path, p: &Provenance) -> Result<()> {
    let line = serde_json::to_string(p).map_err(|e| CliError(format!("cannot encode provenance: {e}")))?;
    append_line(&dir.join(PROVENANCE), &line)
}

/// The file of [`Provenance`] lines beside a sweep's results.
pub const PROVENANCE: &str = "provenance.jsonl";

/// Rewrites `runs.jsonl` in plan order (atomically), so finished sweeps compare byte for byte.
pub fn canonicalise(cfg: &SweepConfig, dir: &Path) -> Result<()> {
    let path = dir.join("runs.jsonl");
    let mut lines: Vec<RunLine> = read_jsonl(&path, true)?;
    let order: std::collections::HashMap<String, usize> =
        plan(cfg)?.into_iter().map(|c| (c.key.id(), c.index)).collect();
    lines.sort_by_key(|l| order.get(&l.key.id()).copied().unwrap_or(usize::MAX));
    lines.dedup_by(|a, b| a.key == b.key);
    let mut text = String::new();
    for l in &lines {
        text.push_str(&serde_json::to_string(l).map_err(|e| CliError(e.to_string()))?);
        text.push('\n');
    }
    crate::io::write_atomic(&path, text.as_bytes())
}

fn print_plan(cfg: &SweepConfig, cells: &[Cell], pending: usize, opts: &RunOptions) {
    let mut kinds: Vec<(String, usize)> = Vec::new();
    for c in cells {
        let k = format!("{} ({} {} on {})", c.key.task, c.key.algo, c.key.model, c.key.env);
        match kinds.iter_mut().find(|(n, _)| *n == k) {
            Some((_, count)) => *count += 1,
            None => kinds.push((k, 1)),
        }
    }
    eprintln!(
        "sweep '{}': {} cells{} ({} to run, {} already done), {} jobs, results in {}",
        cfg.name,
        cells.len(),
        opts.shard.map(|s| format!(" in shard {}/{}", s.k, s.n)).unwrap_or_default(),
        pending,
        cells.len() - pending,
        opts.jobs,
        opts.dir.display()
    );
    for (k, n) in kinds {
        eprintln!("  {n:4} × {k}");
    }
}
