//! The core's error types: [`Error`] for every way a caller's input can be wrong, and [`EnvError`] for an
//! environment refusing a call (which [`Error`] can carry).

/// What was wrong with a call into the core. Small and `Copy`, so it costs nothing on the happy path.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Error {
    /// A probability-like channel parameter outside its range, e.g. depolarize p ∉ [0, 3/4].
    ProbabilityOutOfRange {
        /// Which parameter ("p", "gamma", "px", …).
        name: &'static str,
        /// The value passed.
        value: f64,
        /// The largest allowed value (the smallest is 0).
        max: f64,
    },
    /// A qubit index not below the number of qubits.
    QubitOutOfRange {
        /// The index passed.
        qubit: usize,
        /// The number of qubits of the state or circuit.
        qubits: usize,
    },
    /// A two-qubit gate named the same qubit twice.
    RepeatedQubit {
        /// The repeated index.
        qubit: usize,
    },
    /// A fixed-capacity container is full.
    CapacityExceeded {
        /// Its capacity.
        capacity: usize,
    },
    /// Amplitudes whose norm is zero, not finite, or (for `from_amplitudes`) not 1.
    NotNormalisable,
    /// A slice had the wrong length.
    LengthMismatch {
        /// Length passed.
        got: usize,
        /// Length expected.
        expected: usize,
    },
    /// A parameter or input index beyond the parameter or input vector.
    IndexOutOfRange {
        /// The index.
        index: usize,
        /// The length of the vector it indexes.
        len: usize,
    },
    /// A value that must be finite (angle, observation, reward) was NaN or infinite.
    NonFinite,
    /// A Pauli string that does not parse, e.g. "Q0" or "Z" without an index.
    InvalidPauliString,
    /// A channel used where it cannot be: a two-qubit channel as per-moment noise, or a trajectory of a
    /// non-Pauli channel asked for a gradient.
    UnsupportedChannel,
    /// A gate kind a method cannot build from its kind and angle alone: a general unitary (`U`) passed to
    /// [`Circuit::append`](crate::Circuit::append), which has no matrix to give it.
    UnsupportedGate {
        /// The gate kind passed, by name (`"U"`).
        gate: &'static str,
    },
    /// A hyperparameter outside the values that make sense, e.g. Adam's ε ≤ 0 or a negative learning rate.
    InvalidHyperparameter {
        /// Which one ("epsilon", "learning_rate", …).
        name: &'static str,
        /// The value passed.
        value: f64,
        /// What is allowed, in words ("> 0", "finite and ≥ 0").
        allowed: &'static str,
    },
    /// A sample of more items than a buffer holds.
    NotEnoughSamples {
        /// Items asked for.
        requested: usize,
        /// Items held.
        available: usize,
    },
    /// A count that must be positive (shots, trajectories, batch size) was zero.
    ZeroCount,
    /// The environment refused a call.
    Env(EnvError),
    /// A backward pass with no forward pass to differentiate (none yet, or its state was consumed).
    NoForwardPass,
    /// An operation needs more qubits than the state has (or a word of masks can hold).
    TooManyQubits {
        /// Qubits asked for.
        qubits: usize,
        /// The most allowed.
        max: usize,
    },
    /// A noisy exact or shot estimate of a model compiled without a density matrix (a statevector-only VQC,
    /// too big for one): only noiseless exact and trajectory estimates run there.
    NoDensityMatrix {
        /// The model's qubits.
        qubits: usize,
    },
    /// Vector instructions this CPU cannot run were asked for (`fast::isa::select`).
    UnsupportedIsa {
        /// The path asked for ("avx512", …).
        isa: &'static str,
        /// The widest path this CPU runs.
        best: &'static str,
    },
}

