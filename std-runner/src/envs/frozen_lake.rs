//! FrozenLake-v1 and FrozenLake8x8-v1: Gymnasium's `FrozenLakeEnv`, with the agent's observation encoded
//! as a vector (the position in binary by default, as in seed 003, or one-hot).
//!
//! The transition table is built exactly as Gymnasium's `P` (gymnasium 1.4.0,
//! `gymnasium/envs/toy_text/frozen_lake.py`): on a slippery lake an action moves in the intended direction
//! with probability 1/3 and in each perpendicular direction with probability (1 − 1/3)/2, listed in the
//! order `[(a − 1) mod 4, a, (a + 1) mod 4]`; moves into a wall stay put; entering a hole or the goal
//! terminates, the goal paying 1. The `TimeLimit` of Gymnasium's registry is built in (100 steps for 4×4,
//! 200 for 8×8).
//!
//! Unlike Gymnasium, whose `is_slippery` defaults to true, lakes here are **not slippery unless asked**
//! (`"FrozenLake-v1:slippery"`), because the seed-003 study trains on the deterministic lake. Slippery steps
//! draw from the environment's own xoshiro256++ stream, not numpy's PCG64, so sampled trajectories differ
//! from Python's while the probabilities are identical.

use core::fmt;

use decohere_core::learn::state::{self, StateVisitor};
use decohere_core::{EnvError, Environment, Real, Step};
use rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::kind::{encoding_suffix, parse_options};
use super::{check_action, check_obs_len, unit_interval, SolvedCriterion};
use super::{ActionSpace, AnyEnv, EnvKind, ParseEnvError};

/// Move left (decrease the column).
pub const LEFT: usize = 0;
/// Move down (increase the row).
pub const DOWN: usize = 1;
/// Move right (increase the column).
pub const RIGHT: usize = 2;
/// Move up (decrease the row).
pub const UP: usize = 3;

/// Gymnasium's default probability of moving in the intended direction on a slippery lake.
pub const SUCCESS_RATE: f64 = 1.0 / 3.0;
/// Reward for entering the goal; every other transition pays 0.
pub const GOAL_REWARD: f64 = 1.0;
/// Time limit of a custom map, the one `gym.make("FrozenLake-v1", desc=…)` applies.
pub const CUSTOM_MAX_EPISODE_STEPS: usize = 100;
/// Reward threshold of a custom map, the one `gym.make("FrozenLake-v1", desc=…)` reports.
pub const CUSTOM_REWARD_THRESHOLD: f64 = 0.70;

/// One cell of a lake.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Tile {
    /// `S`: where every episode starts (frozen, safe).
    Start,
    /// `F`: frozen, safe.
    Frozen,
    /// `H`: a hole; entering it ends the episode with reward 0.
    Hole,
    /// `G`: the goal; entering it ends the episode with reward 1.
    Goal,
}

impl Tile {
    /// Parses Gymnasium's map letter.
    pub fn from_letter(letter: char) -> Option<Tile> {
        match letter {
            'S' => Some(Tile::Start),
            'F' => Some(Tile::Frozen),
            'H' => Some(Tile::Hole),
            'G' => Some(Tile::Goal),
            _ => None,
        }
    }

    /// Gymnasium's map letter.
    pub fn letter(self) -> char {
        match self {
            Tile::Start => 'S',
            Tile::Frozen => 'F',
            Tile::Hole => 'H',
            Tile::Goal => 'G',
        }
    }

    /// Entering this tile ends the episode.
    pub fn is_terminal(self) -> bool {
        matches!(self, Tile::Hole | Tile::Goal)
    }
}

/// Gymnasium's two predefined maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LakeMap {
    /// `map_name="4x4"`, registered as `FrozenLake-v1`.
    #[serde(rename = "4x4")]
    Map4x4,
    /// `map_name="8x8"`, registered as `FrozenLake8x8-v1`.
    #[serde(rename = "8x8")]
    Map8x8,
}

