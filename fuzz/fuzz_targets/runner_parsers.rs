//! The runner's parsers on arbitrary text: the spec strings of the CLI (estimator, placement, channel,
//! precision, environment name), train and sweep TOML, and checkpoint JSON. None panics; every refusal, as the
//! CLI prints it, is one line; every accepted spec prints (Display) to text that parses back to the same value,
//! and an accepted sweep config survives its own TOML round trip.
#![no_main]

use std::fmt::{Debug, Display};
use std::str::FromStr;

use decohere::checkpoint::Checkpoint;
use decohere::config::TrainConfig;
use decohere::envs::EnvSpec;
use decohere::error::CliError;
use decohere::spec::{ChannelKind, EstimatorSpec, Placement, Precision};
use decohere::sweep::config::SweepConfig;
use libfuzzer_sys::fuzz_target;

fn one_line(what: &str, input: &str, message: &str) {
    assert!(!message.is_empty() && !message.contains('\n'), "{what} {input:?}: message {message:?} is not one line");
}

fn spec<T>(what: &str, s: &str)
where
    T: FromStr + Display + PartialEq + Debug,
    CliError: From<T::Err>,
{
    match s.parse::<T>() {
        Ok(v) => {
            let text = v.to_string();
            match text.parse::<T>() {
                Ok(back) => assert_eq!(back, v, "{what} {s:?} printed as {text:?}, which parses to {back:?}"),
                Err(e) => panic!("{what} {s:?} printed as {text:?}, which is refused: {}", CliError::from(e)),
            }
        }
        // As the CLI prints it.
        Err(e) => one_line(what, s, &CliError::from(e).to_string()),
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(s) = std::str::from_utf8(data) else { return };
    spec::<EstimatorSpec>("estimator", s);
    spec::<Placement>("placement", s);
    spec::<ChannelKind>("channel", s);
    spec::<Precision>("precision", s);
    spec::<EnvSpec>("environment", s);
    if let Err(e) = TrainConfig::from_toml(s) {
        one_line("train config", s, &e.to_string());
    }
    match SweepConfig::from_toml(s) {
        Ok(c) => {
            let text = toml::to_string(&c).expect("an accepted sweep config encodes");
            assert_eq!(SweepConfig::from_toml(&text).as_ref(), Ok(&c), "sweep config {s:?} does not round-trip");
        }
        Err(e) => one_line("sweep config", s, &e.to_string()),
    }
    if let Err(e) = Checkpoint::parse(s) {
        one_line("checkpoint", s, &e.to_string());
    }
});
