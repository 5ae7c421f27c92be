//! A build without the `zenoh` feature (the default): every command that needs the zenoh
//! transport refuses at once with exit 2 and one line naming the build that has it, before
//! touching the config or the output folder.
#![cfg(not(feature = "zenoh"))]

use std::process::Command;

#[test]
fn zenoh_commands_say_how_to_build_zenoh_in() {
    let out = std::env::temp_dir().join(format!("hawk-without-zenoh-{}", std::process::id()));
    let out = out.to_str().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper-4.1.toml");
    for (command, args) in [
        ("hawk world", vec!["world", config, "--out", out]),
        (
            "hawk agent",
            vec!["agent", "--connect", "tcp/127.0.0.1:7447", "--id", "0"],
        ),
        (
            "hawk run --transport zenoh",
            vec!["run", config, "--transport", "zenoh", "--out", out],
        ),
        (
            "hawk bench --transport zenoh",
            vec!["bench", "--quick", "--transport", "zenoh", "--out", out],
        ),
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_hawk"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{command}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{command}: {stderr}");
        assert!(
            stderr.starts_with(&format!("hawk: error: {command} needs the zenoh transport")),
            "{command}: {stderr}"
        );
        assert!(
            stderr.contains("cargo build --release -p hawk --features zenoh"),
            "{command}: {stderr}"
        );
        assert!(
            !std::path::Path::new(out).exists(),
            "{command} wrote {out} before refusing"
        );
    }
}
