//! Fuzz target: `sslf_convert_probes::fuzzing::manifest`.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| sslf_convert_probes::fuzzing::manifest(data));
