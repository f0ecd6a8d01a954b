//! Container benchmarks: open cost, one-probe reads, decode throughput against raw zstd, size against EXR.
fn main() {}
