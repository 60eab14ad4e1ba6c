//! GridWorld-LxL: the seed-003 grid, a FrozenLake without holes and without slipping.
//!
//! Start top-left, goal bottom-right, reward 1 on reaching the goal, the FrozenLake actions (0 left, 1 down,
//! 2 right, 3 up) and observation encodings. Gymnasium has no such environment; its time limit is
//! [`GRID_WORLD_STEPS_PER_CELL`]` · l²`, and it counts as solved when every episode reaches the goal.

use core::fmt;

use decohere_core::{EnvError, Environment, Real, Step};
use serde::{Deserialize, Serialize};

use super::frozen_lake::{Encoding, FrozenLake, Tile};
use super::kind::{encoding_suffix, parse_options};
use super::SolvedCriterion;
use super::{ActionSpace, AnyEnv, EnvKind, ParseEnvError};
use decohere_core::StateVisitor;

/// Time limit per cell: an episode is truncated after `GRID_WORLD_STEPS_PER_CELL · l²` steps. The optimal
/// path takes 2(l − 1) steps; a limit that grows with the area rather than the side leaves an untrained,
/// near-random policy a fair chance to stumble on the goal (a random walk needs on the order of l² steps),
/// without letting hopeless episodes run on for ever.
pub const GRID_WORLD_STEPS_PER_CELL: usize = 4;

/// Reward threshold: the optimal return is 1 and every episode of a solved grid reaches the goal.
pub const GRID_WORLD_REWARD_THRESHOLD: f64 = 1.0;

/// A grid world side length, checked to lie in [`GridSize::MIN`]`..=`[`GridSize::MAX`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "usize", into = "usize")]
pub struct GridSize(usize);

impl GridSize {
    /// The smallest side (3: a 2×2 grid is too small to learn anything from).
    pub const MIN: usize = 3;
    /// The largest side (16: 256 cells, 8 binary inputs).
    pub const MAX: usize = 16;

    /// `side` if it lies in `MIN..=MAX`.
    pub fn new(side: usize) -> Result<Self, GridSizeError> {
        if (Self::MIN..=Self::MAX).contains(&side) {
            Ok(GridSize(side))
        } else {
            Err(GridSizeError { side })
        }
    }

    /// The side length l.
    pub fn get(self) -> usize {
        self.0
    }
}

impl TryFrom<usize> for GridSize {
    type Error = GridSizeError;

    fn try_from(side: usize) -> Result<Self, Self::Error> {
        GridSize::new(side)
    }
}

impl From<GridSize> for usize {
    fn from(size: GridSize) -> usize {
        size.0
    }
}

/// A grid world side outside [`GridSize::MIN`]`..=`[`GridSize::MAX`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridSizeError {
    /// The side that was asked for.
    pub side: usize,
}

impl fmt::Display for GridSizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "grid world size {} is outside {}..={}", self.side, GridSize::MIN, GridSize::MAX)
    }
}

impl std::error::Error for GridSizeError {}

/// An l×l grid without holes: walk from the top-left corner to the bottom-right one.
#[derive(Clone, Debug)]
pub struct GridWorld {
    size: GridSize,
    lake: FrozenLake,
}

