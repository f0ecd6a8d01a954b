//! The knobs `sslf tradeoffs` sweeps, one at a time from the defaults: what each setting
//! changes in the capture, the conversion or the read.

use serde_json::{Value, json};

/// The stage a knob acts on (its time is the one a knob's plot shows).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Making the probe images (the simulator stands in for a camera and a stage).
    Capture,
    /// `sslf convert probes`.
    Convert,
    /// Rendering from the container (`sslf check`, the object view).
    Read,
}

impl Stage {
    /// The stage's name in tables and plots.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Capture => "capture",
            Stage::Convert => "convert",
            Stage::Read => "read",
        }
    }
}

/// Where a point's probe images come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Capture {
    /// The probes committed beside the scene's manifest, every `stride`-th of each stage
    /// (stride 1: all of them).
    Committed {
        /// Keep probe k of a stage when k is a multiple of this.
        stride: u32,
    },
    /// Rendered again by the simulator at this many samples per pixel and this size.
    Simulated {
        /// Samples per pixel.
        spp: u32,
        /// Width × height of every probe.
        size: (u32, u32),
        /// A uniform grid of about this many probes over the room's free space instead of
        /// the scene's stage lines (`sslf simulate --probe-grid`).
        grid: Option<u32>,
    },
}

/// How the container is read.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Read {
    /// Samples per pixel of the check (the object view renders 4 × as many).
    pub spp: u32,
    /// Eq. 6's k (`None`: the container's).
    pub k: Option<u32>,
    /// Eq. 6's d (`None`: the container's).
    pub max_distance: Option<f32>,
    /// Probe visibility tested where the plan calls for it.
    pub visibility: bool,
    /// The distant-light map built and used.
    pub distant_map: bool,
}

/// One configuration of the whole chain.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The probe images.
    pub capture: Capture,
    /// Manifest `parameters` replaced for the conversion (format-spec/manifest.md).
    pub params: Vec<(&'static str, Value)>,
    /// The read.
    pub read: Read,
}

/// One setting of a knob: its label and the point it makes.
#[derive(Clone, Debug)]
pub struct Setting {
    /// The label in tables and on plots ("stride 4").
    pub label: String,
    /// The configuration.
    pub point: Point,
    /// Whether this is the default configuration.
    pub is_default: bool,
}

/// A knob and its settings.
#[derive(Clone, Debug)]
pub struct Knob {
    /// Short name, also the plot's file name ("table-stride").
    pub name: &'static str,
    /// What it is, for the page.
    pub what: &'static str,
    /// The stage it acts on.
    pub stage: Stage,
    /// Its settings, in the order of the table.
    pub settings: Vec<Setting>,
}

/// The probes' own size and spp in the committed capture (what `Capture::Simulated` of the
/// default settings renders again).
#[derive(Clone, Copy, Debug)]
pub struct CaptureDefaults {
    /// Samples per pixel of the committed probes.
    pub spp: u32,
    /// Their width × height.
    pub size: (u32, u32),
    /// How many there are (a grid placement is asked for as many).
    pub probes: u32,
}

/// The default configuration: the committed probes, the manifest's parameters, the reader's
/// defaults at 4 spp.
pub fn default_point() -> Point {
    Point {
        capture: Capture::Committed { stride: 1 },
        params: Vec::new(),
        read: Read {
            spp: crate::cmd::DEFAULT_SPP,
            k: None,
            max_distance: None,
            visibility: true,
            distant_map: true,
        },
    }
}

/// A change of the default point that makes one setting.
type Change = Box<dyn Fn(&mut Point)>;

/// A knob from its settings, each a label and a change of the default point; `default` is
/// the label of the setting that leaves the point as it is.
fn knob(
    name: &'static str,
    what: &'static str,
    stage: Stage,
    default: &str,
    settings: Vec<(String, Change)>,
) -> Knob {
    let settings = settings
        .into_iter()
        .map(|(label, change)| {
            let mut point = default_point();
            change(&mut point);
            Setting {
                is_default: label == default,
                label,
                point,
            }
        })
        .collect();
    Knob {
        name,
        what,
        stage,
        settings,
    }
}

/// A change that sets one manifest parameter.
fn param(key: &'static str, value: Value) -> Change {
    Box::new(move |p: &mut Point| {
        p.params.retain(|(k, _)| *k != key);
        p.params.push((key, value.clone()));
    })
}

/// Settings of a manifest parameter; the one equal to `default` (the parameter's default,
/// format-spec/manifest.md) leaves the manifest as it is, so the default is measured once.
fn param_settings(
    key: &'static str,
    values: &[(&str, Value)],
    default: &Value,
) -> Vec<(String, Change)> {
    values
        .iter()
        .map(|(label, v)| {
            let change = if v == default {
                Box::new(|_: &mut Point| {})
            } else {
                param(key, v.clone())
            };
            (label.to_string(), change)
        })
        .collect()
}

/// `(label, value)` pairs `"{name} {value}"` for numeric values.
fn numbered(name: &str, values: &[Value]) -> Vec<(String, Value)> {
    values
        .iter()
        .map(|v| (format!("{name} {v}"), v.clone()))
        .collect()
}

