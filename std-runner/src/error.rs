//! The runner's one error type: a single line naming the bad value and what is allowed, exit status 2.

use std::fmt;

/// A user-facing failure. `Display` is the whole message the CLI prints.
#[derive(Debug, Clone, PartialEq)]
pub struct CliError(pub String);

impl CliError {
    /// An error with this message.
    pub fn new(msg: impl Into<String>) -> Self {
        CliError(msg.into())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&single_line(&self.0))
    }
}

/// `s` with control characters escaped (`\n`, `\r`, `\t`, `\u{…}`): messages quote the values they refuse,
/// and a value with a line break in it must not break the message into two lines.
pub fn single_line(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return s.into();
    }
    s.chars()
        .map(|c| match c {
            '\n' => "\\n".to_string(),
            '\r' => "\\r".to_string(),
            '\t' => "\\t".to_string(),
            c if c.is_control() => c.escape_unicode().to_string(),
            c => c.to_string(),
        })
        .collect::<String>()
        .into()
}

impl std::error::Error for CliError {}

impl From<decohere_core::Error> for CliError {
    fn from(e: decohere_core::Error) -> Self {
        CliError(e.to_string())
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError(format!("I/O error: {e}"))
    }
}

impl From<crate::envs::ActionKindError> for CliError {
    fn from(e: crate::envs::ActionKindError) -> Self {
        CliError(e.to_string())
    }
}

impl From<crate::envs::ParseEnvError> for CliError {
    fn from(e: crate::envs::ParseEnvError) -> Self {
        CliError(e.to_string())
    }
}

/// Results of the runner.
pub type Result<T> = std::result::Result<T, CliError>;

/// Returns early with a formatted [`CliError`].
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::CliError(format!($($arg)*)))
    };
}