impl GridWorld {
    /// Walks the state a resumed run needs (the lake's).
    pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
        self.lake.visit_state(v)
    }

    /// A grid of side `size` with the given observation encoding. Nothing in it is random; the seed only
    /// exists for [`Environment::reset`]'s signature.
    pub fn new(size: GridSize, encoding: Encoding) -> Self {
        let l = size.get();
        let rows: Vec<String> = (0..l)
            .map(|r| {
                (0..l)
                    .map(|c| match (r, c) {
                        (0, 0) => Tile::Start.letter(),
                        _ if r == l - 1 && c == l - 1 => Tile::Goal.letter(),
                        _ => Tile::Frozen.letter(),
                    })
                    .collect()
            })
            .collect();
        let lake = FrozenLake::from_map(&rows, false, 0)
            .expect("a generated grid has one start and one goal")
            .with_encoding(encoding)
            .into_grid(GRID_WORLD_STEPS_PER_CELL * l * l, GRID_WORLD_REWARD_THRESHOLD);
        GridWorld { size, lake }
    }

    /// The side length.
    pub fn size(&self) -> GridSize {
        self.size
    }

    /// The id this grid parses from, e.g. `"GridWorld-5x5"` (with `":onehot"` for one-hot observations).
    pub fn name(&self) -> String {
        let l = self.size.get();
        let onehot = if self.lake.encoding() == Encoding::OneHot { ":onehot" } else { "" };
        format!("GridWorld-{l}x{l}{onehot}")
    }

    /// The underlying hole-free lake (for its position, tiles and transition table).
    pub fn lake(&self) -> &FrozenLake {
        &self.lake
    }

    /// Length of the observation vector, set by the encoding.
    pub fn observation_len(&self) -> usize {
        self.lake.observation_len()
    }

    /// Number of discrete actions (4).
    pub fn action_count(&self) -> usize {
        FrozenLake::ACTION_COUNT
    }

    /// Steps after which the episode is truncated, [`GRID_WORLD_STEPS_PER_CELL`]` · l²`.
    pub fn max_episode_steps(&self) -> usize {
        self.lake.max_episode_steps()
    }

    /// The reward threshold, [`GRID_WORLD_REWARD_THRESHOLD`].
    pub fn reward_threshold(&self) -> f64 {
        GRID_WORLD_REWARD_THRESHOLD
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(GRID_WORLD_REWARD_THRESHOLD)
    }

    /// The agent's position `row·l + col`.
    pub fn position(&self) -> usize {
        self.lake.position()
    }

    /// Starts a new episode at `position` (see [`FrozenLake::set_state`]).
    pub fn set_state(&mut self, position: usize) -> Result<(), super::MapError> {
        self.lake.set_state(position)
    }

    /// Writes the encoded current position. Fails only on a buffer of the wrong length.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        self.lake.observe(obs)
    }
}

impl<T: Real> Environment<T> for GridWorld {
    fn observation_len(&self) -> usize {
        self.lake.observation_len()
    }

    fn action_count(&self) -> usize {
        FrozenLake::ACTION_COUNT
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        self.lake.reset(seed, obs)
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        self.lake.step(action, obs)
    }
}

/// The registry's description of a grid world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GridWorldSpec {
    /// The side length.
    pub size: GridSize,
    /// How the position is encoded (binary by default).
    pub encoding: Encoding,
}

impl fmt::Display for GridWorldSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = self.size.get();
        write!(f, "GridWorld-{l}x{l}{}", encoding_suffix(self.encoding))
    }
}

