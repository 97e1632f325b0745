//! The error of a request's value that cannot be used (a leaf: the parsers of every module
//! give it).

/// A value of a request that cannot be used, and why: the message names the value (a flag's
/// parser gives it to clap, which prints it after the flag).
#[derive(Clone, Debug, PartialEq)]
pub struct ValueError(pub String);

impl std::fmt::Display for ValueError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ValueError {}

impl ValueError {
    /// Does the message contain `s`?
    pub fn contains(&self, s: &str) -> bool {
        self.0.contains(s)
    }
}
