//! Issue 11: a section table that claims a huge decoded length for a few stored bytes. The claim
//! must be refused — against the limits and against what the zstd frame records and can
//! produce — before any buffer of that size is allocated, and the error must name the section or
//! chunk and its offset.
//!
//! Each hostile file here is a few kilobytes; were the claim believed, reading it would allocate
//! (and zero) gigabytes, so these tests also guard against that by running in milliseconds.

use sslf_container::header::FOOTER_LEN;
use sslf_container::synthetic::{self, Spec};
use sslf_container::{
    Container, ContainerError, ContainerWriter, DType, Kind, Limits, Storage, WriteOptions, kinds,
};

/// Rows of mesh.positions in the small file.
const ROWS: u64 = 100;
/// A row count whose decoded length (× 12 bytes) is just under 4 GiB, within the default
/// `max_read_bytes`, as in the file of the issue.
const HUGE_ROWS: u64 = ((4u64 << 30) - 1) / 12;

fn positions() -> Vec<f32> {
    (0..ROWS * 3).map(|i| (i as f32 * 0.37).sin()).collect()
}

/// A small valid container whose mesh.positions is one zstd frame (codec 1), byte-shuffled or
/// not.
fn zstd_file(shuffle: bool) -> Vec<u8> {
    let options = WriteOptions {
        shuffle,
        ..WriteOptions::default()
    };
    let mut w = ContainerWriter::new(Vec::new(), options, "hostile").unwrap();
    w.write_section(
        kinds::MESH_POSITIONS,
        DType::F32,
        3,
        &positions(),
        Storage::Zstd,
    )
    .unwrap();
    synthetic::metadata().write(&mut w).unwrap();
    w.finish().unwrap()
}

/// Index of the table entry of `kind` and the table's start in `bytes`.
fn entry_at(bytes: &[u8], kind: Kind) -> (usize, usize) {
    let c = Container::from_bytes(bytes.to_vec()).unwrap();
    let i = c.sections().iter().position(|e| e.kind == kind).unwrap();
    let table = bytes.len() - FOOTER_LEN as usize - c.sections().len() * 64;
    (table + i * 64, table)
}

/// Recomputes the table checksum in the footer and the footer's own, so that only the checks
/// behind them stand between a patched table and the reader.
fn reseal(b: &mut [u8]) {
    let footer = b.len() - FOOTER_LEN as usize;
    let table_len = u64::from_le_bytes(b[footer + 8..footer + 16].try_into().unwrap()) as usize;
    let crc = crc32fast::hash(&b[footer - table_len..footer]);
    b[footer + 20..footer + 24].copy_from_slice(&crc.to_le_bytes());
    let fcrc = crc32fast::hash(&b[footer..footer + 56]);
    b[footer + 56..footer + 60].copy_from_slice(&fcrc.to_le_bytes());
}

/// Sets the row count of `kind`'s entry and its decoded length to match (so the table's own
/// consistency check passes) and reseals the file.
fn claim_rows(bytes: &[u8], kind: Kind, rows: u64, row_bytes: u64) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let (e, _) = entry_at(bytes, kind);
    b[e + 8..e + 16].copy_from_slice(&rows.to_le_bytes());
    b[e + 32..e + 40].copy_from_slice(&(rows * row_bytes).to_le_bytes());
    reseal(&mut b);
    b
}

fn unlimited() -> Limits {
    Limits {
        max_read_bytes: u64::MAX,
        max_chunk_bytes: u64::MAX,
        max_decode_bytes: u64::MAX,
        ..Limits::default()
    }
}

#[test]
fn the_small_files_read_back_exactly() {
    for shuffle in [false, true] {
        let c = Container::from_bytes(zstd_file(shuffle)).unwrap();
        let e = c.section(kinds::MESH_POSITIONS).unwrap();
        assert_eq!(e.filter, u8::from(shuffle), "shuffle {shuffle}");
        let got: Vec<u32> = c
            .read_all::<f32>(kinds::MESH_POSITIONS)
            .unwrap()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let want: Vec<u32> = positions().iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, want, "shuffle {shuffle}");
        let rows = c
            .read_rows::<[f32; 3]>(kinds::MESH_POSITIONS, 10..12)
            .unwrap();
        assert_eq!(rows[0][0].to_bits(), want[30], "shuffle {shuffle}");
    }
}

