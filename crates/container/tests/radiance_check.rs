//! Scaled, checked reads of f32 sections (`read_f32_rows_scaled_into`) and the probe images
//! built on them: every value what scaling the stored value gives, and a bad value (spec §6.3:
//! radiance is finite and non-negative) found wherever it lies in the rows read and however the
//! section is stored — and not reported from rows outside the read.

use sslf_container::{
    Container, ContainerError, ContainerWriter, DType, Storage, WriteOptions, kinds,
};

/// Rows of the test section: a few 16 KiB chunks and a part-filled last one.
const ROWS: usize = 5000;
/// Rows per pushed chunk: 1365 × 12 bytes, so chunk ends fall inside the unrolled steps.
const CHUNK_ROWS: usize = 1365;

/// Positive values of exponents from 2⁻¹⁰ to 2⁹, different in every row and component.
fn values() -> Vec<[f32; 3]> {
    (0..ROWS)
        .map(|i| {
            std::array::from_fn(|c| {
                let k = 3 * i + c;
                ((k * 7919 % 1000) as f32 + 0.5) * 2f32.powi((k % 20) as i32 - 10)
            })
        })
        .collect()
}

/// The rule, written as the spec says it: finite and not below zero (−0 is not).
fn bad(v: f32) -> bool {
    !(v.is_finite() && v >= 0.0)
}

#[derive(Clone, Copy, Debug)]
enum Layout {
    Raw,
    Zstd,
    Chunked { shuffle: bool },
}

/// A container holding `data` as its probe pixel section, stored as `layout` says.
fn container(data: &[[f32; 3]], layout: Layout) -> Container {
    let w = with_pixels(data, layout, CHUNK_ROWS);
    Container::from_bytes(w.finish().unwrap()).unwrap()
}

/// A writer holding `data` as its probe pixel section, stored as `layout` says (chunks of
/// `chunk_rows` rows), for more sections to follow.
fn with_pixels(data: &[[f32; 3]], layout: Layout, chunk_rows: usize) -> ContainerWriter<Vec<u8>> {
    let shuffle = matches!(layout, Layout::Chunked { shuffle: true });
    let opts = WriteOptions {
        shuffle,
        ..WriteOptions::default()
    };
    let mut w = ContainerWriter::new(Vec::new(), opts, "memory").unwrap();
    match layout {
        Layout::Raw => w
            .write_section(kinds::PROBE_PIXELS, DType::F32, 3, data, Storage::Raw)
            .unwrap(),
        Layout::Zstd => w
            .write_section(kinds::PROBE_PIXELS, DType::F32, 3, data, Storage::Zstd)
            .unwrap(),
        Layout::Chunked { .. } => {
            let mut s = w.begin_chunked(kinds::PROBE_PIXELS, DType::F32, 3).unwrap();
            for part in data.chunks(chunk_rows) {
                s.push(part).unwrap();
            }
            s.finish().unwrap();
        }
    }
    w
}

const LAYOUTS: [Layout; 4] = [
    Layout::Raw,
    Layout::Zstd,
    Layout::Chunked { shuffle: true },
    Layout::Chunked { shuffle: false },
];

#[test]
fn scaled_reads_give_the_scaled_values_bit_for_bit() {
    let data = values();
    for layout in LAYOUTS {
        let c = container(&data, layout);
        // The buffer starts with other values and another length; it is reused across reads.
        let mut out = vec![[9.0f32; 3]; 17];
        for scale in [1.0f32, 0.5, 3.0e-3] {
            // Whole; inside one chunk; across chunk ends; one row; none.
            for rows in [0..ROWS, 10..300, 1000..3999, 1364..1366, 4999..5000, 7..7] {
                let bad = c
                    .read_f32_rows_scaled_into(
                        kinds::PROBE_PIXELS,
                        rows.start as u64..rows.end as u64,
                        scale,
                        &mut out,
                    )
                    .unwrap();
                assert!(!bad, "{layout:?} {rows:?} ×{scale}");
                let want: Vec<[u32; 3]> = data[rows.clone()]
                    .iter()
                    .map(|p| p.map(|v| (v * scale).to_bits()))
                    .collect();
                let got: Vec<[u32; 3]> = out.iter().map(|p| p.map(f32::to_bits)).collect();
                assert_eq!(got, want, "{layout:?} {rows:?} ×{scale}");
            }
        }
    }
}

