//! `hawk`: the command-line launcher (the commands live in [`hawk_launcher`]). Exit codes: 0
//! success, 1 mission failed, 2 bad input, 3 runtime failure.

fn main() -> std::process::ExitCode {
    hawk_launcher::cli::main()
}