impl LakeMap {
    /// The map's rows, copied from Gymnasium's `MAPS`.
    pub fn rows(self) -> &'static [&'static str] {
        match self {
            LakeMap::Map4x4 => &["SFFF", "FHFH", "FFFH", "HFFG"],
            LakeMap::Map8x8 => {
                &["SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"]
            }
        }
    }

    /// Gymnasium's registered id.
    pub fn name(self) -> &'static str {
        match self {
            LakeMap::Map4x4 => "FrozenLake-v1",
            LakeMap::Map8x8 => "FrozenLake8x8-v1",
        }
    }

    /// The `TimeLimit` of Gymnasium's registry.
    pub fn max_episode_steps(self) -> usize {
        match self {
            LakeMap::Map4x4 => 100,
            LakeMap::Map8x8 => 200,
        }
    }

    /// The `reward_threshold` of Gymnasium's registry (set for the slippery lake, kept for both).
    pub fn reward_threshold(self) -> f64 {
        match self {
            LakeMap::Map4x4 => 0.70,
            LakeMap::Map8x8 => 0.85,
        }
    }
}

/// How a grid position becomes the agent's observation vector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// The position `row·cols + col` in ⌈log2(rows·cols)⌉ bits, most significant first, as 0.0/1.0: the
    /// encoding of seed 003, one input per qubit.
    #[default]
    Binary,
    /// One 1.0 at the position's index among rows·cols zeros.
    OneHot,
}

impl Encoding {
    /// Observation length for a grid of `cells` cells.
    pub fn len(self, cells: usize) -> usize {
        match self {
            Encoding::Binary => binary_bits(cells),
            Encoding::OneHot => cells,
        }
    }

    /// Writes `position`'s encoding into `obs`, which must be [`len`](Self::len)`(cells)` long.
    fn write<T: Real>(self, position: usize, obs: &mut [T]) {
        let (zero, one) = (T::of(0.0), T::of(1.0));
        match self {
            Encoding::Binary => {
                let bits = obs.len();
                for (i, o) in obs.iter_mut().enumerate() {
                    let bit = (position >> (bits - 1 - i)) & 1;
                    *o = if bit == 1 { one } else { zero };
                }
            }
            Encoding::OneHot => {
                for (i, o) in obs.iter_mut().enumerate() {
                    *o = if i == position { one } else { zero };
                }
            }
        }
    }
}

/// ⌈log2(cells)⌉: bits needed to number `cells` positions (0 for a single cell).
pub fn binary_bits(cells: usize) -> usize {
    if cells <= 1 {
        0
    } else {
        (usize::BITS - (cells - 1).leading_zeros()) as usize
    }
}

/// Why a lake map was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MapError {
    /// The map has no rows, or its rows are empty.
    Empty,
    /// A row's length differs from the first row's.
    Ragged {
        /// Index of the offending row.
        row: usize,
        /// Its length in characters.
        len: usize,
        /// The first row's length.
        expected: usize,
    },
    /// A character other than `S`, `F`, `H`, `G`.
    InvalidTile {
        /// Row of the character.
        row: usize,
        /// Column of the character.
        col: usize,
        /// The character.
        tile: char,
    },
    /// The map needs exactly one `S`.
    StartCount {
        /// How many it has.
        count: usize,
    },
    /// The map has no `G`.
    NoGoal,
    /// A position (as in `set_state`) outside the map.
    PositionOutOfRange {
        /// The position passed.
        position: usize,
        /// The number of cells, `rows·cols`.
        cells: usize,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Empty => write!(f, "the lake map is empty"),
            MapError::Ragged { row, len, expected } => {
                write!(f, "lake map row {row} has {len} tiles but row 0 has {expected}; the map must be rectangular")
            }
            MapError::InvalidTile { row, col, tile } => {
                write!(f, "lake map tile {tile:?} at row {row}, column {col} is not one of S, F, H, G")
            }
            MapError::StartCount { count } => {
                write!(f, "the lake map has {count} start tiles 'S'; it needs exactly one")
            }
            MapError::NoGoal => write!(f, "the lake map has no goal tile 'G'"),
            MapError::PositionOutOfRange { position, cells } => {
                write!(f, "position {position} is outside the lake's {cells} cells")
            }
        }
    }
}

