//! Container benchmarks: open cost, one-probe reads, decode throughput against raw zstd, size
//! against a folder of float OpenEXR files.
//!
//! `cargo bench -p sslf-container --bench container -- [--size-mib N] [--width W] [--reps R]
//! [--no-exr]` generates a synthetic light field of about N MiB (default 64; the figure
//! uses 1024) of W × W/2 lat-long probes (default 512), and prints one table; each full decode
//! is timed R times (default 5), interleaved with its reference, and the fastest kept. Machines are shared and
//! noisy: every figure that matters is a ratio against a reference measured in the same run.

use std::path::Path;
use std::time::{Duration, Instant};

use sslf_container::synthetic::{self, Spec};
use sslf_container::{Container, FileWriter, WriteOptions, kinds};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn write_file(path: &Path, spec: &Spec) -> f64 {
    let t = Instant::now();
    let mut w = FileWriter::create(path, WriteOptions::default()).unwrap();
    synthetic::write(w.sections(), spec).unwrap();
    w.commit().unwrap();
    t.elapsed().as_secs_f64()
}

fn open_time(path: &Path, reps: usize) -> Duration {
    median(
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                let c = Container::open(path).unwrap();
                std::hint::black_box(c.sections().len());
                t.elapsed()
            })
            .collect(),
    )
}

