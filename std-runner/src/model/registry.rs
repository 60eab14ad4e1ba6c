//! The model registry: the one list of model kinds the runner knows. [`models!`] turns it into
//! [`ModelKind`] (the `--model` axis and the `model` column of results), [`ModelSpec`] (a kind with its
//! shape, as configs write it), the checkpoint's [`ModelRecord`] and [`ParamsRecord`], and every dispatch
//! between them, once.
//!
//! The table itself is in `model/mod.rs`, beside the `mod` line of each kind's file, so registering a kind is
//! one edit there: write `model/<name>.rs` with its shape type implementing
//! [`ModelFamily`](super::ModelFamily) (see `mlp.rs`, the smaller) and [`ModelOps`](super::ModelOps) for its
//! core type, then add `pub mod <name>;` and one table line to `model/mod.rs`. Every algorithm can then learn
//! it: `--model <name>` works in `train`, `eval`, configs, checkpoints and sweeps.

use super::mlp::MlpSpec;
use super::vqc::VqcSpec;
use super::{ModelKind, ModelSpec};
use crate::bail;
use crate::error::{CliError, Result};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

/// Generates the kind, spec and record enums and their dispatch from `Variant(ShapeType) = "name"` entries.
macro_rules! models {
    ($($(#[$doc:meta])* $variant:ident($spec:ty) = $name:literal,)+) => {
        /// Which kind of model: the `--model` flag, the `model` column of results.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum ModelKind {
            $($(#[$doc])* $variant,)+
        }

        impl ModelKind {
            /// Every kind, in the order help texts list them.
            pub const ALL: &'static [ModelKind] = &[$(ModelKind::$variant,)+];

            /// The name used in flags, configs and results.
            pub fn name(self) -> &'static str {
                match self {
                    $(ModelKind::$variant => $name,)+
                }
            }

            /// Whether quantum noise and estimators apply: a sweep runs such a model over the whole noise grid,
            /// any other once, noiselessly, as the reference row.
            pub fn is_quantum(self) -> bool {
                match self {
                    $(ModelKind::$variant => <$spec as $crate::model::ModelFamily>::QUANTUM,)+
                }
            }
        }

        /// A model kind with its shape, as configs write it: `{kind = "vqc", layers = 5}`.
        #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(tag = "kind")]
        pub enum ModelSpec {
            $($(#[$doc])* #[serde(rename = $name)] $variant($spec),)+
        }

        impl ModelSpec {
            /// Which kind of model this is.
            pub fn kind(&self) -> ModelKind {
                match self {
                    $(ModelSpec::$variant(_) => ModelKind::$variant,)+
                }
            }

            /// The compiled model's parameter groups, in the optimiser's order.
            pub fn param_groups(&self) -> &'static [&'static str] {
                match self {
                    $(ModelSpec::$variant(_) => <$spec as $crate::model::ModelFamily>::GROUPS,)+
                }
            }

            /// The default shape of a kind.
            pub fn default_for(kind: ModelKind) -> Self {
                match kind {
                    $(ModelKind::$variant => ModelSpec::$variant(<$spec as $crate::model::ModelFamily>::default_shape()),)+
                }
            }

            /// Checks the shape against an observation length and output count.
            pub fn validate(&self, inputs: usize, outputs: usize) -> $crate::error::Result<()> {
                match self {
                    $(ModelSpec::$variant(s) => $crate::model::ModelFamily::validate(s, inputs, outputs),)+
                }
            }

            /// Applies the command line's model flags (refusing another kind's).
            pub fn apply_flags(&mut self, flags: &$crate::model::ModelFlags) -> $crate::error::Result<()> {
                match self {
                    $(ModelSpec::$variant(s) => $crate::model::ModelFamily::apply_flags(s, flags),)+
                }
            }

            /// Validates, compiles the model and hands it to `visitor`.
            pub fn build<V: $crate::model::ModelVisitor>(&self, ctx: &$crate::model::BuildContext<'_>, visitor: V) -> $crate::error::Result<V::Output> {
                self.validate(ctx.inputs, ctx.outputs)?;
                match self {
                    $(ModelSpec::$variant(s) => $crate::model::ModelFamily::build(s, ctx, visitor),)+
                }
            }

            /// The checkpoint's record of this shape and its parameters (the core's flat layout).
            pub fn record(&self, inputs: usize, outputs: usize, flat: &[f64]) -> $crate::error::Result<(ModelRecord, ParamsRecord)> {
                match self {
                    $(ModelSpec::$variant(s) => {
                        let r = $crate::model::ModelFamily::record(s, inputs, outputs)?;
                        let p = <$spec as $crate::model::ModelFamily>::params_record(&r, flat);
                        Ok((ModelRecord::$variant(r), ParamsRecord::$variant(p)))
                    })+
                }
            }
        }

        $(
            impl From<$spec> for ModelSpec {
                fn from(spec: $spec) -> Self {
                    ModelSpec::$variant(spec)
                }
            }
        )+

        /// A model's shape as a checkpoint stores it (`"model"`), tagged by `"kind"`.
        #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(tag = "kind")]
        pub enum ModelRecord {
            $($(#[$doc])* #[serde(rename = $name)] $variant(<$spec as $crate::model::ModelFamily>::Record),)+
        }

        impl ModelRecord {
            /// The shape, observation length and output count the record describes.
            pub fn spec(&self) -> (ModelSpec, usize, usize) {
                match self {
                    $(ModelRecord::$variant(r) => {
                        let (s, i, o) = <$spec as $crate::model::ModelFamily>::from_record(r);
                        (ModelSpec::$variant(s), i, o)
                    })+
                }
            }

            /// The parameters in the core's flat layout, read as this kind's arrays and checked against them.
            pub fn flatten(&self, params: &ParamsRecord) -> $crate::error::Result<Vec<f64>> {
                // The record's kind decides how `params` reads, whichever variant untagged parsing matched.
                let value = serde_json::to_value(params).map_err(|e| $crate::error::CliError(format!("invalid checkpoint params: {e}")))?;
                let bad = |e: serde_json::Error| $crate::error::CliError(format!("checkpoint params do not match model kind: {e}"));
                match self {
                    $(ModelRecord::$variant(r) => {
                        let p: <$spec as $crate::model::ModelFamily>::Params = serde_json::from_value(value).map_err(bad)?;
                        <$spec as $crate::model::ModelFamily>::flatten(r, &p)
                    })+
                }
            }
        }

        /// A model's parameters in named, shaped arrays (`"params"`); which kind they are is the record's.
        #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(untagged)]
        pub enum ParamsRecord {
            $($(#[$doc])* $variant(<$spec as $crate::model::ModelFamily>::Params),)+
        }
    };
}
pub(crate) use models;

impl ModelKind {
    /// The names, comma-separated, for error messages.
    pub fn allowed() -> String {
        ModelKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = CliError;
    fn from_str(s: &str) -> Result<Self> {
        match ModelKind::ALL.iter().find(|k| k.name() == s) {
            Some(k) => Ok(*k),
            None => bail!("unknown model '{s}': allowed are {}", ModelKind::allowed()),
        }
    }
}

impl Serialize for ModelKind {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ModelKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        String::deserialize(d)?.parse().map_err(|e: CliError| serde::de::Error::custom(e.0))
    }
}

impl ModelSpec {
    /// Seed 003's VQC: 5 layers, tanh, default observables.
    pub fn vqc() -> Self {
        VqcSpec::default().into()
    }
    /// Seed 003's constrained baseline: one hidden layer of 13 tanh units.
    pub fn mlp() -> Self {
        MlpSpec::default().into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_list_the_allowed() {
        for &k in ModelKind::ALL {
            assert_eq!(k.name().parse::<ModelKind>().unwrap(), k);
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{k}\""));
            assert_eq!(ModelSpec::default_for(k).kind(), k);
        }
        assert_eq!(
            "cnn".parse::<ModelKind>().unwrap_err().0,
            "unknown model 'cnn': allowed are vqc, mlp, softmax-pqc, hqc"
        );
    }

    #[test]
    fn specs_read_as_configs_write_them_and_refuse_unknown_fields() {
        let s: ModelSpec = serde_json::from_str(r#"{"kind": "vqc", "layers": 3}"#).unwrap();
        assert_eq!(s, ModelSpec::Vqc(VqcSpec { layers: 3, ..VqcSpec::default() }));
        assert_eq!(serde_json::to_value(ModelSpec::mlp()).unwrap()["kind"], "mlp");
        let e = serde_json::from_str::<ModelSpec>(r#"{"kind": "mlp", "layers": 3}"#).unwrap_err();
        assert!(e.to_string().contains("layers"), "{e}");
    }
}
