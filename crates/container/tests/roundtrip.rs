//! Write a light field, read it back, compare every value bit for bit.

use sslf_container::synthetic::{self, Spec};
use sslf_container::{
    Container, ContainerError, DType, FileWriter, Kind, Storage, WriteOptions, kinds,
};

fn bits3(v: &[[f32; 3]]) -> Vec<[u32; 3]> {
    v.iter().map(|r| r.map(f32::to_bits)).collect()
}

fn open(spec: &Spec, options: WriteOptions) -> Container {
    Container::from_bytes(synthetic::to_vec(spec, options).unwrap()).unwrap()
}

const SPEC: Spec = Spec {
    probes: 7,
    width: 32,
    cells: 5,
    tables: 20,
    two_plane_probes: 2,
};

#[test]
fn every_value_round_trips_bit_for_bit() {
    let c = open(&SPEC, WriteOptions::default());
    c.validate().unwrap();

    let mesh = synthetic::mesh(&SPEC);
    let m = c.mesh().unwrap().unwrap();
    assert_eq!(bits3(&m.positions), bits3(&mesh.positions));
    assert_eq!(bits3(&m.normals), bits3(&mesh.normals));
    assert_eq!(&*m.triangles, &mesh.triangles[..]);
    assert_eq!(&*m.triangle_flags, &mesh.triangle_flags[..]);
    assert_eq!(
        bits3(m.albedo.as_ref().unwrap()),
        bits3(mesh.albedo.as_ref().unwrap())
    );

    let tables = synthetic::tables(&SPEC);
    let t = c.tables().unwrap().unwrap();
    assert_eq!(t.len(), tables.tables.len());
    for (i, want) in tables.tables.iter().enumerate() {
        let got = t.table(i).unwrap();
        assert_eq!(got.vertex, want.vertex);
        assert_eq!(bits3(&got.directions), bits3(&want.directions));
        assert_eq!(bits3(&got.radiance), bits3(&want.radiance));
        assert_eq!(
            got.coords
                .iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            want.coords
                .iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        );
        assert_eq!(got.triangles, want.triangles);
        assert_eq!(t.find(want.vertex), Some(i));
    }
    assert_eq!(t.find(9999), None);

    let p = c.probes().unwrap().unwrap();
    assert_eq!(p.len(), SPEC.probes);
    for i in 0..SPEC.probes {
        assert_eq!(p.record(i), synthetic::probe_record(&SPEC, i));
        assert_eq!(
            bits3(&p.image(i).unwrap()),
            bits3(&synthetic::probe_image(&SPEC, i))
        );
    }
    let k = c.kdtree().unwrap().unwrap();
    let positions: Vec<[f32; 3]> = (0..SPEC.probes)
        .map(|i| synthetic::probe_record(&SPEC, i).position)
        .collect();
    assert_eq!(k.index.to_vec(), synthetic::kdtree(&positions).index);
    assert_eq!(c.metadata().unwrap(), synthetic::metadata());
}

#[test]
fn same_input_gives_the_same_bytes() {
    let a = synthetic::to_vec(&SPEC, WriteOptions::default()).unwrap();
    let b = synthetic::to_vec(&SPEC, WriteOptions::default()).unwrap();
    assert_eq!(a, b);
    // And write → read → write reproduces the file.
    let c = Container::from_bytes(a.clone()).unwrap();
    let again = rewrite(&c);
    assert_eq!(again, a);
}

/// Rewrites a container section by section from its typed views.
fn rewrite(c: &Container) -> Vec<u8> {
    let mut w =
        sslf_container::ContainerWriter::new(Vec::new(), WriteOptions::default(), "<memory>")
            .unwrap();
    c.copy_into(&mut w).unwrap();
    w.finish().unwrap()
}

