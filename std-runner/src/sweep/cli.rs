//! `decohere sweep` and `decohere merge`.

use super::config::SweepConfig;
use super::plan::Shard;
use super::record::{RunLine, TimingLine};
use super::run::{canonicalise, run_sweep, RunOptions, PROVENANCE};
use crate::bail;
use crate::error::{CliError, Result};
use crate::io::read_jsonl;
use crate::provenance::{Provenance, Started};
use clap::Args;
use std::path::PathBuf;

/// `decohere sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// A named sweep: default, seed003, seed002, seed001, pg-vs-dqn, hardware-noise, bias-variance,
    /// seed003-cartpole-tuned, tiny (see --list-presets).
    #[arg(long, default_value = "default")]
    pub preset: String,
    /// A TOML sweep file instead of a preset.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Parallel cells (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output directory (default results/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only part K of N of the grid (1-based), e.g. for a Slurm job array.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// List the sweep presets and exit.
    #[arg(long)]
    pub list_presets: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// A cell still training saves its state (`cells/`, from which a killed sweep continues it) every this
    /// many seconds; 0 saves after every episode. When it saves does not change any result.
    #[arg(long, default_value_t = 30.0, value_name = "SECONDS", allow_negative_numbers = true)]
    pub cell_state_every: f64,
}

/// `decohere merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Directories of shards of one sweep.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged results go.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `decohere sweep`.
pub fn sweep_cmd(a: SweepArgs) -> Result<()> {
    if a.list_presets {
        for (n, d) in super::presets::SWEEP_PRESETS {
            println!("{n:16} {d}");
        }
        return Ok(());
    }
    let cfg = match &a.config {
        Some(p) => {
            SweepConfig::from_toml(&crate::io::read_text(p)?).map_err(|e| CliError(format!("{}: {e}", p.display())))?
        }
        None => super::presets::sweep_preset(&a.preset)?,
    };
    let jobs = a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    if jobs == 0 {
        bail!("--jobs 0: use at least 1");
    }
    let dir = a.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let start = std::time::Instant::now();
    if !(a.cell_state_every >= 0.0 && a.cell_state_every.is_finite()) {
        bail!("--cell-state-every {} is not allowed: give seconds, finite and >= 0", a.cell_state_every);
    }
    let state_every = std::time::Duration::from_secs_f64(a.cell_state_every);
    run_sweep(&cfg, &RunOptions { dir: dir.clone(), jobs, shard: a.shard, progress: !a.quiet, state_every })?;
    eprintln!("done in {:.1} s: {}", start.elapsed().as_secs_f64(), dir.join("summary.md").display());
    Ok(())
}

/// Runs `decohere merge`.
pub fn merge_cmd(a: MergeArgs) -> Result<()> {
    let provenance = Started::start("merge");
    let mut records: Vec<Provenance> = Vec::new();
    let mut cfg: Option<SweepConfig> = None;
    let mut lines: Vec<RunLine> = Vec::new();
    let mut timings: Vec<TimingLine> = Vec::new();
    for d in &a.dirs {
        let c = SweepConfig::from_toml(&crate::io::read_text(&d.join("sweep.toml"))?)
            .map_err(|e| CliError(format!("{}: {e}", d.display())))?;
        match &cfg {
            None => cfg = Some(c),
            Some(first) if *first != c => bail!("{} holds a different sweep than {}", d.display(), a.dirs[0].display()),
            _ => {}
        }
        lines.extend(read_jsonl::<RunLine>(&d.join("runs.jsonl"), false)?);
        timings.extend(read_jsonl::<TimingLine>(&d.join("timings.jsonl"), false)?);
        records.extend(read_jsonl::<Provenance>(&d.join(PROVENANCE), false)?);
    }
    let cfg = cfg.ok_or_else(|| CliError("merge needs at least one directory".into()))?;
    std::fs::create_dir_all(&a.out)?;
    let text = toml::to_string(&cfg).map_err(|e| CliError(e.to_string()))?;
    crate::io::write_atomic(&a.out.join("sweep.toml"), text.as_bytes())?;
    let enc = |v: &[String]| v.iter().map(|l| format!("{l}\n")).collect::<String>();
    let runs: Vec<String> = lines.iter().filter_map(|l| serde_json::to_string(l).ok()).collect();
    let times: Vec<String> = timings.iter().filter_map(|l| serde_json::to_string(l).ok()).collect();
    crate::io::write_atomic(&a.out.join("runs.jsonl"), enc(&runs).as_bytes())?;
    crate::io::write_atomic(&a.out.join("timings.jsonl"), enc(&times).as_bytes())?;
    canonicalise(&cfg, &a.out)?;
    // The shards' invocations, then this merge: the merged directory says how every part was produced.
    records.push(provenance.finish());
    let prov: Vec<String> = records.iter().filter_map(|p| serde_json::to_string(p).ok()).collect();
    crate::io::write_atomic(&a.out.join(PROVENANCE), enc(&prov).as_bytes())?;
    super::summary::write_summary(&cfg, &a.out)?;
    let n = read_jsonl::<RunLine>(&a.out.join("runs.jsonl"), false)?.len();
    let total = super::plan::plan(&cfg)?.len();
    eprintln!("merged {n} of {total} cells into {}", a.out.display());
    Ok(())
}
