//! The one request decoder (`mtsp::wire::decode`, behind both `POST /v1/jobs` and
//! `mtsp solve FILE`): any bytes give a validated `Problem` or a list of faults, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mtsp::wire::{decode, Caps};

fuzz_target!(|data: &[u8]| {
    let _ = decode(data, &Caps::default());
});