fn exr_folder_size(dir: &Path, spec: &Spec) -> u64 {
    use exr::prelude::*;
    std::fs::create_dir_all(dir).unwrap();
    let mut total = 0;
    for i in 0..spec.probes {
        let img = synthetic::probe_image(spec, i);
        let (w, h) = (spec.width as usize, spec.width as usize / 2);
        let layer = Layer::new(
            (w, h),
            LayerAttributes::named("probe"),
            Encoding::SMALL_LOSSLESS,
            SpecificChannels::rgb(|p: Vec2<usize>| {
                let c = img[p.y() * w + p.x()];
                (c[0], c[1], c[2])
            }),
        );
        let path = dir.join(format!("probe-{i:05}.exr"));
        Image::from_layer(layer).write().to_file(&path).unwrap();
        total += std::fs::metadata(&path).unwrap().len();
        std::fs::remove_file(&path).unwrap();
    }
    total
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: u64| -> u64 {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let size_mib = arg("--size-mib", 64);
    let width = arg("--width", 512) as u32;
    let with_exr = !args.iter().any(|a| a == "--no-exr");
    let reps = arg("--reps", 5).max(1) as usize;

    let dir = tempfile::tempdir().unwrap();
    // Stored bytes per probe: about 12 bytes per pixel at the ~1.7 ratio the noise allows.
    let probe_bytes = (width as u64 * (width as u64 / 2) * 12) as f64 / 1.72;
    let probes = ((size_mib as f64 * (1u64 << 20) as f64 / probe_bytes).ceil() as usize).max(2);
    let big = Spec {
        probes,
        width,
        cells: 64,
        tables: 2000,
        two_plane_probes: 0,
    };
    // About 1 MiB: one 512 × 256 probe and a few tables.
    let small = Spec {
        probes: 1,
        width: 512,
        cells: 16,
        tables: 200,
        two_plane_probes: 0,
    };
    let big_path = dir.path().join("big.sslf");
    let small_path = dir.path().join("small.sslf");
    let write_s = write_file(&big_path, &big);
    write_file(&small_path, &small);
    let big_len = std::fs::metadata(&big_path).unwrap().len();
    let small_len = std::fs::metadata(&small_path).unwrap().len();

    // open: header, footer, table only.
    let open_big = open_time(&big_path, 200);
    let open_small = open_time(&small_path, 200);

    // one probe image, each from a fresh container (no cache help), probes spread over the file.
    let one_probe = median(
        (0..31)
            .map(|k| {
                let c = Container::open(&big_path).unwrap();
                let p = c.probes().unwrap().unwrap();
                let i = (k * 7919) % p.len();
                let t = Instant::now();
                std::hint::black_box(p.image(i).unwrap());
                t.elapsed()
            })
            .collect(),
    );

    // full decode through the reader vs raw zstd of the very same chunk bytes.
    let c = Container::open(&big_path).unwrap();
    let p = c.probes().unwrap().unwrap();
    let decoded_bytes = c.section(kinds::PROBE_PIXELS).unwrap().decoded_len;
    let chunks = c.chunks(kinds::PROBE_PIXELS).unwrap();
    let stored = c.stored_bytes(kinds::PROBE_PIXELS).unwrap();
    // Raw zstd at its best: one context and one buffer for every chunk.
    let mut buf = vec![0u8; chunks.iter().map(|ch| ch.rows as usize * 12).max().unwrap()];
    let mut dctx = zstd::bulk::Decompressor::new().unwrap();
    // The same through one reused buffer (`image_into`), as a caller decoding every probe in
    // turn would.
    let mut img = Vec::new();
    // Each pass `reps` times, the three interleaved round by round, the fastest of each kept:
    // a pass over the file takes a tenth of a second, and a shared machine's stalls land on
    // one round, not on one of the three.
    let (mut ours, mut ours_into, mut raw) = (f64::MAX, f64::MAX, f64::MAX);
    for _ in 0..reps {
        let t = Instant::now();
        for i in 0..p.len() {
            std::hint::black_box(p.image(i).unwrap());
        }
        ours = ours.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for i in 0..p.len() {
            p.image_into(i, &mut img).unwrap();
            std::hint::black_box(&img);
        }
        ours_into = ours_into.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        for ch in chunks.iter() {
            let s = &stored[ch.offset as usize..ch.offset as usize + ch.stored_len as usize];
            std::hint::black_box(dctx.decompress_to_buffer(s, &mut buf[..]).unwrap());
        }
        raw = raw.min(t.elapsed().as_secs_f64());
    }
    let gib = |b: u64, s: f64| b as f64 / s / (1u64 << 30) as f64;

    println!(
        "sslf-container bench: {} probes of {}×{} lat-long, {} tables, file {:.1} MiB (written in {write_s:.2} s); decoder's hot loops: {}",
        big.probes,
        width,
        width / 2,
        big.tables,
        big_len as f64 / (1u64 << 20) as f64,
        sslf_container::simd_path()
    );
    println!();
    println!("| measure | value | reference | ratio |");
    println!("|---|---|---|---|");
    println!(
        "| open (header + table) | {:.1} µs on {:.1} MiB | {:.1} µs on {:.2} MiB | {:.2}× |",
        open_big.as_secs_f64() * 1e6,
        big_len as f64 / (1u64 << 20) as f64,
        open_small.as_secs_f64() * 1e6,
        small_len as f64 / (1u64 << 20) as f64,
        open_big.as_secs_f64() / open_small.as_secs_f64()
    );
    println!(
        "| read one probe ({:.2} MiB decoded) | {:.2} ms | | |",
        (width as u64 * width as u64 / 2 * 12) as f64 / (1u64 << 20) as f64,
        one_probe.as_secs_f64() * 1e3
    );
    println!(
        "| decode all probe pixels (`image`, a new buffer each) | {:.2} GiB/s | raw zstd of the same chunks {:.2} GiB/s | {:.2}× the throughput |",
        gib(decoded_bytes, ours),
        gib(decoded_bytes, raw),
        raw / ours
    );
    println!(
        "| decode all probe pixels (`image_into`, one buffer) | {:.2} GiB/s | raw zstd of the same chunks {:.2} GiB/s | {:.2}× the throughput |",
        gib(decoded_bytes, ours_into),
        gib(decoded_bytes, raw),
        raw / ours_into
    );
    if with_exr {
        let exr = exr_folder_size(&dir.path().join("exr"), &big);
        let pixels = c.section(kinds::PROBE_PIXELS).unwrap().stored_len;
        println!(
            "| probe pixels stored | {:.1} MiB (zstd-3 + shuffle) | folder of f32 EXR, ZIP: {:.1} MiB | {:.3}× |",
            pixels as f64 / (1u64 << 20) as f64,
            exr as f64 / (1u64 << 20) as f64,
            pixels as f64 / exr as f64
        );
    }
}
