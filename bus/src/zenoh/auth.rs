//! The run's key: who may join a run over zenoh and whose frames are believed.
//!
//! zenoh's router admits any session that reaches it, and any session may publish on any key.
//! So with a key every frame hawk publishes carries a tag, HMAC-SHA-256 (RFC 2104) truncated
//! to 128 bits, over the frame's key expression and its bytes, under a key derived from the
//! run's key and the run's id ([`Seal`]). A frame whose tag does not verify is rejected and
//! counted (`unauthenticated`), never decoded. Binding the key expression keeps a frame from
//! being moved to another key (a kill of agent 3 replayed as agent 4's); binding the run id
//! keeps one run's frames out of another played with the same key. A frame replayed within
//! its run is one the transport already judges: an older tick, a report already taken.
//!
//! Joining ([`super::join()`]) is a challenge and a proof both ways: the world hands an asking
//! agent a fresh challenge, the agent proves the key over it and its whole request, and the
//! world's answer proves the key over the agent's nonce — a stranger can neither take a UAV's
//! place, nor replay an old join, nor answer an agent in the world's stead.
//!
//! Chosen over zenoh's own user/password authentication and TLS: those refuse a stranger's
//! session at the handshake, where hawk cannot count it nor tell an agent with a wrong key
//! why, and TLS would add rustls and its crates to the build; a stranger on an open router
//! can still read frames (the radio is not secret), but not inject one.

use hmac::{Hmac, Mac};
use sha2::Sha256;
use std::fmt;
use std::path::Path;

type HmacSha256 = Hmac<Sha256>;

/// Bytes of the tag each sealed frame ends with.
pub const TAG_LEN: usize = 16;
/// The fewest bytes a key may have.
pub const MIN_KEY_LEN: usize = 16;
/// The environment variable `hawk world` and `hawk agent` read a key from when no
/// `--key-file` is given.
pub const KEY_ENV: &str = "HAWK_RUN_KEY";

/// A run's shared secret.
#[derive(Clone, PartialEq, Eq)]
pub struct RunKey(Vec<u8>);

/// Why a key was refused.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The key file could not be read.
    #[error("{path}: cannot read the key file: {source}")]
    Unreadable {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The operating system's random generator failed.
    #[error("no key could be made: the system's random generator failed ({0})")]
    NoRandom(String),
    /// Too few bytes to be a secret.
    #[error("{from}: a key needs at least {MIN_KEY_LEN} bytes (not counting surrounding white space), this one has {len}; make one with: head -c 32 /dev/urandom | base64 > run.key")]
    TooShort {
        /// The file or variable it came from.
        from: String,
        /// Its length.
        len: usize,
    },
}

impl RunKey {
    /// The key in `bytes` (white space around it, such as a file's last newline, is not part
    /// of it); `from` names where it came from in an error.
    pub fn from_bytes(bytes: &[u8], from: &str) -> Result<RunKey, KeyError> {
        let trimmed = bytes.trim_ascii();
        if trimmed.len() < MIN_KEY_LEN {
            return Err(KeyError::TooShort {
                from: from.to_owned(),
                len: trimmed.len(),
            });
        }
        Ok(RunKey(trimmed.to_vec()))
    }

    /// The key in the file at `path`.
    pub fn read(path: &Path) -> Result<RunKey, KeyError> {
        let bytes = std::fs::read(path).map_err(|source| KeyError::Unreadable {
            path: path.display().to_string(),
            source,
        })?;
        RunKey::from_bytes(&bytes, &path.display().to_string())
    }

    /// A new key of 32 bytes from the operating system's generator, written as 64 hex
    /// digits: what a launcher makes for a run whose processes it starts itself.
    pub fn fresh() -> Result<RunKey, KeyError> {
        let mut bytes = [0u8; 32];
        getrandom::fill(&mut bytes).map_err(|e| KeyError::NoRandom(e.to_string()))?;
        Ok(RunKey(hex::encode(bytes).into_bytes()))
    }

    /// The key as the variable [`KEY_ENV`] and its value, for a process this one starts.
    pub fn env_var(&self) -> (std::ffi::OsString, std::ffi::OsString) {
        use std::os::unix::ffi::OsStringExt;
        (KEY_ENV.into(), std::ffi::OsString::from_vec(self.0.clone()))
    }

    /// The key in `--key-file` if given, else in [`KEY_ENV`] if set, else none.
    pub fn given(file: Option<&Path>) -> Result<Option<RunKey>, KeyError> {
        match (file, std::env::var_os(KEY_ENV)) {
            (Some(path), _) => RunKey::read(path).map(Some),
            (None, Some(value)) => RunKey::from_bytes(value.as_encoded_bytes(), KEY_ENV).map(Some),
            (None, None) => Ok(None),
        }
    }