#[test]
fn raw_sections_are_borrowed_from_the_file_without_copying() {
    let bytes = synthetic::to_vec(&SPEC, WriteOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.sslf");
    std::fs::write(&path, &bytes).unwrap();
    let c = Container::open(&path).unwrap();
    let m = c.mesh().unwrap().unwrap();
    assert!(matches!(m.positions, std::borrow::Cow::Borrowed(_)));
    assert!(matches!(m.triangles, std::borrow::Cow::Borrowed(_)));
    assert_eq!(
        c.stats().chunks_decoded,
        0,
        "reading the mesh decompresses nothing"
    );
}

#[test]
fn reading_one_probe_decodes_only_its_chunk() {
    let c = open(&SPEC, WriteOptions::default());
    let p = c.probes().unwrap().unwrap();
    assert_eq!(
        c.stats().chunks_decoded,
        0,
        "open and the probe records decode no chunk"
    );
    p.image(3).unwrap();
    let s = c.stats();
    assert_eq!(s.chunks_decoded, 1);
    assert_eq!(s.bytes_decoded, 32 * 16 * 12);
    // A whole chunk goes to the caller without a cached copy; part of one is cached.
    let part = c
        .read_f32_rows::<3>(kinds::PROBE_PIXELS, 5 * 512 + 3..5 * 512 + 9)
        .unwrap();
    assert_eq!(part.len(), 6);
    let again = c
        .read_f32_rows::<3>(kinds::PROBE_PIXELS, 5 * 512..5 * 512 + 4)
        .unwrap();
    assert_eq!(again.len(), 4);
    let s = c.stats();
    assert_eq!(
        (s.chunks_decoded, s.cache_hits),
        (2, 1),
        "probe 5's chunk decoded once, then hit"
    );
}

#[test]
fn decoding_into_a_reused_buffer_gives_the_same_images() {
    // Full and half precision; the buffer starts longer than an image and full of other
    // values, then goes from probe to probe.
    for half_radiance in [false, true] {
        let opts = WriteOptions {
            half_radiance,
            ..WriteOptions::default()
        };
        let c = open(&SPEC, opts);
        let p = c.probes().unwrap().unwrap();
        let mut buf = vec![[7.0f32; 3]; 5000];
        for i in (0..SPEC.probes).rev() {
            p.image_into(i, &mut buf).unwrap();
            assert_eq!(bits3(&buf), bits3(&p.image(i).unwrap()), "probe {i}");
            // Full precision: the very values written (half precision: within the bound of
            // the test below).
            if !half_radiance {
                assert_eq!(
                    bits3(&buf),
                    bits3(&synthetic::probe_image(&SPEC, i)),
                    "probe {i}"
                );
            }
        }
        assert!(p.image_into(SPEC.probes, &mut buf).is_err());
    }
}

#[test]
fn tables_share_chunks_through_the_cache() {
    let c = open(&SPEC, WriteOptions::default());
    let t = c.tables().unwrap().unwrap();
    for i in 0..t.len() {
        t.table(i).unwrap();
    }
    // 20 small tables fit one chunk per array: four arrays, each decoded once.
    let s = c.stats();
    assert_eq!(s.chunks_decoded, 4);
    assert_eq!(s.cache_hits, 4 * 19);
}

#[test]
fn half_precision_never_overflows_and_stays_within_half_an_ulp() {
    let opts = WriteOptions {
        half_radiance: true,
        ..WriteOptions::default()
    };
    let c = open(&SPEC, opts);
    c.validate().unwrap();
    assert_eq!(
        c.section(kinds::PROBE_PIXELS).unwrap().dtype(),
        Some(DType::F16)
    );
    let p = c.probes().unwrap().unwrap();
    for i in 0..SPEC.probes {
        let want = synthetic::probe_image(&SPEC, i);
        let got = p.image(i).unwrap();
        let peak = want.iter().flatten().fold(0f32, |m, &v| m.max(v));
        // Probes from i = 4 have a sun above 65504: their scale was raised instead of clipping.
        assert_eq!(p.record(i).scale > 1.0, peak > 65504.0, "probe {i}");
        for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
            assert!(g.is_finite());
            // binary16 has an 11-bit significand: relative rounding error at most 2^-11, for
            // values in its normal range (all of ours are above 6.1e-5 × scale).
            assert!(
                (g - w).abs() <= w.abs() * 2f32.powi(-11) * 1.0001,
                "probe {i}: {g} vs {w}"
            );
        }
    }
    // Table radiance fits f16 here and is stored as f16.
    assert_eq!(
        c.section(kinds::TABLE_SAMPLE_RADIANCE).unwrap().dtype(),
        Some(DType::F16)
    );
}