impl std::error::Error for MapError {}

/// One entry of the transition table, Gymnasium's `(prob, next_state, reward, terminated)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Probability of this entry; entries may repeat a next state (against a wall).
    pub probability: f64,
    /// The next position, `row·cols + col`.
    pub next: usize,
    /// The reward for the transition.
    pub reward: f64,
    /// Whether the next position is a hole or the goal.
    pub terminated: bool,
}

/// The up to three entries of one `(position, action)`, without a per-entry allocation.
#[derive(Clone, Copy, Debug)]
struct Outcomes {
    entries: [Transition; 3],
    len: usize,
}

impl Outcomes {
    fn as_slice(&self) -> &[Transition] {
        &self.entries[..self.len]
    }
}

/// Where a lake's identity (name, limits) comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Origin {
    Builtin(LakeMap),
    Custom,
    /// Set by [`GridWorld`](super::GridWorld), which names itself.
    Grid,
}

/// A frozen lake: walk from `S` to `G` without falling into a hole. Actions [`LEFT`], [`DOWN`], [`RIGHT`],
/// [`UP`]; reward 1 on entering the goal.
#[derive(Clone, Debug)]
pub struct FrozenLake {
    tiles: Vec<Tile>,
    rows: usize,
    cols: usize,
    start: usize,
    slippery: bool,
    encoding: Encoding,
    max_episode_steps: usize,
    reward_threshold: f64,
    origin: Origin,
    /// Gymnasium's `P`, indexed by `position * 4 + action`.
    table: Vec<Outcomes>,
    position: usize,
    steps: usize,
    /// True before the first reset and after termination or truncation, so `step` refuses to run.
    over: bool,
    rng: Xoshiro256PlusPlus,
}

impl FrozenLake {
    /// Walks the state a resumed run needs (position, step count, episode flag, random stream).
    pub fn visit_state(&mut self, v: &mut dyn StateVisitor) -> decohere_core::Result<()> {
        state::count(v, &mut self.position, self.tiles.len() - 1)?;
        state::count(v, &mut self.steps, usize::MAX)?;
        state::flag(v, &mut self.over);
        state::rng(v, &mut self.rng);
        Ok(())
    }

    /// Number of actions.
    pub const ACTION_COUNT: usize = 4;

    /// One of Gymnasium's predefined lakes, binary-encoded. `seed` seeds the slip stream.
    pub fn new(map: LakeMap, slippery: bool, seed: u64) -> Self {
        let mut lake = Self::from_map(map.rows(), slippery, seed)
            .expect("Gymnasium's predefined maps are valid (checked by a unit test)");
        lake.origin = Origin::Builtin(map);
        lake.max_episode_steps = map.max_episode_steps();
        lake.reward_threshold = map.reward_threshold();
        lake
    }

    /// A lake from rows of `S`, `F`, `H`, `G` (Gymnasium's `desc`), validated: rectangular, non-empty,
    /// exactly one `S`, at least one `G`. It gets FrozenLake-v1's time limit (100) and reward threshold
    /// (0.70) unless changed with [`with_max_episode_steps`](Self::with_max_episode_steps).
    pub fn from_map<S: AsRef<str>>(rows: &[S], slippery: bool, seed: u64) -> Result<Self, MapError> {
        let (tiles, n_rows, n_cols) = parse_map(rows)?;
        let starts: Vec<usize> = (0..tiles.len()).filter(|&i| tiles[i] == Tile::Start).collect();
        if starts.len() != 1 {
            return Err(MapError::StartCount { count: starts.len() });
        }
        if !tiles.contains(&Tile::Goal) {
            return Err(MapError::NoGoal);
        }
        let table = build_table(&tiles, n_rows, n_cols, slippery);
        Ok(FrozenLake {
            tiles,
            rows: n_rows,
            cols: n_cols,
            start: starts[0],
            slippery,
            encoding: Encoding::Binary,
            max_episode_steps: CUSTOM_MAX_EPISODE_STEPS,
            reward_threshold: CUSTOM_REWARD_THRESHOLD,
            origin: Origin::Custom,
            table,
            position: starts[0],
            steps: 0,
            over: true,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        })
    }

