//! Decodes arbitrary bytes as every wire type (at the tiny insecure preset,
//! N = 16, so whole objects are a few hundred bytes): each decoder must
//! refuse the input or accept it and re-encode it to exactly the same bytes;
//! a panic anywhere is a bug.
#![no_main]

use flatcrypt::ckks::Params;
use flatcrypt::ckks::wire::fuzzing::{check_all_decoders, tiny_insecure_params};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn params() -> &'static Params {
    static P: OnceLock<Params> = OnceLock::new();
    P.get_or_init(tiny_insecure_params)
}

fuzz_target!(|data: &[u8]| {
    if let Err(e) = check_all_decoders(params(), data) {
        panic!("{e}");
    }
});
