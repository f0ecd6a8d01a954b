//! Entry points shared by the cargo-fuzz targets in `fuzz/` and the corpus replay in this crate's
//! tests, so that CI on stable runs exactly what the fuzzer runs.

use crate::limits::Limits;
use crate::reader::Container;
use crate::writer::{ContainerWriter, WriteOptions};

/// Limits small enough that fuzzing explores the budget checks rather than the allocator.
pub fn fuzz_limits() -> Limits {
    Limits {
        max_read_bytes: 64 << 20,
        max_chunk_bytes: 16 << 20,
        cache_bytes: 8 << 20,
        max_sections: 256,
        max_metadata_bytes: 1 << 20,
        max_decode_bytes: 64 << 20,
    }
}

/// Opens `data` and reads everything through every view; errors are fine, panics are not.
pub fn open_and_read(data: &[u8]) {
    let Ok(c) = Container::from_bytes_with(data.to_vec(), fuzz_limits()) else {
        return;
    };
    let _ = c.metadata();
    let _ = c.validate();
    if let Ok(Some(t)) = c.tables() {
        for i in 0..t.len().min(64) {
            let _ = t.table(i);
        }
    }
    if let Ok(Some(p)) = c.probes() {
        for i in 0..p.len().min(16) {
            let _ = p.image(i);
        }
    }
    let _ = c.mesh();
    let _ = c.kdtree();
}

/// Write-read-write: a file that validates is copied through the typed views; the copy must
/// validate, and copying the copy must give identical bytes.
pub fn write_read_write(data: &[u8]) {
    let Ok(c) = Container::from_bytes_with(data.to_vec(), fuzz_limits()) else {
        return;
    };
    if c.validate().is_err() {
        return;
    }
    let copy = |c: &Container| -> Vec<u8> {
        let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), "<fuzz>")
            .expect("in-memory writer");
        c.copy_into(&mut w).expect("a valid container copies");
        w.finish().expect("in-memory finish")
    };
    let first = copy(&c);
    let c2 = Container::from_bytes_with(first.clone(), fuzz_limits()).expect("a copy opens");
    c2.validate().expect("a copy validates");
    let second = copy(&c2);
    assert!(first == second, "write-read-write changed the bytes");
}

/// The header, footer and section-table decoders alone, on arbitrary bytes.
pub fn parse_header_and_table(data: &[u8]) {
    let _ = Container::from_bytes_with(data.to_vec(), fuzz_limits());
}

/// The metadata decoder alone, on arbitrary MessagePack.
pub fn parse_metadata(data: &[u8]) {
    let _ = rmp_serde::from_slice::<crate::Metadata>(data);
}

/// The names of this crate's fuzz targets, as `fuzz/fuzz_targets/` and `fuzz/corpus/` name
/// them (the other folders there are other crates' targets).
pub const TARGETS: [&str; 4] = ["open_and_read", "write_read_write", "header", "metadata"];

/// Runs the fuzz target called `name` on `data`; `false` for an unknown name.
pub fn run_target(name: &str, data: &[u8]) -> bool {
    match name {
        "open_and_read" => open_and_read(data),
        "write_read_write" => write_read_write(data),
        "header" => parse_header_and_table(data),
        "metadata" => parse_metadata(data),
        _ => return false,
    }
    true
}