    fn mac(&self) -> HmacSha256 {
        // HMAC takes a key of any length.
        HmacSha256::new_from_slice(&self.0).expect("HMAC accepts any key length")
    }

    /// The MAC of this key over `label` and `parts`, each length-prefixed.
    fn over(&self, label: &str, parts: &[&[u8]]) -> HmacSha256 {
        let mut mac = self.mac();
        absorb(&mut mac, label.as_bytes());
        for part in parts {
            absorb(&mut mac, part);
        }
        mac
    }

    /// A proof of this key over `parts` under `label` (hex): what the join's messages carry.
    pub(crate) fn prove(&self, label: &str, parts: &[&[u8]]) -> String {
        hex::encode(self.over(label, parts).finalize().into_bytes())
    }

    /// Whether `proof` is this key's over `parts` under `label` (compared in constant time).
    pub(crate) fn verifies(&self, proof: &str, label: &str, parts: &[&[u8]]) -> bool {
        hex::decode(proof).is_ok_and(|tag| self.over(label, parts).verify_slice(&tag).is_ok())
    }
}

impl fmt::Debug for RunKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "RunKey({} bytes)", self.0.len())
    }
}

/// Feeds one length-prefixed part: no two different part lists give the same input.
fn absorb(mac: &mut HmacSha256, part: &[u8]) {
    mac.update(&(part.len() as u64).to_le_bytes());
    mac.update(part);
}

/// The frames' seal of one run: a MAC keyed by HMAC(run key, run id), ready to be cloned for
/// each frame (cloning keeps the padded key's two hashed blocks: a frame costs its own bytes).
#[derive(Clone)]
pub struct Seal {
    keyed: HmacSha256,
}

impl Seal {
    /// The seal of run `run` under `key`.
    pub fn for_run(key: &RunKey, run: &str) -> Seal {
        let mut derive = key.mac();
        absorb(&mut derive, b"hawk frames");
        absorb(&mut derive, run.as_bytes());
        let run_key = derive.finalize().into_bytes();
        Seal {
            keyed: HmacSha256::new_from_slice(&run_key).expect("HMAC accepts any key length"),
        }
    }

    fn tag(&self, topic: &str, body: &[u8]) -> HmacSha256 {
        let mut mac = self.keyed.clone();
        absorb(&mut mac, topic.as_bytes());
        mac.update(body);
        mac
    }

    /// Appends the tag of `frame` published on `topic`.
    pub fn sign(&self, topic: &str, frame: &mut Vec<u8>) {
        let tag = self.tag(topic, frame).finalize().into_bytes();
        frame.extend_from_slice(&tag[..TAG_LEN]);
    }

    /// The frame inside `sealed` heard on `topic`, if its tag verifies.
    pub fn open<'a>(&self, topic: &str, sealed: &'a [u8]) -> Option<&'a [u8]> {
        let split = sealed.len().checked_sub(TAG_LEN)?;
        let (body, tag) = sealed.split_at(split);
        self.tag(topic, body).verify_truncated_left(tag).ok()?;
        Some(body)
    }
}

/// What a side of a run does with its frames: seal and check them (a run with a key), or
/// neither (a run on loopback without one).
#[derive(Clone, Default)]
pub(crate) struct Sealing(Option<Seal>);

impl Sealing {
    pub(crate) fn new(key: Option<&RunKey>, run: &str) -> Sealing {
        Sealing(key.map(|k| Seal::for_run(k, run)))
    }

    /// The last chunk of the presence token of the agent that joined with `nonce`, for
    /// `topic` (its id's): with the run's key, a tag of the key over both, so that a stranger,
    /// who sees every token on the router but has no key, cannot declare one before the agent
    /// does (a copy of one already declared changes nothing: zenoh holds a key's token while
    /// any session declares it); without a key the nonce, so that no token of another process
    /// for the same id counts.
    pub(crate) fn presence_tag(&self, topic: &str, nonce: &str) -> String {
        match &self.0 {
            Some(seal) => {
                let tag = seal.tag(topic, nonce.as_bytes()).finalize().into_bytes();
                hex::encode(&tag[..TAG_LEN])
            }
            None => nonce.to_owned(),
        }
    }

    /// `frame` as published on `topic`: tagged if the run has a key.
    pub(crate) fn sign(&self, topic: &str, frame: &mut Vec<u8>) {
        if let Some(seal) = &self.0 {
            seal.sign(topic, frame);
        }
    }

    /// The frame inside what was heard on `topic`, or None: a tag that does not verify.
    pub(crate) fn open<'a>(&self, topic: &str, heard: &'a [u8]) -> Option<&'a [u8]> {
        match &self.0 {
            Some(seal) => seal.open(topic, heard),
            None => Some(heard),
        }
    }
}