impl EnvKind for GridWorldSpec {
    fn name_patterns() -> &'static [&'static str] {
        &["GridWorld-LxL[:onehot] (L = 3..=16)"]
    }
    fn default_names() -> Vec<String> {
        (GridSize::MIN..=GridSize::MAX).map(|l| format!("GridWorld-{l}x{l}")).collect()
    }
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>> {
        let (rows, cols) = base.strip_prefix("GridWorld-")?.split_once('x')?;
        // Only decimal digits: `usize::from_str` would also take a leading '+'.
        let side = |s: &str| {
            (!s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())).then(|| s.parse::<usize>().ok()).flatten()
        };
        let (rows, cols) = (side(rows)?, side(cols)?);
        if rows != cols {
            return None;
        }
        Some((|| {
            let size = GridSize::new(rows).map_err(|source| ParseEnvError::GridSize { name: name.into(), source })?;
            let o = parse_options(name, options, false, true)?;
            Ok(GridWorldSpec { size, encoding: o.encoding })
        })())
    }
    fn make(&self, _seed: u64) -> AnyEnv {
        GridWorld::new(self.size, self.encoding).into()
    }
    fn observation_len(&self) -> usize {
        self.encoding.len(self.size.get() * self.size.get())
    }
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 1.0); self.observation_len()]
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(FrozenLake::ACTION_COUNT)
    }
    fn max_episode_steps(&self) -> usize {
        GRID_WORLD_STEPS_PER_CELL * self.size.get() * self.size.get()
    }
    fn reward_threshold(&self) -> f64 {
        GRID_WORLD_REWARD_THRESHOLD
    }
    /// Seed 003's criterion: the goal reached in ≥ 95 % of episodes.
    fn solve_threshold(&self) -> f64 {
        0.95
    }
    /// An episode succeeds when it reaches the goal.
    fn success_threshold(&self) -> f64 {
        1.0
    }
    fn has_goal(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::super::frozen_lake::{DOWN, RIGHT};
    use super::*;

    /// Breadth-first distance from the start to the goal over the transition table.
    fn shortest_path(grid: &GridWorld) -> Option<usize> {
        let lake = grid.lake();
        let goal = lake.cells() - 1;
        let mut dist = vec![usize::MAX; lake.cells()];
        let mut queue = std::collections::VecDeque::from([0]);
        dist[0] = 0;
        while let Some(p) = queue.pop_front() {
            if p == goal {
                return Some(dist[p]);
            }
            for a in 0..4 {
                for t in lake.transitions(p, a)? {
                    if dist[t.next] == usize::MAX {
                        dist[t.next] = dist[p] + 1;
                        queue.push_back(t.next);
                    }
                }
            }
        }
        None
    }

    #[test]
    fn optimal_path_length_is_2_l_minus_1() {
        for l in GridSize::MIN..=GridSize::MAX {
            let grid = GridWorld::new(GridSize::new(l).unwrap(), Encoding::Binary);
            assert_eq!(shortest_path(&grid), Some(2 * (l - 1)), "l = {l}");
        }
    }

    #[test]
    fn walking_the_border_reaches_goal() {
        for l in [3, 5, 12] {
            let mut grid = GridWorld::new(GridSize::new(l).unwrap(), Encoding::Binary);
            let mut obs = vec![0.0_f64; grid.observation_len()];
            grid.reset(None, &mut obs).unwrap();
            let path = std::iter::repeat_n(RIGHT, l - 1).chain(std::iter::repeat_n(DOWN, l - 1));
            let mut total = 0.0;
            let mut last = None;
            for a in path {
                let step = grid.step(a, &mut obs).unwrap();
                total += step.reward;
                last = Some(step);
            }
            let last = last.unwrap();
            assert!(last.terminated && !last.truncated);
            assert_eq!(total, 1.0);
            let decoded = obs.iter().fold(0, |acc, &b| 2 * acc + b as usize);
            assert_eq!(decoded, l * l - 1);
            assert_eq!(grid.position(), l * l - 1);
        }
    }

    #[test]
    fn binary_widths_and_limits() {
        for (l, bits) in [(4, 4), (5, 5), (6, 6), (9, 7), (12, 8)] {
            let grid = GridWorld::new(GridSize::new(l).unwrap(), Encoding::Binary);
            assert_eq!(grid.observation_len(), bits);
            assert_eq!(grid.max_episode_steps(), GRID_WORLD_STEPS_PER_CELL * l * l);
            assert_eq!(grid.name(), format!("GridWorld-{l}x{l}"));
        }
        let grid = GridWorld::new(GridSize::new(3).unwrap(), Encoding::OneHot);
        assert_eq!(grid.observation_len(), 9);
        assert_eq!(grid.name(), "GridWorld-3x3:onehot");
    }

    #[test]
    fn truncates_and_refuses() {
        let mut grid = GridWorld::new(GridSize::new(3).unwrap(), Encoding::Binary);
        let mut obs = [0.0_f32; 4];
        assert_eq!(grid.step(0, &mut obs), Err(EnvError::EpisodeOver));
        grid.reset(None, &mut obs).unwrap();
        for t in 0..36 {
            let step = grid.step(0, &mut obs).unwrap();
            assert_eq!(step.truncated, t == 35);
        }
        assert_eq!(grid.step(0, &mut obs), Err(EnvError::EpisodeOver));
        assert_eq!(grid.step(7, &mut obs), Err(EnvError::InvalidAction { action: 7, count: 4 }));
    }

    #[test]
    fn size_bounds() {
        assert_eq!(GridSize::new(2), Err(GridSizeError { side: 2 }));
        assert_eq!(GridSize::new(17), Err(GridSizeError { side: 17 }));
        assert_eq!(GridSize::new(16).map(GridSize::get), Ok(16));
        assert_eq!(GridSize::new(20).unwrap_err().to_string(), "grid world size 20 is outside 3..=16");
        let size: Result<GridSize, _> = serde_json::from_str("2");
        assert!(size.is_err());
    }
}
