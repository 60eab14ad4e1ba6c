//! Expanding a sweep into its cells, in a fixed order, and splitting them into shards.

use super::config::SweepConfig;
use super::record::CellKey;
use crate::config::TrainConfig;
use crate::error::Result;
use crate::spec::{EstimatorSpec, NoiseSpec, Placement};

/// One unit of work.
#[derive(Clone, Debug)]
pub struct Cell {
    /// Position in the full plan.
    pub index: usize,
    /// Its key.
    pub key: CellKey,
    /// The training configuration it runs.
    pub config: TrainConfig,
}

/// Every cell of the sweep, tasks outermost, then p, placement, estimator, seed. Refuses a sweep in which
/// two tasks give the same cell (the same label, environment, algorithm, model and grid point): results are
/// kept and resumed by key, so the second task's cells would silently take the first one's rows.
pub fn plan(s: &SweepConfig) -> Result<Vec<Cell>> {
    let mut cells = Vec::new();
    let mut seen = std::collections::HashMap::new();
    for (t, task) in s.tasks.iter().enumerate() {
        let base = task.base()?;
        let label = task.label()?;
        let quantum = base.model.kind().is_quantum();
        let noise = task.noise.as_ref().unwrap_or(&s.noise);
        let grid: Vec<(f64, Placement, EstimatorSpec)> = if quantum {
            noise
                .iter()
                .flat_map(|&p| s.placements.iter().flat_map(move |&pl| s.estimators.iter().map(move |&e| (p, pl, e))))
                .collect()
        } else {
            vec![(0.0, Placement::PerMoment, EstimatorSpec::default())]
        };
        for (p, placement, estimator) in grid {
            for &seed in &s.seeds {
                let mut config = base.clone();
                config.noise = NoiseSpec { p, placement, channel: s.channel };
                config.estimator = estimator;
                config.seed = seed;
                let key = CellKey {
                    task: label.clone(),
                    env: config.env.to_string(),
                    algo: config.algo,
                    model: config.model.kind(),
                    p,
                    placement,
                    estimator,
                    seed,
                };
                if let Some(first) = seen.insert(key.id(), t) {
                    let which = if first == t {
                        format!("task {} gives one cell twice (its noise grid or the seeds repeat a value)", t + 1)
                    } else {
                        format!(
                            "tasks {} and {} both give one cell (give one of them its own `label`)",
                            first + 1,
                            t + 1
                        )
                    };
                    crate::bail!(
                        "{which}: task '{}' on {} at p = {p}, seed {seed}; a sweep keeps and resumes its results by \
                         these keys, so each cell must be distinct",
                        key.task,
                        key.env
                    );
                }
                cells.push(Cell { index: cells.len(), key, config });
            }
        }
    }
    Ok(cells)
}

/// A shard `K/N` (1-based): the cells whose index ≡ K−1 mod N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, 1..=N.
    pub k: usize,
    /// How many parts.
    pub n: usize,
}

impl std::str::FromStr for Shard {
    type Err = crate::error::CliError;
    fn from_str(s: &str) -> Result<Self> {
        let bad = || crate::error::CliError(format!("--shard '{s}' must be K/N with 1 ≤ K ≤ N, e.g. 2/8"));
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl Shard {
    /// Whether this shard runs the cell.
    pub fn contains(&self, cell: &Cell) -> bool {
        cell.index % self.n == self.k - 1
    }
}
