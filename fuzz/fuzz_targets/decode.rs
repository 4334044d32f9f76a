//! The JSON decoder behind `mtsp solve FILE` (`mtsp::cli::load`): any bytes give a `Problem` or
//! an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mtsp::wire::ProblemDto;

fuzz_target!(|data: &[u8]| {
    if let Ok(dto) = ProblemDto::from_json(data) {
        let _ = dto.into_problem();
    }
});
