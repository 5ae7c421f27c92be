//! `cargo fuzz run decode`: every message kind's decoder and `split_frame` on arbitrary bytes
//! (see `hawk_fuzz::decode_all`). Built without the `libfuzzer` feature it is a replay tool:
//! `cargo run --no-default-features -- FILE…` runs each file (e.g. a crash artifact) once.
#![cfg_attr(feature = "libfuzzer", no_main)]

#[cfg(feature = "libfuzzer")]
libfuzzer_sys::fuzz_target!(|data: &[u8]| hawk_fuzz::decode_all(data));

#[cfg(not(feature = "libfuzzer"))]
fn main() {
    let mut n = 0;
    for path in std::env::args_os().skip(1) {
        let data = std::fs::read(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        hawk_fuzz::decode_all(&data);
        n += 1;
    }
    println!("decode: {n} input(s), no decoder panic");
}
