//! The experiment configuration parser (TOML, validation, `[quick]` overrides) on arbitrary text.
#![no_main]

use pmcts_experiment::ExperimentConfig;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        for quick in [false, true] {
            let _ = ExperimentConfig::from_toml(text, "<fuzz input>", quick);
        }
    }
});
