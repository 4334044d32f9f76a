//! The benchmark file readers (`mtsp solve FILE.tsp|FILE.txt`): every input goes through the
//! TSPLIB, He & Hao and certificate parsers, and a parsed instance becomes a problem the way the
//! CLI makes one.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mtsp::instances::{hehao, tsplib, MAX_SALESMEN};

fuzz_target!(|data: &[u8]| {
    // The CLI reads files as UTF-8 text and refuses anything else before parsing.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = hehao::parse_certificate(text);
    for instance in [tsplib::parse(text), hehao::parse(text)]
        .into_iter()
        .flatten()
    {
        // The CLI's count: the file's, or `--agents 3` as README's example gives it.
        let salesmen = instance.salesmen.unwrap_or(3);
        // ATT distances are a full table over salesmen + tasks: keep it small enough for
        // thousands of runs a second; past the cap the refusal is what is under test.
        if instance.points.len() + salesmen <= 300 || salesmen > MAX_SALESMEN {
            let _ = instance.to_problem(salesmen);
        }
    }
});
