//! How a VQC turns its expectations `⟨O_a⟩` into outputs.

/// How a [`Vqc`](crate::model::vqc::Vqc) turns the expectations `⟨O_a⟩` into its outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Readout {
    /// `Q_a = (⟨O_a⟩ + 1)/2 · w_a`, w initialised to 1: the Q-function of seed 003 and the TensorFlow Quantum
    /// DQN tutorial.
    #[default]
    Rescaled,
    /// `z_a = w_a · ⟨O_a⟩`, w initialised +1, −1, +1, … (the tutorial's `Alternating` layer): the action
    /// preferences of the softmax-PQC (Jerbi et al. 2021; the TensorFlow Quantum REINFORCE tutorial), whose
    /// policy is `softmax(β·z)`.
    Weighted,
    /// `⟨O_a⟩` unchanged and no w parameters: features for a dense head.
    Raw,
}

impl Readout {
    /// Whether the readout has one trainable weight per observable (a parameter group `w`).
    pub fn has_weights(self) -> bool {
        !matches!(self, Readout::Raw)
    }

    /// The initial `w_a` of observable `a`.
    pub fn initial_weight(self, a: usize) -> f64 {
        match self {
            Readout::Weighted if a % 2 == 1 => -1.0,
            _ => 1.0,
        }
    }

    /// The name used in configs and checkpoints.
    pub fn name(self) -> &'static str {
        match self {
            Readout::Rescaled => "rescaled",
            Readout::Weighted => "weighted",
            Readout::Raw => "raw",
        }
    }

    /// Parses a config name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "rescaled" => Some(Readout::Rescaled),
            "weighted" => Some(Readout::Weighted),
            "raw" => Some(Readout::Raw),
            _ => None,
        }
    }
}