    /// The same lake with another observation encoding.
    pub fn with_encoding(mut self, encoding: Encoding) -> Self {
        self.encoding = encoding;
        self
    }

    /// The same lake with another time limit (0 is taken as 1: an episode has at least one step).
    pub fn with_max_episode_steps(mut self, steps: usize) -> Self {
        self.max_episode_steps = steps.max(1);
        self
    }

    /// Marks the lake as a grid world's and sets its limits; names then come from the grid world.
    pub(super) fn into_grid(mut self, max_episode_steps: usize, reward_threshold: f64) -> Self {
        self.origin = Origin::Grid;
        self.max_episode_steps = max_episode_steps;
        self.reward_threshold = reward_threshold;
        self
    }

    /// The id this lake parses from: Gymnasium's (`"FrozenLake-v1"`, `"FrozenLake8x8-v1"`) with the options
    /// that differ from the defaults (`":slippery"`, `":onehot"`); `"FrozenLake-custom-RxC"` for a custom map.
    pub fn name(&self) -> String {
        let base = match self.origin {
            Origin::Builtin(map) => map.name().to_owned(),
            Origin::Custom | Origin::Grid => format!("FrozenLake-custom-{}x{}", self.rows, self.cols),
        };
        let slippery = if self.slippery { ":slippery" } else { "" };
        let onehot = if self.encoding == Encoding::OneHot { ":onehot" } else { "" };
        format!("{base}{slippery}{onehot}")
    }

    /// The predefined map this lake was made from, if any.
    pub fn map(&self) -> Option<LakeMap> {
        match self.origin {
            Origin::Builtin(map) => Some(map),
            Origin::Custom | Origin::Grid => None,
        }
    }

    /// Rows of the grid.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns of the grid.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of cells, `rows·cols` (Gymnasium's `observation_space.n`).
    pub fn cells(&self) -> usize {
        self.tiles.len()
    }

    /// The tile at `position`, if it is on the map.
    pub fn tile(&self, position: usize) -> Option<Tile> {
        self.tiles.get(position).copied()
    }

    /// Whether actions slip.
    pub fn is_slippery(&self) -> bool {
        self.slippery
    }

    /// The observation encoding.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// Length of the observation vector, set by the encoding.
    pub fn observation_len(&self) -> usize {
        self.encoding.len(self.cells())
    }

    /// Number of discrete actions (4).
    pub fn action_count(&self) -> usize {
        Self::ACTION_COUNT
    }

    /// Steps after which the episode is truncated.
    pub fn max_episode_steps(&self) -> usize {
        self.max_episode_steps
    }

    /// Gymnasium's reward threshold for this map.
    pub fn reward_threshold(&self) -> f64 {
        self.reward_threshold
    }

    /// When the task counts as solved.
    pub fn solved_criterion(&self) -> SolvedCriterion {
        SolvedCriterion::over_100(self.reward_threshold)
    }

