//! The safety method a scenario runs, by name. What a name runs — the paper's method, one of
//! its baselines, hawk's own or a user's — lives in the agent's method registry
//! (`hawk_agent::safety::methods`); the model only carries the name, so that a method added
//! outside hawk's crates needs no change here.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

/// The longest method name (bytes): the name is kept inline, so a method stays `Copy`.
pub const MAX_NAME: usize = 63;

/// A safety method's name: 1–63 bytes of ASCII letters, digits and `-` `_` `.` `:` (a Python
/// layer is named `py:module:callable`). Whether a name is *known* is the registry's to say.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct SafetyMethod {
    len: u8,
    bytes: [u8; MAX_NAME],
}

/// A name that cannot be a method's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadName {
    /// The empty string.
    #[error("a safety method's name cannot be empty")]
    Empty,
    /// Longer than [`MAX_NAME`].
    #[error("safety method `{0}` is longer than {MAX_NAME} bytes")]
    TooLong(String),
    /// A character outside ASCII letters, digits and `-` `_` `.` `:`.
    #[error("safety method `{0}`: a name has only ASCII letters, digits and - _ . :")]
    Character(String),
}

const fn allowed(b: u8) -> bool {
    b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b':')
}

impl SafetyMethod {
    /// The paper's velocity-obstacle CBF, its worst case priced as the printed (54) prices it.
    pub const PROPOSED: SafetyMethod = SafetyMethod::of("proposed");
    /// No threat layer.
    pub const NONE: SafetyMethod = SafetyMethod::of("none");
    /// The artificial potential field baseline.
    pub const APF: SafetyMethod = SafetyMethod::of("apf");
    /// The distance CBF baseline.
    pub const DISTANCE_CBF: SafetyMethod = SafetyMethod::of("distance-cbf");
    /// The VO-CBF without the threat-acceleration term (ablation).
    pub const VO_CBF_NOTHREAT: SafetyMethod = SafetyMethod::of("vo-cbf-nothreat");
    /// The other reading of (48)'s worst case: priced at every state.
    pub const VO_CBF_ROBUST: SafetyMethod = SafetyMethod::of("vo-cbf-robust");
    /// hawk's VO-CBF whose threat term counts a threat only while it can reach within T_h.
    pub const VO_CBF_HORIZON: SafetyMethod = SafetyMethod::of("vo-cbf-horizon");
    /// hawk's multi-threat VO-CBF.
    pub const VO_CBF_MULTI: SafetyMethod = SafetyMethod::of("vo-cbf-multi");

    /// The method named `name`, checked at compile time when used in a constant; panics on a
    /// name [`SafetyMethod::new`] refuses.
    pub const fn of(name: &str) -> SafetyMethod {
        let b = name.as_bytes();
        assert!(
            !b.is_empty() && b.len() <= MAX_NAME,
            "a method name has 1 to 63 bytes"
        );
        let mut bytes = [0u8; MAX_NAME];
        let mut i = 0;
        while i < b.len() {
            assert!(allowed(b[i]), "a method name has only [A-Za-z0-9-_.:]");
            bytes[i] = b[i];
            i += 1;
        }
        SafetyMethod {
            len: b.len() as u8,
            bytes,
        }
    }

    /// The method named `name`, if it can be a name at all.
    pub fn new(name: &str) -> Result<SafetyMethod, BadName> {
        if name.is_empty() {
            return Err(BadName::Empty);
        }
        if name.len() > MAX_NAME {
            return Err(BadName::TooLong(name.to_owned()));
        }
        if !name.bytes().all(allowed) {
            return Err(BadName::Character(name.to_owned()));
        }
        Ok(SafetyMethod::of(name))
    }

    /// The method's name in a scenario's `safety` key and for `--safety`.
    pub fn name(&self) -> &str {
        // Only ever built from a &str of allowed ASCII bytes.
        std::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("")
    }
}

impl Default for SafetyMethod {
    fn default() -> SafetyMethod {
        SafetyMethod::PROPOSED
    }
}

impl fmt::Display for SafetyMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Debug for SafetyMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "SafetyMethod({})", self.name())
    }
}

impl FromStr for SafetyMethod {
    type Err = BadName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SafetyMethod::new(s)
    }
}

impl Serialize for SafetyMethod {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for SafetyMethod {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = std::borrow::Cow::<'de, str>::deserialize(d)?;
        SafetyMethod::new(&s).map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_are_refused() {
        for n in [
            "proposed",
            "py:examples.cbf:layer",
            "a",
            &"x".repeat(MAX_NAME),
        ] {
            let m = SafetyMethod::new(n).unwrap();
            assert_eq!(m.name(), n);
            assert_eq!(m.to_string().parse::<SafetyMethod>().unwrap(), m);
        }
        assert_eq!(SafetyMethod::new(""), Err(BadName::Empty));
        assert!(matches!(
            SafetyMethod::new(&"x".repeat(MAX_NAME + 1)),
            Err(BadName::TooLong(_))
        ));
        assert!(matches!(
            SafetyMethod::new("two words"),
            Err(BadName::Character(_))
        ));
        assert_eq!(SafetyMethod::default(), SafetyMethod::PROPOSED);
        assert_ne!(
            SafetyMethod::PROPOSED,
            SafetyMethod::new("proposed2").unwrap()
        );
    }
}
