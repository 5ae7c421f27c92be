//! `own-method`: the whole `hawk` command line, knowing one method more than hawk does.
//!
//! ```text
//! cargo run --release -p hawk-own-method -- methods
//! cargo run --release -p hawk-own-method -- run configs/paper-4.1.toml --safety closing-speed-cbf
//! cargo run --release -p hawk-own-method -- compare configs/paper-4.1.toml \
//!     --methods proposed,closing-speed-cbf --seeds 20
//! ```

mod closing_speed;

use hawk_agent::safety::methods::Method;

fn main() -> std::process::ExitCode {
    hawk_launcher::cli::main_with(vec![Method::new(
        "closing-speed-cbf",
        "example: distance CBF whose radius grows by 1 s of closing speed",
        closing_speed::ClosingSpeedCbf,
    )])
}
