//! The golden digest: the SHA-256 of `agents.csv` and `world.csv` of the paper's two scenarios
//! at their demo seeds, played in-process and multi-process. A change that alters one byte of
//! either recording fails here.
//!
//! Re-minting is for a change that means to alter the simulation, never for a refactor:
//! `HAWK_MINT_GOLDEN=1 cargo test --test it golden` rewrites `tests/golden/digests.txt`,
//! and the commit that carries the new file says in its message why the bytes changed.

use crate::common;

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const SCENARIOS: [&str; 2] = ["paper-4.1", "paper-4.2"];
const FILES: [&str; 2] = ["agents.csv", "world.csv"];

fn digests_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/digests.txt")
}

/// `scenario file -> sha256 hex`, from the digests file's `NAME FILE HEX` lines.
fn expected() -> BTreeMap<(String, String), String> {
    let text = std::fs::read_to_string(digests_file()).expect("read tests/golden/digests.txt");
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(f.len(), 3, "malformed digest line {l:?}");
            ((f[0].to_owned(), f[1].to_owned()), f[2].to_owned())
        })
        .collect()
}

fn sha256_hex(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The digest of each recording of `scenario` at its own seed, from its shared run
/// ([`common::paper_run`]).
fn digests(scenario: &str, in_process: bool) -> BTreeMap<String, String> {
    let run = common::paper_run(scenario, in_process);
    FILES
        .iter()
        .map(|f| ((*f).to_owned(), sha256_hex(&run.dir.join(f))))
        .collect()
}

#[test]
fn paper_recordings_match_the_golden_digest_in_both_modes() {
    if std::env::var_os("HAWK_MINT_GOLDEN").is_some() {
        let mut text = String::from(
            "# SHA-256 of the recordings of the paper's scenarios at their demo seeds (tests/it/golden.rs).\n\
             # Re-minted only by a commit whose message says why the simulation changed.\n",
        );
        for s in SCENARIOS {
            for (file, hex) in digests(s, true) {
                text.push_str(&format!("{s} {file} {hex}\n"));
            }
        }
        std::fs::create_dir_all(digests_file().parent().unwrap()).unwrap();
        std::fs::write(digests_file(), text).unwrap();
    }
    let want = expected();
    for s in SCENARIOS {
        for in_process in [true, false] {
            for (file, hex) in digests(s, in_process) {
                let key = (s.to_owned(), file.clone());
                let mode = if in_process {
                    "in-process"
                } else {
                    "multi-process"
                };
                assert_eq!(
                    want.get(&key),
                    Some(&hex),
                    "{s} {file} ({mode}) differs from tests/golden/digests.txt"
                );
            }
            common::paper_run_read(s, in_process);
        }
    }
}
