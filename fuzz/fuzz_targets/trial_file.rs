//! The trial-file reader on arbitrary bytes.
#![no_main]

use pmcts_experiment::TrialRecord;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = TrialRecord::from_json(data, std::path::Path::new("<fuzz input>"));
});
