//! Parameter groups: ranges of a parameter vector that share a learning rate (CleanQRL's input scaling,
//! weights and output scaling).

/// A parameter group: a contiguous range of the parameter vector that shares a learning rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamGroup {
    /// Name for logs and checkpoints (`lambda`, `theta`, `w`, `weights`).
    pub name: &'static str,
    /// First index.
    pub start: usize,
    /// One past the last index.
    pub end: usize,
}