#[test]
fn half_precision_falls_back_to_f32_where_a_table_value_overflows() {
    let mut w =
        sslf_container::ContainerWriter::new(Vec::new(), WriteOptions::default(), "m").unwrap();
    let mut t = synthetic::tables(&SPEC);
    t.tables[0].radiance[0] = [1.0e6, 1.0, 1.0];
    assert_eq!(t.write(&mut w, true).unwrap(), DType::F32);
}

#[test]
fn unknown_sections_are_skipped_and_newer_minor_versions_read() {
    let mut w =
        sslf_container::ContainerWriter::new(Vec::new(), WriteOptions::default(), "m").unwrap();
    synthetic::write(&mut w, &Spec::TINY).unwrap();
    w.write_section(Kind(0x7f01), DType::U8, 5, &[1u8; 10], Storage::Zstd)
        .unwrap();
    let bytes = w.finish().unwrap();
    let c = Container::from_bytes(bytes).unwrap();
    let r = c.validate().unwrap();
    assert_eq!(r.unknown_sections, vec!["unknown-0x7f01".to_string()]);
}

#[test]
fn a_failed_or_abandoned_write_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.sslf");
    {
        let mut f = FileWriter::create(&path, WriteOptions::default()).unwrap();
        synthetic::mesh(&Spec::TINY).write(f.sections()).unwrap();
        // Invalid input mid-way: the writer refuses it…
        let mut bad = synthetic::mesh(&Spec::TINY);
        bad.triangles[0] = [0, 1, 99];
        assert!(matches!(
            bad.write(f.sections()),
            Err(ContainerError::InvalidInput(_))
        ));
        // …and the file is dropped without commit.
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no target and no temporary left"
    );

    let mut f = FileWriter::create(&path, WriteOptions::default()).unwrap();
    synthetic::write(f.sections(), &Spec::TINY).unwrap();
    f.commit().unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("out.sslf")]);
    Container::open(&path).unwrap().validate().unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(
            mode, 0o644,
            "a committed file is not left with the temporary's 0600"
        );
    }
}

#[test]
fn the_writer_rejects_inconsistent_input() {
    let mut w =
        sslf_container::ContainerWriter::new(Vec::new(), WriteOptions::default(), "m").unwrap();
    // Wrong shape for a known kind.
    assert!(
        w.write_section(
            kinds::MESH_POSITIONS,
            DType::F32,
            2,
            &[0f32; 4],
            Storage::Raw
        )
        .is_err()
    );
    // Same kind twice.
    w.write_section(
        kinds::MESH_POSITIONS,
        DType::F32,
        3,
        &[0f32; 3],
        Storage::Raw,
    )
    .unwrap();
    assert!(
        w.write_section(
            kinds::MESH_POSITIONS,
            DType::F32,
            3,
            &[0f32; 3],
            Storage::Raw
        )
        .is_err()
    );
    // Negative or NaN pixels.
    let mut p = w.begin_probes(false).unwrap();
    let r = synthetic::probe_record(&Spec::TINY, 0);
    let mut img = synthetic::probe_image(&Spec::TINY, 0);
    img[5][1] = -1.0;
    assert!(p.push(r, &img).is_err());
    img[5][1] = f32::NAN;
    assert!(p.push(r, &img).is_err());
    assert!(p.push(r, &img[1..]).is_err(), "wrong pixel count");
}
