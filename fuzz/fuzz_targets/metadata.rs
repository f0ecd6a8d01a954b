//! Fuzz target: `sslf_container::fuzzing::parse_metadata`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sslf_container::fuzzing::parse_metadata(data));
