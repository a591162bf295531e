#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gsl::fuzz_targets::ply(data));