/// A fresh random nonce (hex, 128 bits): the join's challenges and the agents' nonces.
pub(crate) fn nonce() -> String {
    let mut bytes = [0u8; 16];
    // The OS's generator fails only on a broken system; a nonce of zeros is still unique
    // enough to make the join fail closed (its proof would not match a second use).
    let _ = getrandom::fill(&mut bytes);
    hex::encode(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(text: &str) -> RunKey {
        RunKey::from_bytes(text.as_bytes(), "test").unwrap()
    }

    #[test]
    fn a_sealed_frame_opens_only_with_its_key_its_run_and_its_topic() {
        let seal = Seal::for_run(&key("0123456789abcdef-one"), "run-a");
        let mut frame = b"a peer message".to_vec();
        seal.sign("hawk/run-a/radio/3", &mut frame);
        assert_eq!(frame.len(), 14 + TAG_LEN);
        assert_eq!(
            seal.open("hawk/run-a/radio/3", &frame),
            Some(&b"a peer message"[..])
        );
        assert_eq!(seal.open("hawk/run-a/radio/4", &frame), None, "moved");
        let other_key = Seal::for_run(&key("0123456789abcdef-two"), "run-a");
        assert_eq!(other_key.open("hawk/run-a/radio/3", &frame), None);
        let other_run = Seal::for_run(&key("0123456789abcdef-one"), "run-b");
        assert_eq!(other_run.open("hawk/run-a/radio/3", &frame), None);
        for i in 0..frame.len() {
            let mut bad = frame.clone();
            bad[i] ^= 1;
            assert_eq!(seal.open("hawk/run-a/radio/3", &bad), None, "byte {i}");
        }
        assert_eq!(seal.open("t", &frame[..TAG_LEN - 1]), None, "too short");
        let mut empty = Vec::new();
        seal.sign("hawk/run-a/end", &mut empty);
        assert_eq!(seal.open("hawk/run-a/end", &empty), Some(&[][..]));
    }

    #[test]
    fn a_presence_tag_is_bound_to_the_key_the_run_the_id_and_the_join() {
        let k = key("0123456789abcdef-one");
        let tag = |k: Option<&RunKey>, run: &str, topic: &str, nonce: &str| {
            Sealing::new(k, run).presence_tag(topic, nonce)
        };
        let t = tag(Some(&k), "r", "hawk/r/alive/agent/3", "n1");
        assert_eq!(t.len(), 2 * TAG_LEN);
        assert!(t.bytes().all(|b| b.is_ascii_hexdigit()), "{t}");
        assert_eq!(t, tag(Some(&k), "r", "hawk/r/alive/agent/3", "n1"));
        let other_key = key("0123456789abcdef-two");
        for (why, other) in [
            (
                "key",
                tag(Some(&other_key), "r", "hawk/r/alive/agent/3", "n1"),
            ),
            ("run", tag(Some(&k), "s", "hawk/r/alive/agent/3", "n1")),
            ("id", tag(Some(&k), "r", "hawk/r/alive/agent/4", "n1")),
            ("join", tag(Some(&k), "r", "hawk/r/alive/agent/3", "n2")),
        ] {
            assert_ne!(t, other, "another {why}, the same tag");
        }
        assert_eq!(tag(None, "r", "hawk/r/alive/agent/3", "n1"), "n1");
    }

    #[test]
    fn keys_are_trimmed_and_must_be_long_enough() {
        assert_eq!(
            RunKey::from_bytes(b"  0123456789abcdef\n", "f").unwrap(),
            key("0123456789abcdef")
        );
        let err = RunKey::from_bytes(b"short\n", "run.key").unwrap_err();
        assert!(err
            .to_string()
            .starts_with("run.key: a key needs at least 16 bytes"));
        let err = RunKey::read(Path::new("/nonexistent/run.key")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/run.key"), "{err}");
        assert_eq!(format!("{:?}", key("0123456789abcdef")), "RunKey(16 bytes)");
    }

    #[test]
    fn proofs_bind_every_part() {
        let k = key("0123456789abcdef");
        let p = k.prove("join", &[b"ab", b"c"]);
        assert!(k.verifies(&p, "join", &[b"ab", b"c"]));
        assert!(
            !k.verifies(&p, "join", &[b"a", b"bc"]),
            "parts are delimited"
        );
        assert!(!k.verifies(&p, "setup", &[b"ab", b"c"]));
        assert!(!key("0123456789abcdeX").verifies(&p, "join", &[b"ab", b"c"]));
        assert!(!k.verifies("not hex", "join", &[b"ab", b"c"]));
        assert_ne!(nonce(), nonce());
    }
}
