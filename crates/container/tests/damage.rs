//! Damaged and hostile files: truncation, bit flips, crafted tables. Every one must give an
//! error, never a panic and never an allocation beyond the limits.

use sslf_container::header::{FOOTER_LEN, HEADER_LEN};
use sslf_container::synthetic::{self, Spec};
use sslf_container::{Container, ContainerError, Limits, WriteOptions, kinds};

fn tiny() -> Vec<u8> {
    synthetic::to_vec(&Spec::TINY, WriteOptions::default()).unwrap()
}

fn opens_and_validates(bytes: Vec<u8>) -> Result<(), ContainerError> {
    Container::from_bytes(bytes)?.validate().map(|_| ())
}

#[test]
fn every_truncated_prefix_is_rejected() {
    let bytes = tiny();
    for n in 0..bytes.len() {
        let e = Container::from_bytes(bytes[..n].to_vec()).expect_err("a prefix must not open");
        let msg = e.to_string();
        assert!(
            msg.contains("offset") || msg.contains("truncated") || msg.contains("magic"),
            "{n}: {msg}"
        );
    }
}

#[test]
fn every_single_bit_flip_anywhere_is_caught() {
    let bytes = tiny();
    for byte in 0..bytes.len() {
        for bit in 0..8 {
            let mut b = bytes.clone();
            b[byte] ^= 1 << bit;
            assert!(
                opens_and_validates(b).is_err(),
                "flip of bit {bit} of byte {byte} went unnoticed"
            );
        }
    }
}

#[test]
fn every_bit_flip_in_header_table_and_footer_fails_at_open() {
    let bytes = tiny();
    let c = Container::from_bytes(bytes.clone()).unwrap();
    let table_start = bytes.len() as u64 - FOOTER_LEN - c.sections().len() as u64 * 64;
    let ranges = [0..HEADER_LEN as usize, table_start as usize..bytes.len()];
    for r in ranges {
        for byte in r {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[byte] ^= 1 << bit;
                assert!(
                    Container::from_bytes(b).is_err(),
                    "bit {bit} of byte {byte}"
                );
            }
        }
    }
}

#[test]
fn a_flipped_bit_in_a_chunk_is_caught_by_its_checksum_when_read() {
    let bytes = tiny();
    let c = Container::from_bytes(bytes.clone()).unwrap();
    let e = c.section(kinds::PROBE_PIXELS).unwrap().clone();
    // The first chunk holds probe 0; the index sits at the end of the section.
    let index_start = e.offset + e.stored_len - u64::from(e.chunk_count) * 32;
    for byte in e.offset..index_start {
        let mut b = bytes.clone();
        b[byte as usize] ^= 0x10;
        let c = Container::from_bytes(b).unwrap();
        let p = c.probes().unwrap().unwrap();
        let errs: Vec<_> = (0..p.len()).filter_map(|i| p.image(i).err()).collect();
        assert_eq!(
            errs.len(),
            1,
            "byte {byte}: exactly one probe's chunk is damaged"
        );
        assert!(
            matches!(errs[0], ContainerError::Checksum { .. }),
            "{}",
            errs[0]
        );
        // Decoding into a reused buffer: the damaged probe leaves nothing in it.
        let mut buf = vec![[1.0f32; 3]; 4];
        for i in 0..p.len() {
            if p.image_into(i, &mut buf).is_err() {
                assert!(buf.is_empty(), "byte {byte}, probe {i}");
            } else {
                assert!(!buf.is_empty());
            }
        }
    }
}

#[test]
fn text_mode_damage_is_named() {
    let mut b = tiny();
    // A CR LF → LF conversion shortens the magic.
    b.remove(5);
    let e = Container::from_bytes(b).unwrap_err().to_string();
    assert!(e.contains("text-mode"), "{e}");
}

