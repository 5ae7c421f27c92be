//! The hawk launcher as a library, so the binary and integration tests share one code base.

pub mod output;
