//! The mission checkpoint decoder on arbitrary bytes: as a whole file (checksum first), and as a
//! body given its valid checksum, so that the decoder behind the checksum is reached too.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = pmcts_sim::mission::fuzz_checkpoint(data, false);
    let _ = pmcts_sim::mission::fuzz_checkpoint(data, true);
});
