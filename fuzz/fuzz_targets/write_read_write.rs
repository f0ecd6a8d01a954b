//! Fuzz target: `sslf_container::fuzzing::write_read_write`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sslf_container::fuzzing::write_read_write(data));