#[test]
fn a_four_gib_claim_is_refused_by_the_default_budget() {
    for shuffle in [false, true] {
        let b = claim_rows(&zstd_file(shuffle), kinds::MESH_POSITIONS, HUGE_ROWS, 12);
        assert!(b.len() < 8192, "the hostile file is small: {}", b.len());
        // Opening reads the table only; the claim is consistent with the row count.
        let c = Container::from_bytes(b).unwrap();
        let e = c.read_all::<f32>(kinds::MESH_POSITIONS).unwrap_err();
        let requested = HUGE_ROWS * 12 * if shuffle { 2 } else { 1 };
        assert!(
            matches!(
                &e,
                ContainerError::LimitExceeded {
                    what: "max_decode_bytes",
                    requested: r,
                    limit,
                    where_,
                    ..
                } if *r == requested && *limit == 2 << 30 && where_ == "mesh.positions"
            ),
            "shuffle {shuffle}: {e}"
        );
        // Every path that decodes the section gives the same answer.
        assert!(c.mesh().is_err());
        assert!(matches!(
            c.validate().unwrap_err(),
            ContainerError::LimitExceeded {
                what: "max_decode_bytes",
                ..
            }
        ));
    }
}

#[test]
fn a_four_gib_claim_is_refused_by_the_frame_whatever_the_limits() {
    for shuffle in [false, true] {
        let b = claim_rows(&zstd_file(shuffle), kinds::MESH_POSITIONS, HUGE_ROWS, 12);
        let c = Container::from_bytes_with(b, unlimited()).unwrap();
        let offset = c.section(kinds::MESH_POSITIONS).unwrap().offset;
        let e = c.read_all::<f32>(kinds::MESH_POSITIONS).unwrap_err();
        assert!(
            matches!(
                &e,
                ContainerError::DecodedSize { where_, offset: o, claimed, .. }
                    if where_ == "mesh.positions" && *o == offset && *claimed == HUGE_ROWS * 12
            ),
            "shuffle {shuffle}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("mesh.positions at offset {offset}")) && msg.contains("at most"),
            "{msg}"
        );
        assert_eq!(c.stats().chunks_decoded, 0);
    }
}

#[test]
fn a_claim_the_frame_header_contradicts_is_refused() {
    for shuffle in [false, true] {
        let good = zstd_file(shuffle);
        // Twice and half the real rows: both within what the stored bytes could expand to, so
        // only the frame's content size gives them away.
        for rows in [2 * ROWS, ROWS / 2] {
            let b = claim_rows(&good, kinds::MESH_POSITIONS, rows, 12);
            let c = Container::from_bytes_with(b, unlimited()).unwrap();
            let e = c
                .read_rows::<[f32; 3]>(kinds::MESH_POSITIONS, 0..1)
                .unwrap_err();
            assert!(
                matches!(&e, ContainerError::DecodedSize { claimed, .. } if *claimed == rows * 12),
                "{rows} rows: {e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("its zstd frame header records {}", ROWS * 12)),
                "{msg}"
            );
        }
    }
}

#[test]
fn a_frame_without_a_content_size_is_refused() {
    use zstd::zstd_safe::CParameter;
    let good = zstd_file(false);
    let c = Container::from_bytes(good.clone()).unwrap();
    let e = c.section(kinds::MESH_POSITIONS).unwrap().clone();
    // The same data, compressed without recording its size in the frame header.
    let data: Vec<u8> = positions().iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut z = zstd::bulk::Compressor::new(3).unwrap();
    z.set_parameter(CParameter::ContentSizeFlag(false)).unwrap();
    let frame = z.compress(&data).unwrap();
    assert!(matches!(
        zstd::zstd_safe::get_frame_content_size(&frame),
        Ok(None)
    ));
    assert!(frame.len() as u64 <= e.stored_len);
    let mut b = good;
    let (off, end) = (e.offset as usize, (e.offset + e.stored_len) as usize);
    b[off..end].fill(0);
    b[off..off + frame.len()].copy_from_slice(&frame);
    let (at, _) = entry_at(&b, kinds::MESH_POSITIONS);
    b[at + 24..at + 32].copy_from_slice(&(frame.len() as u64).to_le_bytes());
    b[at + 40..at + 44].copy_from_slice(&crc32fast::hash(&frame).to_le_bytes());
    reseal(&mut b);
    let c = Container::from_bytes(b).unwrap();
    let e = c.read_all::<f32>(kinds::MESH_POSITIONS).unwrap_err();
    assert!(
        e.to_string()
            .contains("its zstd frame header does not record the decoded size"),
        "{e}"
    );
}

