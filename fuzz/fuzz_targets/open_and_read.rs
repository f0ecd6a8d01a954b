//! Fuzz target: `sslf_container::fuzzing::open_and_read`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sslf_container::fuzzing::open_and_read(data));
