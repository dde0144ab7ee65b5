#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| mfrbp_fuzz::read_ngsim(data));
