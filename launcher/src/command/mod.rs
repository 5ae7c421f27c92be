//! The `hawk` commands, each beside its flags: [`run`] is `hawk run`. [`crate::cli`] parses
//! the command line into one of them and maps its outcome to the exit code.

pub mod run;
