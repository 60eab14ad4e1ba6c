//! Gymnasium's two action spaces as the runner sees them: [`ActionSpace`] says what an environment takes,
//! [`Action`] is one action at the runner's f64 boundary. A discrete environment takes
//! [`Action::Discrete`], a continuous one [`Action::Continuous`]; the other kind is refused with
//! [`ActionKindError`] rather than converted.

use core::fmt;

/// What an environment's `step` takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActionSpace {
    /// `Discrete(n)`: an index in `0..n`.
    Discrete(usize),
    /// `Box(low, high, (dim,))` with one bound for every dimension.
    Continuous {
        /// Number of action dimensions.
        dim: usize,
        /// Lower bound of every dimension.
        low: f64,
        /// Upper bound of every dimension.
        high: f64,
    },
}

impl ActionSpace {
    /// How many policy outputs the space needs: one preference per action, or one mean per dimension.
    pub fn outputs(&self) -> usize {
        match *self {
            ActionSpace::Discrete(n) => n,
            ActionSpace::Continuous { dim, .. } => dim,
        }
    }

    /// Whether the space is continuous.
    pub fn is_continuous(&self) -> bool {
        matches!(self, ActionSpace::Continuous { .. })
    }
}

impl fmt::Display for ActionSpace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ActionSpace::Discrete(n) => write!(f, "Discrete({n})"),
            ActionSpace::Continuous { dim, low, high } => write!(f, "Box({low}, {high}, ({dim},))"),
        }
    }
}

/// One action at the runner's f64 boundary.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// An index into a discrete space.
    Discrete(usize),
    /// A point of a continuous space, one value per dimension.
    Continuous(Vec<f64>),
}

impl Action {
    /// The index of a discrete action.
    pub fn index(&self) -> Option<usize> {
        match self {
            Action::Discrete(a) => Some(*a),
            Action::Continuous(_) => None,
        }
    }

    /// The values of a continuous action.
    pub fn values(&self) -> Option<&[f64]> {
        match self {
            Action::Discrete(_) => None,
            Action::Continuous(v) => Some(v),
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Discrete(a) => write!(f, "{a}"),
            Action::Continuous(v) => write!(f, "{v:?}"),
        }
    }
}

/// An action of the wrong kind for its environment (a continuous action on CartPole, an index on Pendulum).
#[derive(Clone, Debug, PartialEq)]
pub struct ActionKindError {
    /// The environment's name.
    pub env: String,
    /// Its action space.
    pub space: ActionSpace,
}

impl fmt::Display for ActionKindError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let wanted = if self.space.is_continuous() { "a continuous action" } else { "an action index" };
        write!(f, "{} has action space {}: it takes {wanted}", self.env, self.space)
    }
}

impl std::error::Error for ActionKindError {}