    /// The agent's position `row·cols + col` (Gymnasium's `env.unwrapped.s` and its observation).
    pub fn position(&self) -> usize {
        self.position
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// The entries of Gymnasium's `P[position][action]`, in its order; `None` off the map or for an
    /// action above 3.
    pub fn transitions(&self, position: usize, action: usize) -> Option<&[Transition]> {
        if action >= Self::ACTION_COUNT {
            return None;
        }
        let index = position.checked_mul(Self::ACTION_COUNT)?.checked_add(action)?;
        self.table.get(index).map(Outcomes::as_slice)
    }

    /// Starts a new episode at `position` instead of the start tile (to replay a recorded trajectory). On a
    /// hole or the goal the episode is over at once, as it would be after entering them.
    pub fn set_state(&mut self, position: usize) -> Result<(), MapError> {
        let tile = self.tile(position).ok_or(MapError::PositionOutOfRange { position, cells: self.cells() })?;
        self.position = position;
        self.steps = 0;
        self.over = tile.is_terminal();
        Ok(())
    }

    /// Writes the encoded current position. Fails only on a buffer of the wrong length.
    pub fn observe<T: Real>(&self, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), self.observation_len())?;
        self.encoding.write(self.position, obs);
        Ok(())
    }
}

/// Splits rows into tiles, checking shape and letters.
fn parse_map<S: AsRef<str>>(rows: &[S]) -> Result<(Vec<Tile>, usize, usize), MapError> {
    let cols = rows.first().map_or(0, |r| r.as_ref().chars().count());
    if cols == 0 {
        return Err(MapError::Empty);
    }
    let mut tiles = Vec::with_capacity(rows.len() * cols);
    for (row, text) in rows.iter().enumerate() {
        let len = text.as_ref().chars().count();
        if len != cols {
            return Err(MapError::Ragged { row, len, expected: cols });
        }
        for (col, letter) in text.as_ref().chars().enumerate() {
            let tile = Tile::from_letter(letter).ok_or(MapError::InvalidTile { row, col, tile: letter })?;
            tiles.push(tile);
        }
    }
    Ok((tiles, rows.len(), cols))
}

/// Gymnasium's `inc`: the cell an unslipped move reaches, walls holding the agent in place.
fn move_once(row: usize, col: usize, action: usize, rows: usize, cols: usize) -> (usize, usize) {
    match action {
        LEFT => (row, col.saturating_sub(1)),
        DOWN => ((row + 1).min(rows - 1), col),
        RIGHT => (row, (col + 1).min(cols - 1)),
        _ => (row.saturating_sub(1), col),
    }
}

/// Gymnasium's `P`, built by the same loops and in the same entry order.
fn build_table(tiles: &[Tile], rows: usize, cols: usize, slippery: bool) -> Vec<Outcomes> {
    let fail_rate = (1.0 - SUCCESS_RATE) / 2.0;
    let outcome = |row: usize, col: usize, action: usize, probability: f64| {
        let (r, c) = move_once(row, col, action, rows, cols);
        let next = r * cols + c;
        let tile = tiles[next];
        Transition {
            probability,
            next,
            reward: if tile == Tile::Goal { GOAL_REWARD } else { 0.0 },
            terminated: tile.is_terminal(),
        }
    };
    let mut table = Vec::with_capacity(tiles.len() * FrozenLake::ACTION_COUNT);
    for row in 0..rows {
        for col in 0..cols {
            let here = row * cols + col;
            for action in 0..FrozenLake::ACTION_COUNT {
                let stay = Transition { probability: 1.0, next: here, reward: 0.0, terminated: true };
                let mut entries = [stay; 3];
                let len = if tiles[here].is_terminal() {
                    1
                } else if slippery {
                    let directions = [(action + 3) % 4, action, (action + 1) % 4];
                    for (entry, b) in entries.iter_mut().zip(directions) {
                        let p = if b == action { SUCCESS_RATE } else { fail_rate };
                        *entry = outcome(row, col, b, p);
                    }
                    3
                } else {
                    entries[0] = outcome(row, col, action, 1.0);
                    1
                };
                table.push(Outcomes { entries, len });
            }
        }
    }
    table
}

impl<T: Real> Environment<T> for FrozenLake {
    fn observation_len(&self) -> usize {
        FrozenLake::observation_len(self)
    }

