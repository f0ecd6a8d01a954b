//! Fuzz target: `sslf_io::fuzzing::bundle_out`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sslf_io::fuzzing::bundle_out(data));
