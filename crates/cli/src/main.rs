//! `sslf`: the scene surface light field toolkit's command line.
fn main() {}