    fn action_count(&self) -> usize {
        Self::ACTION_COUNT
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [T]) -> Result<(), EnvError> {
        check_obs_len(obs.len(), FrozenLake::observation_len(self))?;
        if let Some(seed) = seed {
            self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        }
        self.position = self.start;
        self.steps = 0;
        self.over = false;
        self.observe(obs)
    }

    fn step(&mut self, action: usize, obs: &mut [T]) -> Result<Step<T>, EnvError> {
        check_obs_len(obs.len(), FrozenLake::observation_len(self))?;
        check_action(action, Self::ACTION_COUNT)?;
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let outcomes = self.table[self.position * Self::ACTION_COUNT + action];
        let entries = outcomes.as_slice();
        // Gymnasium's `categorical_sample`: the first entry whose cumulative probability exceeds a uniform
        // draw (the first entry if rounding leaves none).
        let chosen = if entries.len() == 1 {
            entries[0]
        } else {
            let u = unit_interval(&mut self.rng);
            let mut cumulative = 0.0;
            let mut chosen = entries[0];
            for entry in entries {
                cumulative += entry.probability;
                if cumulative > u {
                    chosen = *entry;
                    break;
                }
            }
            chosen
        };
        self.position = chosen.next;
        self.steps += 1;
        let truncated = self.steps >= self.max_episode_steps;
        self.over = chosen.terminated || truncated;
        self.observe(obs)?;
        Ok(Step { reward: T::of(chosen.reward), terminated: chosen.terminated, truncated })
    }
}

/// The registry's description of a predefined lake.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrozenLakeSpec {
    /// Which predefined map.
    pub map: LakeMap,
    /// Whether moves slip (off by default, unlike Gymnasium).
    pub slippery: bool,
    /// How the position is encoded (binary by default).
    pub encoding: Encoding,
}

impl fmt::Display for FrozenLakeSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let slip = if self.slippery { ":slippery" } else { "" };
        write!(f, "{}{slip}{}", self.map.name(), encoding_suffix(self.encoding))
    }
}