impl core::fmt::Display for Error {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Error::ProbabilityOutOfRange { name, value, max } => {
                write!(f, "{name} = {value} is outside the allowed range [0, {max}]")
            }
            Error::QubitOutOfRange { qubit, qubits } => {
                write!(f, "qubit {qubit} does not exist: allowed are 0..{qubits}")
            }
            Error::RepeatedQubit { qubit } => write!(f, "qubit {qubit} is named twice in one gate"),
            Error::CapacityExceeded { capacity } => write!(f, "capacity {capacity} exceeded"),
            Error::NotNormalisable => write!(f, "amplitudes are not normalised (norm must be 1 and finite)"),
            Error::LengthMismatch { got, expected } => {
                write!(f, "length {got} given where {expected} is required")
            }
            Error::IndexOutOfRange { index, len } => {
                write!(f, "index {index} out of range 0..{len}")
            }
            Error::NonFinite => write!(f, "a value is NaN or infinite"),
            Error::InvalidPauliString => {
                write!(f, "invalid Pauli string: expected letters X, Y, Z each followed by a qubit index, e.g. Z0Z1")
            }
            Error::UnsupportedChannel => write!(f, "channel not supported here"),
            Error::UnsupportedGate { gate } => write!(
                f,
                "gate {gate} cannot be appended by kind: append takes Rx, Ry, Rz, H, X, Y, Z, S, Cz, Cnot or \
                 CPhase; a general unitary goes through append_unitary with its matrix"
            ),
            Error::InvalidHyperparameter { name, value, allowed } => {
                write!(f, "{name} = {value} is not allowed: {name} must be {allowed}")
            }
            Error::NotEnoughSamples { requested, available } => {
                write!(f, "asked for {requested} samples but only {available} are held")
            }
            Error::ZeroCount => write!(f, "a count must be at least 1"),
            Error::Env(e) => write!(f, "environment: {e:?}"),
            Error::TooManyQubits { qubits, max } => {
                write!(f, "{qubits} qubits requested, at most {max} allowed")
            }
            Error::NoForwardPass => write!(f, "backward pass without a forward pass: run forward first"),
            Error::NoDensityMatrix { qubits } => write!(
                f,
                "a {qubits}-qubit model has no density matrix (statevector only): under noise use the estimator \
                 trajectories:R; exact and shots:S run there only without noise (exact) or not at all (shots)"
            ),
            Error::UnsupportedIsa { isa, best } => write!(
                f,
                "this CPU cannot run the {isa} kernels: the widest it runs is {best} (paths, narrowest first: \
                 baseline, avx2, avx512)"
            ),
        }
    }
}

/// Why an environment refused a call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EnvError {
    /// The action index is not below [`Environment::action_count`](crate::env::Environment::action_count).
    InvalidAction {
        /// The action that was passed.
        action: usize,
        /// The number of actions the environment has.
        count: usize,
    },
    /// The observation buffer's length is not [`Environment::observation_len`](crate::env::Environment::observation_len).
    ObservationLength {
        /// The buffer length passed.
        got: usize,
        /// The length the environment writes.
        expected: usize,
    },
    /// `step` was called after the episode ended, before `reset`.
    EpisodeOver,
    /// A continuous action's length is not the environment's action dimension.
    ActionLength {
        /// The length passed.
        got: usize,
        /// The environment's action dimension.
        expected: usize,
    },
    /// A continuous action holds a NaN or an infinity.
    NonFiniteAction,
}

/// Results of the core.
pub type Result<T> = core::result::Result<T, Error>;

/// Checks `0 ≤ value ≤ max` (NaN fails).
pub(crate) fn check_probability(name: &'static str, value: f64, max: f64) -> Result<()> {
    if (0.0..=max).contains(&value) {
        Ok(())
    } else {
        Err(Error::ProbabilityOutOfRange { name, value, max })
    }
}

impl From<EnvError> for Error {
    fn from(e: EnvError) -> Self {
        Error::Env(e)
    }
}

/// Writes `e`'s Display line into `buf` (the core has no `format!`), for tests of the messages.
#[cfg(test)]
pub(crate) fn display<'a>(buf: &'a mut [u8], e: &Error) -> &'a str {
    struct W<'b>(&'b mut [u8], usize);
    impl core::fmt::Write for W<'_> {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            let end = self.1 + s.len();
            self.0.get_mut(self.1..end).ok_or(core::fmt::Error)?.copy_from_slice(s.as_bytes());
            self.1 = end;
            Ok(())
        }
    }
    let mut w = W(&mut *buf, 0);
    core::fmt::write(&mut w, format_args!("{e}")).expect("the message fits the buffer");
    let n = w.1;
    core::str::from_utf8(&buf[..n]).expect("Display writes UTF-8")
}
