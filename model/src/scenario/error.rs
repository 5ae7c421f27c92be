//! The one error type of scenario loading.

use std::fmt;

use thiserror::Error;

/// What went wrong, coarsely (the message says exactly what).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The text is not TOML.
    Syntax,
    /// TOML, but not the schema: wrong type, unknown key, missing key, unknown enum name.
    Schema,
    /// Well-typed but makes the model undefined (or is unreasonably large).
    Invalid,
    /// A `KEY=VALUE` override is malformed or names an unknown key.
    Override,
}

/// A scenario error: origin (file), dotted key, reason, and line/column when known.
///
/// Displayed as `origin:line:column: key `k`: reason` (without `line:column` when the key is
/// not in the text, e.g. a default value or an override).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{origin}{}: key `{key}`: {reason}", Loc(*.line_col))]
pub struct ScenarioError {
    /// What kind of error it is.
    pub kind: ErrorKind,
    /// The scenario's origin, e.g. the file path.
    pub origin: String,
    /// Dotted path of the offending key, e.g. `params.D_com` or `init.uav[2].speed`;
    /// `<document>` when the error is not inside any key.
    pub key: String,
    /// 1-based line and column in the origin's text.
    pub line_col: Option<(usize, usize)>,
    /// Why the value is refused, in words.
    pub reason: String,
}

struct Loc(Option<(usize, usize)>);

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some((l, c)) => write!(f, ":{l}:{c}"),
            None => Ok(()),
        }
    }
}

impl ScenarioError {
    pub(crate) fn new(
        kind: ErrorKind,
        origin: &str,
        key: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        ScenarioError {
            kind,
            origin: origin.to_string(),
            key: key.into(),
            line_col: None,
            reason: reason.into(),
        }
    }

    pub(crate) fn invalid(origin: &str, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Invalid, origin, key, reason)
    }
}