/// Re-encodes the header of `b` with another version, with a valid checksum.
fn with_version(mut b: Vec<u8>, major: u16, minor: u16) -> Vec<u8> {
    b[12..14].copy_from_slice(&major.to_le_bytes());
    b[14..16].copy_from_slice(&minor.to_le_bytes());
    let crc = crc32fast::hash(&b[..60]);
    b[60..64].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn an_unknown_major_version_is_rejected_with_its_own_message() {
    let e = Container::from_bytes(with_version(tiny(), 2, 0)).unwrap_err();
    assert!(
        matches!(
            e,
            ContainerError::UnsupportedVersion {
                major: 2,
                minor: 0,
                supported: 1
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("unsupported format version 2.0"));
}

#[test]
fn limits_are_enforced_before_allocation() {
    let bytes = tiny();
    let tight = Limits {
        max_read_bytes: 200,
        ..Limits::default()
    };
    let c = Container::from_bytes_with(bytes.clone(), tight).unwrap();
    let e = c.probes().unwrap().unwrap().image(0).unwrap_err();
    assert!(
        matches!(
            e,
            ContainerError::LimitExceeded {
                what: "max_read_bytes",
                ..
            }
        ),
        "{e}"
    );

    let few = Limits {
        max_sections: 3,
        ..Limits::default()
    };
    let e = Container::from_bytes_with(bytes.clone(), few).unwrap_err();
    assert!(
        matches!(
            e,
            ContainerError::LimitExceeded {
                what: "max_sections",
                ..
            }
        ),
        "{e}"
    );

    let small_chunks = Limits {
        max_chunk_bytes: 16,
        ..Limits::default()
    };
    let c = Container::from_bytes_with(bytes, small_chunks).unwrap();
    let e = c.probes().unwrap().unwrap().image(0).unwrap_err();
    assert!(
        matches!(
            e,
            ContainerError::LimitExceeded {
                what: "max_chunk_bytes",
                ..
            }
        ),
        "{e}"
    );
}

/// Rewrites entry `i` of the section table through `f` and fixes the table checksum, so that
/// only the semantic checks stand between the damage and the reader.
fn patch_entry(bytes: &[u8], kind: sslf_container::Kind, f: impl Fn(&mut [u8])) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let c = Container::from_bytes(bytes.to_vec()).unwrap();
    let i = c.sections().iter().position(|e| e.kind == kind).unwrap();
    let n = c.sections().len();
    let table = b.len() - FOOTER_LEN as usize - n * 64;
    f(&mut b[table + i * 64..table + (i + 1) * 64]);
    let crc = crc32fast::hash(&b[table..table + n * 64]);
    let footer = b.len() - FOOTER_LEN as usize;
    b[footer + 20..footer + 24].copy_from_slice(&crc.to_le_bytes());
    let fcrc = crc32fast::hash(&b[footer..footer + 56]);
    b[footer + 56..footer + 60].copy_from_slice(&fcrc.to_le_bytes());
    b
}

#[test]
fn crafted_tables_are_rejected_with_the_section_named() {
    let bytes = tiny();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "decoded length that does not match rows",
            patch_entry(&bytes, kinds::MESH_POSITIONS, |e| {
                e[32..40].copy_from_slice(&(1u64 << 40).to_le_bytes())
            }),
        ),
        (
            "offset past the file",
            patch_entry(&bytes, kinds::MESH_NORMALS, |e| {
                e[16..24].copy_from_slice(&(1u64 << 50).to_le_bytes())
            }),
        ),
        (
            "unaligned offset",
            patch_entry(&bytes, kinds::MESH_NORMALS, |e| e[16] |= 1),
        ),
        (
            "unknown codec",
            patch_entry(&bytes, kinds::MESH_NORMALS, |e| e[6] = 9),
        ),
        (
            "wrong component count",
            patch_entry(&bytes, kinds::MESH_NORMALS, |e| e[5] = 4),
        ),
        (
            "duplicate kind",
            patch_entry(&bytes, kinds::MESH_NORMALS, |e| {
                e[0..4].copy_from_slice(&kinds::MESH_POSITIONS.0.to_le_bytes())
            }),
        ),
        (
            "chunk count beyond the stored bytes",
            patch_entry(&bytes, kinds::PROBE_PIXELS, |e| {
                e[44..48].copy_from_slice(&u32::MAX.to_le_bytes())
            }),
        ),
    ];
    for (what, b) in cases {
        let e = Container::from_bytes(b).expect_err(what).to_string();
        assert!(e.contains("offset"), "{what}: {e}");
    }
    // A consistent but huge row count opens (open reads only the table) and fails when read:
    // the chunk index does not add up to it, and no buffer of that size is ever allocated.
    let b = patch_entry(&bytes, kinds::PROBE_PIXELS, |e| {
        e[8..16].copy_from_slice(&(1u64 << 58).to_le_bytes());
        e[32..40].copy_from_slice(&((1u64 << 58) * 12).to_le_bytes());
    });
    let c = Container::from_bytes(b).unwrap();
    let e = c.probes().unwrap_err().to_string();
    assert!(
        e.contains("offsets must rise from 0 to 288230376151711744"),
        "{e}"
    );
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("chunk index of probe.pixels"), "{e}");

    // Overlapping sections: make normals start where positions start.
    let c = Container::from_bytes(bytes.clone()).unwrap();
    let pos_off = c.section(kinds::MESH_POSITIONS).unwrap().offset;
    let b = patch_entry(&bytes, kinds::MESH_NORMALS, |e| {
        e[16..24].copy_from_slice(&pos_off.to_le_bytes())
    });
    let e = Container::from_bytes(b).unwrap_err().to_string();
    assert!(e.contains("overlap"), "{e}");
}

#[test]
fn semantic_faults_are_caught_by_validate() {
    use sslf_container::{ContainerWriter, MeshData};
    let build = |f: &dyn Fn(&mut MeshData)| {
        let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), "m").unwrap();
        let mut m = synthetic::mesh(&Spec::TINY);
        f(&mut m);
        m.write(&mut w).unwrap();
        synthetic::metadata().write(&mut w).unwrap();
        w.finish().unwrap()
    };
    assert!(opens_and_validates(build(&|_| {})).is_ok());
    let e = opens_and_validates(build(&|m| m.normals[2] = [0.0, 0.0, 2.0]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("normal 2 is not a unit vector"), "{e}");
    // Radiance is checked as its chunks are decoded (the table writer stores what it is given).
    let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), "m").unwrap();
    synthetic::mesh(&Spec::TINY).write(&mut w).unwrap();
    let mut t = synthetic::tables(&Spec::TINY);
    t.tables[1].radiance[2][1] = -0.5;
    t.write(&mut w, false).unwrap();
    synthetic::metadata().write(&mut w).unwrap();
    let e = opens_and_validates(w.finish().unwrap())
        .unwrap_err()
        .to_string();
    // Table 0 has 3 samples, so table 1's third sample is row 5.
    assert!(
        e.contains("table.sample_radiance") && e.contains("row 5 holds a negative"),
        "{e}"
    );
    let e = opens_and_validates(build(&|m| m.positions[1][0] = f32::INFINITY))
        .unwrap_err()
        .to_string();
    assert!(e.contains("vertex 1 is not finite"), "{e}");
}