/// [`param_settings`] over [`numbered`] values.
fn numeric(
    key: &'static str,
    name: &str,
    values: &[Value],
    default: Value,
) -> Vec<(String, Change)> {
    let pairs = numbered(name, values);
    let refs: Vec<(&str, Value)> = pairs.iter().map(|(l, v)| (l.as_str(), v.clone())).collect();
    param_settings(key, &refs, &default)
}

/// Every knob of the full sweep. `capture` is the committed capture's spp and size: the
/// capture knobs render it again at other settings (and once at its own, to time it).
pub fn full(capture: CaptureDefaults) -> Vec<Knob> {
    let (w, h) = capture.size;
    let sim = move |spp: u32, size: (u32, u32)| -> Change {
        Box::new(move |p: &mut Point| {
            p.capture = Capture::Simulated {
                spp,
                size,
                grid: None,
            }
        })
    };
    let grid: Change = Box::new(move |p: &mut Point| {
        p.capture = Capture::Simulated {
            spp: capture.spp,
            size: capture.size,
            grid: Some(capture.probes),
        }
    });
    let spp_label = |s: u32| format!("{s} spp");
    let size_label = |(a, b): (u32, u32)| format!("{a}x{b}");
    let mut spps = vec![16, 64, capture.spp];
    spps.sort_unstable();
    spps.dedup();
    let half = ((w / 2).max(1), (h / 2).max(1));
    let read = |f: fn(&mut Read, f64), values: &[f64], label: fn(f64) -> String| {
        values
            .iter()
            .map(|&v| {
                let change: Change = Box::new(move |p: &mut Point| f(&mut p.read, v));
                (label(v), change)
            })
            .collect::<Vec<_>>()
    };
    vec![
        knob(
            "probes",
            "probe count: every n-th probe of each stage line of the committed capture",
            Stage::Capture,
            "every probe",
            probe_strides(&[1, 2, 4]),
        ),
        knob(
            "capture-spp",
            "the probes' samples per pixel (the simulator's noise stands for a camera's)",
            Stage::Capture,
            &spp_label(capture.spp),
            spps.iter()
                .map(|&s| (spp_label(s), sim(s, capture.size)))
                .collect(),
        ),
        knob(
            "resolution",
            "the probes' size in pixels, at the committed spp",
            Stage::Capture,
            &size_label(capture.size),
            vec![
                (size_label(half), sim(capture.spp, half)),
                (size_label(capture.size), sim(capture.spp, capture.size)),
            ],
        ),
        knob(
            "placement",
            "where the probes stand, as many at the committed spp and size: the scene's stage \
             lines, or a uniform grid over the room's free space (`sslf simulate --probe-grid`)",
            Stage::Capture,
            "stage lines",
            vec![
                ("stage lines".into(), sim(capture.spp, capture.size)),
                ("uniform grid".into(), grid),
            ],
        ),
        knob(
            "table-stride",
            "radiance tables from every n-th probe (`table_probe_stride`)",
            Stage::Convert,
            "stride 1",
            numeric(
                "table_probe_stride",
                "stride",
                &[json!(1), json!(2), json!(4), json!(8)],
                json!(1),
            ),
        ),
        knob(
            "sample-inset",
            "where a light vertex's samples are read, as a fraction towards its triangle's centroid (`sample_inset`)",
            Stage::Convert,
            "inset 0.5",
            numeric(
                "sample_inset",
                "inset",
                &[json!(0.0), json!(0.25), json!(0.5), json!(0.75)],
                json!(0.5),
            ),
        ),
        knob(
            "unmix-edges",
            "light samples on a light's edge pixels solved for the background (`unmix_edges`)",
            Stage::Convert,
            "unmix on",
            param_settings(
                "unmix_edges",
                &[("unmix on", json!(true)), ("unmix off", json!(false))],
                &json!(true),
            ),
        ),
        knob(
            "light-selection",
            "which triangles are light sources (`light_selection`, Sec. 3.1.1 step 3)",
            Stage::Convert,
            "emission",
            param_settings(
                "light_selection",
                &[
                    ("emission", json!("emission")),
                    ("bright-fraction", json!("bright-fraction")),
                    ("hit-count", json!("hit-count")),
                ],
                &json!("emission"),
            ),
        ),
        knob(
            "precision",
            "radiance stored as 32- or 16-bit floats (`half`)",
            Stage::Convert,
            "f32",
            param_settings(
                "half",
                &[("f32", json!(false)), ("f16", json!(true))],
                &json!(false),
            ),
        ),
        knob(
            "zstd-level",
            "zstd compression level of every chunk (`zstd_level`; lossless)",
            Stage::Convert,
            "level 3",
            numeric(
                "zstd_level",
                "level",
                &[json!(1), json!(3), json!(9), json!(19)],
                json!(3),
            ),
        ),
        knob(
            "shuffle",
            "byte shuffle before zstd (`shuffle`; lossless)",
            Stage::Convert,
            "shuffle on",
            param_settings(
                "shuffle",
                &[("shuffle on", json!(true)), ("shuffle off", json!(false))],
                &json!(true),
            ),
        ),
        knob(
            "k",
            "probes blended per ray (Eq. 6's k; the manifests give 8, stored in the container)",
            Stage::Read,
            "k 8 (container's)",
            stored_among(
                read(
                    |r, v| r.k = Some(v as u32),
                    &[1.0, 3.0, 16.0],
                    |v| format!("k {v}"),
                ),
                2,
                "k 8 (container's)",
            ),
        ),
        knob(
            "d",
            "the largest probe distance blended (Eq. 6's d; the container's comes from the probes' spacing)",
            Stage::Read,
            "d container's",
            stored_among(
                read(
                    |r, v| r.max_distance = Some(v as f32),
                    &[0.5, 1.0, 2.0],
                    |v| format!("d {v}"),
                ),
                3,
                "d container's",
            ),
        ),
        knob(
            "visibility",
            "probes tested for seeing the surface point before they are blended",
            Stage::Read,
            "visibility on",
            vec![
                ("visibility on".into(), Box::new(|_: &mut Point| {})),
                (
                    "visibility off".into(),
                    Box::new(|p: &mut Point| p.read.visibility = false),
                ),
            ],
        ),
        knob(
            "read-spp",
            "samples per pixel of the render (the object view at 4 × as many)",
            Stage::Read,
            "4 spp",
            read(
                |r, v| r.spp = v as u32,
                &[1.0, 4.0, 16.0],
                |v| format!("{v} spp"),
            ),
        ),
        knob(
            "distant-map",
            "the distant-light map: leaving rays sharpened to the sun and sky they see, surface points read from probes that agree about the sun",
            Stage::Read,
            "map on",
            vec![
                ("map on".into(), Box::new(|_: &mut Point| {})),
                (
                    "map off".into(),
                    Box::new(|p: &mut Point| p.read.distant_map = false),
                ),
            ],
        ),
    ]
}