#[test]
fn a_bad_value_is_found_wherever_it_lies_and_only_in_the_rows_read() {
    let clean = values();
    // The first row, inside an unrolled step, a step's last and next rows, the rows either
    // side of a chunk's end, the last row.
    let places = [0usize, 5, 10, 11, 1364, 1365, 2730, 4999];
    let kinds_of_bad = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -1e-30,
        -1.0,
        -f32::MIN_POSITIVE,
    ];
    for layout in LAYOUTS {
        for (k, &row) in places.iter().enumerate() {
            let v = kinds_of_bad[k % kinds_of_bad.len()];
            let comp = k % 3;
            let mut data = clean.clone();
            data[row][comp] = v;
            assert!(bad(v));
            let c = container(&data, layout);
            let mut out: Vec<[f32; 3]> = Vec::new();
            let mut read = |rows: std::ops::Range<usize>, scale: f32| {
                c.read_f32_rows_scaled_into(
                    kinds::PROBE_PIXELS,
                    rows.start as u64..rows.end as u64,
                    scale,
                    &mut out,
                )
                .unwrap()
            };
            let at = format!("{layout:?}, {v} at row {row}");
            assert!(read(0..ROWS, 1.0), "{at}");
            assert!(read(0..ROWS, 0.25), "{at}");
            assert!(read(row..row + 1, 1.0), "{at}");
            assert!(
                read(row.saturating_sub(40)..(row + 40).min(ROWS), 1.0),
                "{at}"
            );
            // Rows that leave it out are clean.
            assert!(!read(0..row, 1.0), "{at}");
            assert!(!read(row + 1..ROWS, 0.5), "{at}");
        }
    }
}

#[test]
fn minus_zero_is_good_and_a_scale_that_overflows_is_bad() {
    let mut data = values();
    data[77] = [-0.0, 0.0, f32::MAX];
    for layout in LAYOUTS {
        let c = container(&data, layout);
        let mut out: Vec<[f32; 3]> = Vec::new();
        let mut read = |scale: f32| {
            c.read_f32_rows_scaled_into(kinds::PROBE_PIXELS, 0..ROWS as u64, scale, &mut out)
                .unwrap()
        };
        assert!(!read(1.0), "{layout:?}");
        assert!(!read(0.5), "{layout:?}");
        // f32::MAX × 2 is infinite.
        assert!(read(2.0), "{layout:?}");
    }
}

#[test]
fn a_section_that_is_not_f32_is_refused() {
    let mut w = ContainerWriter::new(Vec::new(), WriteOptions::default(), "memory").unwrap();
    let layout = vec![[3u32, 4, 2, 0]; 5];
    w.write_section(kinds::PROBE_LAYOUT, DType::U32, 4, &layout, Storage::Raw)
        .unwrap();
    let c = Container::from_bytes(w.finish().unwrap()).unwrap();
    let mut out: Vec<[f32; 4]> = Vec::new();
    let e = c
        .read_f32_rows_scaled_into(kinds::PROBE_LAYOUT, 0..5, 1.0, &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("asked as f32"), "{e}");
    assert!(matches!(e, ContainerError::Format { .. }), "{e:?}");
}

#[test]
fn a_probe_with_a_bad_pixel_is_refused_and_its_neighbours_read() {
    // Two 8 × 4 lat-long probes; probe 1's pixel 21 holds a NaN (the writer's own check is
    // bypassed: this is a file another writer made, or one damaged under a good checksum).
    let (w8, h4) = (8u32, 4u32);
    let px = (w8 * h4) as usize;
    let mut pixels: Vec<[f32; 3]> = (0..2 * px).map(|i| [i as f32, 1.0, 2.0]).collect();
    pixels[px + 21][1] = f32::NAN;
    for layout in LAYOUTS {
        // A chunk per probe.
        let mut w = with_pixels(&pixels, layout, px);
        let eye = [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        w.write_section(
            kinds::PROBE_POSITIONS,
            DType::F32,
            3,
            &[[0.0f32; 3], [1.0, 0.0, 0.0]],
            Storage::Raw,
        )
        .unwrap();
        w.write_section(
            kinds::PROBE_ROTATIONS,
            DType::F32,
            9,
            &[eye, eye],
            Storage::Raw,
        )
        .unwrap();
        w.write_section(
            kinds::PROBE_LAYOUT,
            DType::U32,
            4,
            &[[3u32, w8, h4, 0]; 2],
            Storage::Raw,
        )
        .unwrap();
        w.write_section(
            kinds::PROBE_PARAMS,
            DType::F32,
            2,
            &[[1.0f32, 0.0], [0.5, 0.0]],
            Storage::Raw,
        )
        .unwrap();
        w.write_section(
            kinds::PROBE_PIXEL_OFFSETS,
            DType::U64,
            1,
            &[0u64, px as u64, 2 * px as u64],
            Storage::Raw,
        )
        .unwrap();
        let c = Container::from_bytes(w.finish().unwrap()).unwrap();
        let p = c.probes().unwrap().unwrap();
        let mut img = vec![[5.0f32; 3]; 3];
        p.image_into(0, &mut img).unwrap();
        assert_eq!(img, pixels[..px], "{layout:?}");
        let e = p.image_into(1, &mut img).unwrap_err().to_string();
        assert!(e.contains("probe 1: pixel 21 is"), "{layout:?}: {e}");
        assert!(img.is_empty(), "{layout:?}: a refused image leaves nothing");
        assert!(p.image(1).is_err(), "{layout:?}");
        // Probe 0 again, after the failure, with probe 1's scale not carried over.
        assert_eq!(p.image(0).unwrap(), pixels[..px], "{layout:?}");
    }
}