/// Rewrites probe.pixels' chunk index through `f` (given the index entries' bytes) and its
/// entry through `g`, fixing the index, section and table checksums.
fn patch_chunks(bytes: &[u8], f: impl Fn(&mut [u8]), g: impl Fn(&mut [u8])) -> Vec<u8> {
    let c = Container::from_bytes(bytes.to_vec()).unwrap();
    let e = c.section(kinds::PROBE_PIXELS).unwrap().clone();
    let mut b = bytes.to_vec();
    let end = (e.offset + e.stored_len) as usize;
    let index = end - e.chunk_count as usize * 32;
    f(&mut b[index..end]);
    let index_crc = crc32fast::hash(&b[index..end]);
    let crc = crc32fast::hash(&b[e.offset as usize..end]);
    let (at, _) = entry_at(bytes, kinds::PROBE_PIXELS);
    b[at + 40..at + 44].copy_from_slice(&crc.to_le_bytes());
    b[at + 48..at + 52].copy_from_slice(&index_crc.to_le_bytes());
    g(&mut b[at..at + 64]);
    reseal(&mut b);
    b
}

fn rows_of(ix: &[u8], k: usize) -> u32 {
    u32::from_le_bytes(ix[k * 32 + 8..k * 32 + 12].try_into().unwrap())
}

fn set_rows(ix: &mut [u8], k: usize, rows: u32) {
    ix[k * 32 + 8..k * 32 + 12].copy_from_slice(&rows.to_le_bytes());
}

fn set_first_row(ix: &mut [u8], k: usize, first: u64) {
    ix[k * 32..k * 32 + 8].copy_from_slice(&first.to_le_bytes());
}

#[test]
fn a_chunk_whose_frame_header_contradicts_the_index_is_refused() {
    let good = synthetic::to_vec(&Spec::TINY, WriteOptions::default()).unwrap();
    // Move one row from chunk 1 to chunk 0: the rows still add up, the index checks pass.
    let b = patch_chunks(
        &good,
        |ix| {
            let (r0, r1) = (rows_of(ix, 0), rows_of(ix, 1));
            set_rows(ix, 0, r0 + 1);
            set_rows(ix, 1, r1 - 1);
            set_first_row(ix, 1, u64::from(r0 + 1));
        },
        |_| {},
    );
    let c = Container::from_bytes(b).unwrap();
    let ix = c.chunks(kinds::PROBE_PIXELS).unwrap();
    let e = c.section(kinds::PROBE_PIXELS).unwrap();
    let want_offset = e.offset + ix[0].offset;
    let err = c
        .read_rows::<[f32; 3]>(kinds::PROBE_PIXELS, 0..1)
        .unwrap_err();
    assert!(
        matches!(
            &err,
            ContainerError::DecodedSize { where_, offset, .. }
                if where_ == "chunk 0 of probe.pixels" && *offset == want_offset
        ),
        "{err}"
    );
    // A read of whole chunks, straight into the caller's buffer, is refused the same way.
    let err = c
        .read_rows::<[f32; 3]>(kinds::PROBE_PIXELS, 0..u64::from(ix[0].rows))
        .unwrap_err();
    assert!(matches!(err, ContainerError::DecodedSize { .. }), "{err}");
}

#[test]
fn a_chunk_claiming_more_than_its_bytes_can_hold_is_refused_with_the_index() {
    let good = synthetic::to_vec(&Spec::TINY, WriteOptions::default()).unwrap();
    let c = Container::from_bytes(good.clone()).unwrap();
    let e = c.section(kinds::PROBE_PIXELS).unwrap().clone();
    let ix = c.chunks(kinds::PROBE_PIXELS).unwrap();
    // 2²⁴ rows of 12 bytes: 192 MiB, inside max_chunk_bytes, from a chunk of a few hundred bytes.
    let big = 1u32 << 24;
    let extra = u64::from(big - ix[0].rows);
    let b = patch_chunks(
        &good,
        |raw| {
            set_rows(raw, 0, big);
            for k in 1..ix.len() {
                set_first_row(raw, k, ix[k].first_row + extra);
            }
        },
        |entry| {
            let rows = e.rows + extra;
            entry[8..16].copy_from_slice(&rows.to_le_bytes());
            entry[32..40].copy_from_slice(&(rows * 12).to_le_bytes());
        },
    );
    let c = Container::from_bytes(b).unwrap();
    let err = c.chunks(kinds::PROBE_PIXELS).unwrap_err();
    assert!(
        matches!(
            &err,
            ContainerError::DecodedSize { where_, offset, claimed, .. }
                if where_ == "chunk 0 of probe.pixels"
                    && *offset == e.offset + ix[0].offset
                    && *claimed == u64::from(big) * 12
        ),
        "{err}"
    );
    let err = c.read_all::<[f32; 3]>(kinds::PROBE_PIXELS).unwrap_err();
    assert!(matches!(err, ContainerError::DecodedSize { .. }), "{err}");
    assert!(c.validate().is_err());
}