/// The reduced sweep of `--quick`: one knob per stage, two settings each, nothing rendered
/// by the simulator.
pub fn quick() -> Vec<Knob> {
    vec![
        knob(
            "probes",
            "probe count: every n-th probe of each stage line of the committed capture",
            Stage::Capture,
            "every probe",
            probe_strides(&[1, 4]),
        ),
        knob(
            "table-stride",
            "radiance tables from every n-th probe (`table_probe_stride`)",
            Stage::Convert,
            "stride 1",
            numeric(
                "table_probe_stride",
                "stride",
                &[json!(1), json!(4)],
                json!(1),
            ),
        ),
        knob(
            "k",
            "probes blended per ray (Eq. 6's k; the manifests give 8, stored in the container)",
            Stage::Read,
            "k 8 (container's)",
            vec![
                ("k 2".into(), Box::new(|p: &mut Point| p.read.k = Some(2))),
                ("k 8 (container's)".into(), Box::new(|_: &mut Point| {})),
            ],
        ),
    ]
}

/// `settings` with, at `at`, the setting `label` that leaves the point as it is: the value the
/// container stores, whatever it is.
fn stored_among(
    mut settings: Vec<(String, Change)>,
    at: usize,
    label: &str,
) -> Vec<(String, Change)> {
    let keep: Change = Box::new(|_: &mut Point| {});
    settings.insert(at.min(settings.len()), (label.to_string(), keep));
    settings
}

/// Settings keeping every n-th probe of each stage.
fn probe_strides(strides: &[u32]) -> Vec<(String, Change)> {
    strides
        .iter()
        .map(|&s| {
            let label = match s {
                1 => "every probe".to_string(),
                2 => "every 2nd".to_string(),
                3 => "every 3rd".to_string(),
                _ => format!("every {s}th"),
            };
            let change: Change =
                Box::new(move |p: &mut Point| p.capture = Capture::Committed { stride: s });
            (label, change)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_knob_has_exactly_one_default_and_it_is_the_default_point() {
        let knobs = full(CaptureDefaults {
            spp: 256,
            size: (128, 64),
            probes: 163,
        });
        for k in knobs.iter().chain(&quick()) {
            let defaults: Vec<_> = k.settings.iter().filter(|s| s.is_default).collect();
            assert_eq!(defaults.len(), 1, "knob {}", k.name);
            let d = &defaults[0].point;
            // A simulated capture at the committed settings stands for the default capture
            // (it is rendered to time it); every other part is the default's.
            let expected = match d.capture {
                Capture::Simulated {
                    spp: 256,
                    size: (128, 64),
                    grid: None,
                } => Point {
                    capture: d.capture.clone(),
                    ..default_point()
                },
                _ => default_point(),
            };
            assert_eq!(d, &expected, "knob {}", k.name);
            // Every other setting changes the point.
            for s in k.settings.iter().filter(|s| !s.is_default) {
                assert_ne!(&s.point, d, "knob {} {}", k.name, s.label);
            }
        }
    }
}
