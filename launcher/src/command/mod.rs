//! The `hawk` commands, each beside its flags: [`run`] is `hawk run`, [`view`] is `hawk view`
//! (a Rerun recording of a run folder), [`world`] is `hawk world` (the world of a run over zenoh); [`play`] holds the flags `hawk run` and `hawk world`
//! share. [`crate::cli`] parses the command line into one of
//! them and maps its outcome to the exit code.

pub mod play;
pub mod run;
pub mod view;
pub mod world;
