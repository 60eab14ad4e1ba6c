//! The model flags of `decohere train`, one struct so that a model kind reads the ones that are its own
//! ([`ModelFamily::apply_flags`](super::ModelFamily::apply_flags)) and the command line stays model-agnostic.

use clap::Args;

/// Shape flags of every model kind; each kind applies its own and refuses the rest.
#[derive(Args, Debug, Clone, Default)]
pub struct ModelFlags {
    /// Layers of a quantum model (VQC, softmax-PQC, HQC).
    #[arg(long)]
    pub layers: Option<usize>,
    /// VQC input encoding: tanh, arctan, identity.
    #[arg(long)]
    pub encoding: Option<String>,
    /// VQC observables, one per action, comma-separated (e.g. Z0Z1,Z2Z3).
    #[arg(long, value_delimiter = ',')]
    pub observables: Option<Vec<String>>,
    /// softmax-PQC, HQC: divide the observation by these bounds before encoding, comma-separated (the TFQ
    /// tutorial's CartPole bounds: 2.4,2.5,0.21,2.5).
    #[arg(long, value_delimiter = ',')]
    pub bounds: Option<Vec<f64>>,
    /// MLP hidden widths, comma-separated (e.g. 13 or 9,4).
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<usize>>,
    /// MLP activation: tanh or relu.
    #[arg(long)]
    pub activation: Option<String>,
}

impl ModelFlags {
    /// The flags given, by name, for "… applies to another model" errors.
    pub fn given(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        let mut add = |set: bool, name| {
            if set {
                v.push(name)
            }
        };
        add(self.layers.is_some(), "--layers");
        add(self.encoding.is_some(), "--encoding");
        add(self.observables.is_some(), "--observables");
        add(self.bounds.is_some(), "--bounds");
        add(self.hidden.is_some(), "--hidden");
        add(self.activation.is_some(), "--activation");
        v
    }

    /// Fails naming the first given flag outside `own`, which belongs to another kind than `kind`.
    pub fn refuse_others(&self, kind: &str, own: &[&str]) -> crate::error::Result<()> {
        match self.given().into_iter().find(|f| !own.contains(f)) {
            Some(flag) => crate::bail!("{flag} does not apply to --model {kind}: its flags are {}", own.join(", ")),
            None => Ok(()),
        }
    }
}
