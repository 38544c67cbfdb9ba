//! Decodes arbitrary bytes as every wire type (at the tiny insecure preset,
//! N = 16, so whole objects are a few hundred bytes): each decoder must
//! refuse the input or accept it and re-encode it to exactly the same bytes;
//! a panic anywhere is a bug. Each input is tried raw and, to reach the
//! bodies quickly, behind a valid header whose kind is chosen by byte 0.
#![no_main]

use flatcrypt::ckks::Params;
use flatcrypt::ckks::wire::fuzzing::{check_all_decoders, tiny_insecure_params};
use flatcrypt::ckks::wire::{MAGIC, VERSION};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn params() -> &'static Params {
    static P: OnceLock<Params> = OnceLock::new();
    P.get_or_init(tiny_insecure_params)
}

fn check(bytes: &[u8]) {
    if let Err(e) = check_all_decoders(params(), bytes) {
        panic!("{e}");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Some((&k, body)) = data.split_first() {
        let mut framed = MAGIC.to_vec();
        framed.extend_from_slice(&VERSION.to_le_bytes());
        framed.extend_from_slice(&[k % 9 + 1, 0]);
        framed.extend_from_slice(&params().fingerprint().to_le_bytes());
        framed.extend_from_slice(body);
        check(&framed);
    }
});