impl EnvKind for FrozenLakeSpec {
    fn name_patterns() -> &'static [&'static str] {
        &["FrozenLake-v1[:slippery][:onehot]", "FrozenLake8x8-v1[:slippery][:onehot]"]
    }
    fn default_names() -> Vec<String> {
        [LakeMap::Map4x4, LakeMap::Map8x8].map(|m| m.name().to_string()).into()
    }
    fn parse(name: &str, base: &str, options: &[&str]) -> Option<Result<Self, ParseEnvError>> {
        let map = match base {
            "FrozenLake-v1" => LakeMap::Map4x4,
            "FrozenLake8x8-v1" => LakeMap::Map8x8,
            _ => return None,
        };
        Some(parse_options(name, options, true, true).map(|o| FrozenLakeSpec {
            map,
            slippery: o.slippery,
            encoding: o.encoding,
        }))
    }
    fn make(&self, seed: u64) -> AnyEnv {
        FrozenLake::new(self.map, self.slippery, seed).with_encoding(self.encoding).into()
    }
    fn observation_len(&self) -> usize {
        let rows = self.map.rows();
        self.encoding.len(rows.len() * rows[0].len())
    }
    fn observation_bounds(&self) -> Vec<(f64, f64)> {
        vec![(0.0, 1.0); self.observation_len()]
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete(FrozenLake::ACTION_COUNT)
    }
    fn max_episode_steps(&self) -> usize {
        self.map.max_episode_steps()
    }
    fn reward_threshold(&self) -> f64 {
        self.map.reward_threshold()
    }
    /// Seed 003's criterion: the goal reached in ≥ 95 % of episodes (the reward is 1 at the goal, else 0).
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
    use super::*;

    fn bits_of(position: usize, cells: usize) -> Vec<f64> {
        let mut obs = vec![0.0; Encoding::Binary.len(cells)];
        Encoding::Binary.write(position, &mut obs);
        obs
    }

    #[test]
    fn binary_bit_counts_match_seed_003() {
        for (l, bits) in [(4, 4), (5, 5), (6, 6), (9, 7), (12, 8), (16, 8)] {
            assert_eq!(binary_bits(l * l), bits, "l = {l}");
        }
        assert_eq!(binary_bits(64), 6);
        assert_eq!(binary_bits(2), 1);
        assert_eq!(binary_bits(1), 0);
    }

    #[test]
    fn binary_encoding_is_msb_first() {
        assert_eq!(bits_of(0, 16), [0.0, 0.0, 0.0, 0.0]);
        assert_eq!(bits_of(1, 16), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(bits_of(6, 16), [0.0, 1.0, 1.0, 0.0]);
        assert_eq!(bits_of(15, 16), [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(bits_of(24, 25), [1.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(bits_of(35, 36), [1.0, 0.0, 0.0, 0.0, 1.0, 1.0]);
        assert_eq!(bits_of(80, 81), [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(bits_of(143, 144), [1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        // Every position of each seed-003 size decodes back to itself.
        for l in [4, 5, 6, 9, 12] {
            for p in 0..l * l {
                let decoded = bits_of(p, l * l).iter().fold(0, |acc, &b| 2 * acc + b as usize);
                assert_eq!(decoded, p);
            }
        }
    }

    #[test]
    fn one_hot_encoding() {
        let lake = FrozenLake::new(LakeMap::Map4x4, false, 0).with_encoding(Encoding::OneHot);
        assert_eq!(lake.observation_len(), 16);
        let mut obs = [9.0_f32; 16];
        lake.observe(&mut obs).unwrap();
        assert_eq!(obs[0], 1.0);
        assert!(obs[1..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn builtin_maps_and_registry_values() {
        let small = FrozenLake::new(LakeMap::Map4x4, false, 0);
        let big = FrozenLake::new(LakeMap::Map8x8, true, 0);
        assert_eq!((small.rows(), small.cols(), small.observation_len()), (4, 4, 4));
        assert_eq!((big.rows(), big.cols(), big.observation_len()), (8, 8, 6));
        assert_eq!((small.max_episode_steps(), small.reward_threshold()), (100, 0.70));
        assert_eq!((big.max_episode_steps(), big.reward_threshold()), (200, 0.85));
        assert_eq!(small.name(), "FrozenLake-v1");
        assert_eq!(big.name(), "FrozenLake8x8-v1:slippery");
        assert_eq!(big.tile(63), Some(Tile::Goal));
    }

    #[test]
    fn optimal_path_reaches_goal() {
        let mut lake = FrozenLake::new(LakeMap::Map4x4, false, 0);
        let mut obs = [0.0_f64; 4];
        lake.reset(None, &mut obs).unwrap();
        let path = [DOWN, DOWN, RIGHT, RIGHT, DOWN, RIGHT];
        for (i, &a) in path.iter().enumerate() {
            let step = lake.step(a, &mut obs).unwrap();
            let last = i + 1 == path.len();
            assert_eq!((step.reward, step.terminated), (if last { 1.0 } else { 0.0 }, last));
        }
        assert_eq!(obs, [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(lake.step(LEFT, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn hole_terminates_without_reward_and_walls_hold() {
        let mut lake = FrozenLake::new(LakeMap::Map4x4, false, 0);
        let mut obs = [0.0_f64; 4];
        lake.reset(None, &mut obs).unwrap();
        let step = lake.step(UP, &mut obs).unwrap();
        assert_eq!((lake.position(), step.terminated), (0, false));
        lake.step(RIGHT, &mut obs).unwrap();
        let step = lake.step(DOWN, &mut obs).unwrap();
        assert_eq!((lake.position(), step.reward, step.terminated), (5, 0.0, true));
    }

    #[test]
    fn truncates_at_time_limit() {
        let mut lake = FrozenLake::new(LakeMap::Map4x4, false, 0);
        let mut obs = [0.0_f64; 4];
        lake.reset(None, &mut obs).unwrap();
        for t in 0..100 {
            let step = lake.step(LEFT, &mut obs).unwrap();
            assert_eq!((step.terminated, step.truncated), (false, t == 99));
        }
        assert_eq!(lake.step(LEFT, &mut obs), Err(EnvError::EpisodeOver));
    }

    #[test]
    fn slippery_table_and_sampling() {
        let mut lake = FrozenLake::new(LakeMap::Map4x4, true, 5);
        let fail = (1.0 - 1.0 / 3.0) / 2.0;
        let entries = lake.transitions(0, LEFT).unwrap();
        let got: Vec<(f64, usize)> = entries.iter().map(|t| (t.probability, t.next)).collect();
        assert_eq!(got, [(fail, 0), (1.0 / 3.0, 0), (fail, 4)]); // up, left, down
        assert_eq!(lake.transitions(5, UP).unwrap().len(), 1, "a hole only loops");
        assert_eq!(lake.transitions(16, 0), None);
        assert_eq!(lake.transitions(0, 4), None);
        // From the start, RIGHT reaches 1 (intended) or stays/moves down with the perpendicular slips.
        let mut obs = [0.0_f32; 4];
        let mut seen = [0usize; 16];
        for _ in 0..3000 {
            lake.reset(None, &mut obs).unwrap();
            lake.step(RIGHT, &mut obs).unwrap();
            seen[lake.position()] += 1;
        }
        for p in [0, 1, 4] {
            assert!((850..1150).contains(&seen[p]), "position {p}: {}", seen[p]);
        }
    }

    #[test]
    fn errors_for_bad_calls() {
        let mut lake = FrozenLake::new(LakeMap::Map4x4, false, 0);
        let mut obs = [0.0_f32; 4];
        assert_eq!(lake.step(0, &mut obs), Err(EnvError::EpisodeOver), "step before reset");
        lake.reset(None, &mut obs).unwrap();
        assert_eq!(lake.step(4, &mut obs), Err(EnvError::InvalidAction { action: 4, count: 4 }));
        assert_eq!(lake.step(0, &mut [0.0_f32; 16]), Err(EnvError::ObservationLength { got: 16, expected: 4 }));
        assert_eq!(lake.set_state(16), Err(MapError::PositionOutOfRange { position: 16, cells: 16 }));
        lake.set_state(15).unwrap();
        assert_eq!(lake.step(0, &mut obs), Err(EnvError::EpisodeOver), "placed on the goal");
    }

    #[test]
    fn map_validation() {
        let err = |rows: &[&str]| FrozenLake::from_map(rows, false, 0).unwrap_err();
        assert_eq!(err(&[]), MapError::Empty);
        assert_eq!(err(&[""]), MapError::Empty);
        assert_eq!(err(&["SF", "FFF"]), MapError::Ragged { row: 1, len: 3, expected: 2 });
        assert_eq!(err(&["SF", "FX"]), MapError::InvalidTile { row: 1, col: 1, tile: 'X' });
        assert_eq!(err(&["FF", "FG"]), MapError::StartCount { count: 0 });
        assert_eq!(err(&["SS", "FG"]), MapError::StartCount { count: 2 });
        assert_eq!(err(&["SF", "FH"]), MapError::NoGoal);
        let text = err(&["SF", "Fx"]).to_string();
        assert!(text.contains("'x'") && text.contains("row 1"), "{text}");
        assert!(err(&["SF", "FFF"]).to_string().contains("row 1 has 3"));
        let custom: Vec<String> = vec!["SH".into(), "FG".into()];
        let lake = FrozenLake::from_map(&custom, false, 0).unwrap();
        assert_eq!((lake.observation_len(), lake.max_episode_steps()), (2, 100));
        assert_eq!(lake.name(), "FrozenLake-custom-2x2");
    }
}
