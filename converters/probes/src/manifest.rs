//! The capture manifest (`format-spec/manifest.md`, normative): a UTF-8 JSON file naming the
//! scene mesh, the probes (HDR images or exposure brackets), their projection and poses, and
//! the conversion parameters.
//!
//! [`Manifest::load`] parses and checks the schema; [`Manifest::probes`] expands stage groups
//! (Eq. 2), explicit probes and Bundler cameras (Eq. 3) into one list of [`ProbeEntry`] with
//! world poses and resolved paths. Relative paths resolve against the manifest's folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};
use sslf_model::pose::{RigidTransform, compose_eq3};
use sslf_model::{Pose, Projection, stage_positions};

use crate::error::ConvertError;

/// The `format` value of a manifest.
pub const MANIFEST_FORMAT: &str = "sslf-capture-manifest";
/// The manifest version this crate reads.
pub const MANIFEST_VERSION: u32 = 1;

/// The whole manifest, as parsed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`MANIFEST_FORMAT`].
    pub format: String,
    /// Always [`MANIFEST_VERSION`].
    pub version: u32,
    /// Length unit of the mesh and of every position (`"m"` by default).
    #[serde(default = "default_units")]
    pub units: String,
    /// Radiance unit of the images: `"W/(sr m^2)"` or `"relative"` (default).
    #[serde(default = "default_radiance_units")]
    pub radiance_units: String,
    /// The scene mesh.
    pub mesh: MeshSpec,
    /// Image format of every probe unless a stage or probe overrides it.
    pub image: ImageFormat,
    /// Camera response curves by name, used by brackets.
    #[serde(default)]
    pub responses: BTreeMap<String, Response>,
    /// Translation-stage groups (Eq. 2).
    #[serde(default)]
    pub stages: Vec<Stage>,
    /// Probes with explicit poses.
    #[serde(default)]
    pub probes: Vec<ExplicitProbe>,
    /// Probes posed by a Bundler `bundle.out` and M₁ (Eq. 3).
    #[serde(default)]
    pub bundler: Option<BundlerSpec>,
    /// Conversion parameters.
    #[serde(default)]
    pub parameters: Parameters,
}

fn default_units() -> String {
    "m".into()
}

fn default_radiance_units() -> String {
    "relative".into()
}

/// The scene mesh file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// `.obj`, `.gltf` or `.glb`.
    pub path: String,
    /// The file's up axis: `"+z"` (default for OBJ) or `"+y"` (default for glTF).
    #[serde(default)]
    pub up: Option<sslf_io::mesh::UpAxis>,
}

/// Projection, size and missing cone of probe images.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageFormat {
    /// A conventions.md §4 name: `angular-map` (Eq. 1), `angular-map-debevec`, `lat-long`,
    /// `mirror-ball` (any other name is refused as the manifest is read).
    pub projection: Projection,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Missing-cone half-angle around probe −Z, degrees (0 = none).
    #[serde(default)]
    pub missing_cone_deg: f32,
}

/// A camera response curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Response {
    /// `z = round(255 · min(1, gain · t · L)^(1/gamma))`, the simulator's documented curve.
    Gamma {
        /// Response gamma (> 0).
        gamma: f32,
        /// Gain (> 0).
        gain: f32,
    },
    /// A given curve: `ln_exposure[z] = g(z) = ln(L · t)` for z = 0 … 255.
    Curve {
        /// 256 values, non-decreasing over the values a bracket uses.
        ln_exposure: Vec<f32>,
    },
    /// Recovered from the brackets that use it (Debevec–Malik 1997, the paper's Ref. 12).
    Recover {
        /// Smoothness weight λ (default 10).
        #[serde(default = "default_lambda")]
        smoothness: f32,
        /// Pixels sampled per channel (default 200).
        #[serde(default = "default_samples")]
        samples: u32,
        /// Radiance of the pixel value 128 at a 1 s exposure (the curve's unknown scale;
        /// default 1, i.e. relative radiance).
        #[serde(default = "default_scale")]
        scale: f32,
    },
}

fn default_lambda() -> f32 {
    10.0
}
fn default_samples() -> u32 {
    200
}
fn default_scale() -> f32 {
    1.0
}

/// Files given as a list or as a pattern with `{k}` / `{k:0N}` (probe index) or `{e}` /
/// `{e:0N}` (exposure index).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Files {
    /// One path per item.
    List(Vec<String>),
    /// A pattern expanded for each index.
    Pattern(String),
}

/// An exposure bracket to merge into one HDR probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BracketSpec {
    /// The 8-bit exposures (binary PPM), one per exposure time.
    pub files: Files,
    /// Exposure times in seconds, one per file.
    pub exposure_times: Vec<f32>,
    /// Name of the response in the manifest's `responses`.
    pub response: String,
}

/// Where a probe's image comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// An HDR file (OpenEXR `.exr`, Radiance `.hdr`).
    Hdr(PathBuf, String),
    /// A bracket: resolved files with their manifest strings, times, response name.
    Bracket {
        /// (resolved path, path as written) per exposure.
        files: Vec<(PathBuf, String)>,
        /// Exposure times, seconds.
        times: Vec<f32>,
        /// Response name.
        response: String,
    },
}

/// A rigid transform as written: row-major rotation and translation (`x ↦ R x + t`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformSpec {
    /// Row-major 3 × 3 rotation (default identity).
    #[serde(default = "identity9")]
    pub rotation: [f32; 9],
    /// Translation (default zero).
    #[serde(default)]
    pub translation: [f32; 3],
}

impl Default for TransformSpec {
    fn default() -> Self {
        TransformSpec {
            rotation: identity9(),
            translation: [0.0; 3],
        }
    }
}

fn identity9() -> [f32; 9] {
    [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
}

impl TransformSpec {
    /// The transform.
    pub fn rigid(&self) -> RigidTransform {
        RigidTransform {
            rotation: sslf_model::pose::mat3_from_row_major(&self.rotation),
            translation: Vec3::from_array(self.translation),
        }
    }
}

/// A translation-stage group: `count` probes at Eq. 2's `P_k = start + k/count · (end − start)`
/// in the stage frame, placed in the world by `transform`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// Group name (probe `k` is called `name:k`).
    pub name: String,
    /// Stage start P_s (stage frame).
    pub start: [f32; 3],
    /// Stage end P_e (stage frame; one step past the last probe).
    pub end: [f32; 3],
    /// Number of probes n.
    pub count: u32,
    /// Probe heading about the stage frame's +Z, degrees.
    #[serde(default)]
    pub yaw_deg: f32,
    /// Stage frame → world (default identity).
    #[serde(default)]
    pub transform: TransformSpec,
    /// HDR image files, one per probe (list, or pattern in `{k}`).
    pub images: Files,
    /// Probes given as brackets instead of their HDR file, by index (as a string key).
    #[serde(default)]
    pub brackets: BTreeMap<String, BracketSpec>,
    /// Image format override.
    #[serde(default)]
    pub image: Option<ImageFormat>,
}

/// A probe with an explicit world pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplicitProbe {
    /// Name in messages (default `probes[i]`).
    #[serde(default)]
    pub name: Option<String>,
    /// Position (world).
    pub position: [f32; 3],
    /// World-from-probe rotation, row-major (default identity).
    #[serde(default = "identity9")]
    pub rotation: [f32; 9],
    /// HDR image file (exactly one of `image`, `bracket`).
    #[serde(default)]
    pub image: Option<String>,
    /// Exposure bracket.
    #[serde(default)]
    pub bracket: Option<BracketSpec>,
    /// Image format override.
    #[serde(default, rename = "format")]
    pub image_format: Option<ImageFormat>,
}

/// Probes posed by Bundler (Eq. 3: `M = M₁⁻¹ M₂`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundlerSpec {
    /// The `bundle.out` (v0.3) file.
    pub path: String,
    /// M₁: the world (Kinect) frame in the SfM coordinates, `x_sfm = R₁ x_world + T₁`.
    pub m1: TransformSpec,
    /// The probes: a Bundler camera index and an image each.
    pub probes: Vec<BundlerProbe>,
    /// Image format override.
    #[serde(default)]
    pub image: Option<ImageFormat>,
}

/// One Bundler-posed probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BundlerProbe {
    /// Camera index in the bundle file.
    pub camera: u32,
    /// HDR image file (exactly one of `image`, `bracket`).
    #[serde(default)]
    pub image: Option<String>,
    /// Exposure bracket.
    #[serde(default)]
    pub bracket: Option<BracketSpec>,
}

/// How radiance tables choose their axis (conventions.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TableAxis {
    /// The vertex normal (area-weighted).
    #[default]
    Normal,
    /// The normalized mean of the sample directions.
    Mean,
}

/// How light-source triangles are chosen from the per-triangle hit counts (Sec. 3.1.1 step 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LightSelection {
    /// The energy test (`sslf_model::emission`): every triangle bright in some probe is a
    /// light source when its measured radiance exceeds what it receives, `π L / E >
    /// emitter_threshold`. Tells a lamp from a lit wall, a sunlit floor or a white ceiling.
    #[default]
    Emission,
    /// Otsu on each triangle's *bright fraction*: bright hits over all rays that see it
    /// first (on a pixel grid of at most `visibility_rays` per probe). Independent of
    /// triangle size, but keeps brightly lit surfaces.
    BrightFraction,
    /// The paper's rule as printed: Otsu on the bright hit counts. Assumes triangles of similar
    /// size (a dense reconstructed mesh).
    HitCount,
}

impl LightSelection {
    /// The manifest's spelling.
    pub fn name(self) -> &'static str {
        match self {
            LightSelection::Emission => "emission",
            LightSelection::BrightFraction => "bright-fraction",
            LightSelection::HitCount => "hit-count",
        }
    }
}

/// What to do with probes at the same position (within `duplicate_tolerance`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DuplicatePolicy {
    /// Keep the first in manifest order, drop the others (named in the summary). Crossing
    /// stages meet at one point; the bundled sample room has such a crossing.
    #[default]
    Drop,
    /// Fail with an error naming both probes.
    Error,
}

/// Conversion parameters, all with defaults that work for a room.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Parameters {
    /// Eq. 6's maximum IDW distance d, in `units` (default: a quarter of the mesh's diagonal).
    pub max_distance: Option<f32>,
    /// Probes per IDW estimate, k (default 8).
    pub k: u32,
    /// Light-source selection rule (default `emission`).
    pub light_selection: LightSelection,
    /// Apparent albedo `π L / E` above which the `emission` rule calls a triangle a light
    /// source (default 1.5, see `sslf_model::emission::EmissionParams`).
    pub emitter_threshold: f32,
    /// Rays per probe cast to measure what each triangle is seen by, for `bright-fraction`
    /// (a pixel grid with stride ⌈√(pixels / this)⌉; default 16384).
    pub visibility_rays: u32,
    /// Radiance-table axis (default `normal`).
    pub table_axis: TableAxis,
    /// Use every n-th probe (in manifest order) for the radiance tables (default 1: all).
    pub table_probe_stride: u32,
    /// Leave out table samples whose probe→vertex segment is blocked (default true).
    pub occlusion: bool,
    /// Where a vertex's samples are read: `v + s · (c − v)`, with `c` the centroid of its
    /// largest incident light-source triangle. 0 is the paper's vertex itself, which on a
    /// coarse emitter mesh lies on the light's rim, where a probe pixel mixes light and
    /// background; the default 0.5 reads inside the light.
    pub sample_inset: f32,
    /// Read a light point's sample from a pixel wholly on its light, or else the light's
    /// radiance solved from all the probe pixels across its edge (default true; requires
    /// `occlusion`): see `sslf_model::light_read`. False reads each probe by a plain bilinear
    /// lookup, as the paper.
    pub unmix_edges: bool,
    /// Store radiance as half floats (default false).
    pub half: bool,
    /// zstd level 1–22 (default 3, zstd's own default: probes stream at ~10 ms per 500 × 500).
    pub zstd_level: i32,
    /// Byte-shuffle before zstd (default true).
    pub shuffle: bool,
    /// Replace NaN/∞ pixels by 0 instead of failing (default false).
    pub repair_nonfinite: bool,
    /// Largest fraction of a bracket's pixels that may be saturated in every exposure; they
    /// are set to the largest radiance the bracket measures (default 0.01).
    pub max_saturated_fraction: f64,
    /// Probes closer than this fraction of the mesh diagonal are duplicates (default 1e-5).
    pub duplicate_tolerance: f32,
    /// What to do with duplicates (default `drop`).
    pub duplicates: DuplicatePolicy,
    /// Most probes a manifest may describe, stages' counts and explicit probes together
    /// (default [`DEFAULT_MAX_PROBES`]): checked before anything is sized by a count.
    pub max_probes: u64,
}

/// The default of [`Parameters::max_probes`]: 2²⁰ probes, thousands of times a room's
/// capture (the paper's uses about 200), and their poses and file names take about 100 MB.
/// Before this, a stage `count` of 4 294 967 295 aborted the converter on a 51.5 GB
/// allocation.
pub const DEFAULT_MAX_PROBES: u64 = 1 << 20;

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            max_distance: None,
            k: 8,
            light_selection: LightSelection::Emission,
            emitter_threshold: sslf_model::emission::EmissionParams::default().tau,
            visibility_rays: 16384,
            table_axis: TableAxis::Normal,
            table_probe_stride: 1,
            occlusion: true,
            sample_inset: 0.5,
            unmix_edges: true,
            half: false,
            zstd_level: 3,
            shuffle: true,
            repair_nonfinite: false,
            max_saturated_fraction: 0.01,
            duplicate_tolerance: 1e-5,
            duplicates: DuplicatePolicy::Drop,
            max_probes: DEFAULT_MAX_PROBES,
        }
    }
}

/// The resolved image format of one probe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeFormat {
    /// Projection.
    pub projection: Projection,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Missing-cone half-angle, radians.
    pub missing_cone: f32,
}

/// One probe of the capture, expanded and resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeEntry {
    /// Its name in messages (`patch-x:10`, `probes[2]`, `bundler:5`).
    pub name: String,
    /// World pose.
    pub pose: Pose,
    /// Image format.
    pub format: ProbeFormat,
    /// Where the image comes from.
    pub source: Source,
}

/// Expands `{k}`, `{k:0N}` (or `{e}`…) in `pattern` with `index`.
pub fn expand_pattern(pattern: &str, key: char, index: usize) -> Result<String, String> {
    let mut out = String::with_capacity(pattern.len() + 4);
    let mut rest = pattern;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let Some(close) = rest[open..].find('}') else {
            return Err(format!("unclosed '{{' in {pattern:?}"));
        };
        let field = &rest[open + 1..open + close];
        let mut parts = field.splitn(2, ':');
        let name = parts.next().unwrap_or_default();
        if name.len() != 1 || !name.starts_with(key) {
            return Err(format!(
                "unknown field {{{field}}} in {pattern:?} (expected {{{key}}} or {{{key}:0N}})"
            ));
        }
        match parts.next() {
            None => out.push_str(&index.to_string()),
            Some(spec) => {
                let width = spec
                    .strip_prefix('0')
                    .and_then(|w| w.parse::<usize>().ok())
                    .filter(|w| *w <= 12)
                    .ok_or_else(|| format!("bad width {{{field}}} in {pattern:?}"))?;
                out.push_str(&format!("{index:0width$}"));
            }
        }
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

impl Manifest {
    /// Reads and parses a manifest; checks `format`, `version` and the schema rules that need
    /// no other file. Returns the manifest and its bytes (for the provenance hash).
    pub fn load(path: &Path) -> Result<(Manifest, Vec<u8>), ConvertError> {
        let bytes = std::fs::read(path).map_err(|source| ConvertError::MissingFile {
            item: "manifest".into(),
            path: path.to_path_buf(),
            source,
        })?;
        let m = Manifest::parse(&bytes).map_err(|message| ConvertError::Manifest {
            path: path.to_path_buf(),
            message,
        })?;
        Ok((m, bytes))
    }

    /// Parses manifest bytes and checks the rules of manifest.md that need no file.
    pub fn parse(bytes: &[u8]) -> Result<Manifest, String> {
        let m: Manifest = serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
        if m.format != MANIFEST_FORMAT {
            return Err(format!(
                "format is {:?}, expected {MANIFEST_FORMAT:?}",
                m.format
            ));
        }
        if m.version != MANIFEST_VERSION {
            return Err(format!(
                "version {} is not supported (this converter reads {MANIFEST_VERSION})",
                m.version
            ));
        }
        if !matches!(m.radiance_units.as_str(), "relative" | "W/(sr m^2)") {
            return Err(format!(
                "radiance_units {:?} must be \"relative\" or \"W/(sr m^2)\"",
                m.radiance_units
            ));
        }
        let p = &m.parameters;
        if let Some(d) = p.max_distance {
            if !(d.is_finite() && d > 0.0) {
                return Err(format!("parameters.max_distance {d} must be > 0"));
            }
        }
        if p.k == 0 {
            return Err("parameters.k must be ≥ 1".into());
        }
        if !(p.emitter_threshold.is_finite() && p.emitter_threshold > 0.0) {
            return Err("parameters.emitter_threshold must be a number > 0".into());
        }
        if p.visibility_rays == 0 {
            return Err("parameters.visibility_rays must be ≥ 1".into());
        }
        if p.table_probe_stride == 0 {
            return Err("parameters.table_probe_stride must be ≥ 1".into());
        }
        if !(0.0..=0.9).contains(&p.sample_inset) {
            return Err(format!(
                "parameters.sample_inset {} not in [0, 0.9]",
                p.sample_inset
            ));
        }
        if !(1..=22).contains(&p.zstd_level) {
            return Err(format!(
                "parameters.zstd_level {} not in 1…22",
                p.zstd_level
            ));
        }
        if !(0.0..=1.0).contains(&p.max_saturated_fraction) {
            return Err("parameters.max_saturated_fraction must be in [0, 1]".into());
        }
        if !(p.duplicate_tolerance.is_finite() && p.duplicate_tolerance >= 0.0) {
            return Err("parameters.duplicate_tolerance must be ≥ 0".into());
        }
        for (name, r) in &m.responses {
            r.check().map_err(|e| format!("responses.{name}: {e}"))?;
        }
        let mut names = std::collections::HashSet::new();
        let mut total = m.probes.len() as u64;
        for s in &m.stages {
            if s.name.is_empty() || !names.insert(s.name.as_str()) {
                return Err(format!("stage name {:?} is empty or repeated", s.name));
            }
            if s.count == 0 {
                return Err(format!("stage {}: count must be ≥ 1", s.name));
            }
            total += u64::from(s.count);
            if total > p.max_probes {
                return Err(format!(
                    "stage {}: count {} brings the manifest to {total} probes, over \
                     parameters.max_probes = {} (raise it in the manifest for a capture that \
                     large)",
                    s.name, s.count, p.max_probes
                ));
            }
        }
        if total > p.max_probes {
            return Err(format!(
                "{total} probes, over parameters.max_probes = {}",
                p.max_probes
            ));
        }
        if m.stages.is_empty() && m.probes.is_empty() && m.bundler.is_none() {
            return Err("no probes: give stages, probes or bundler".into());
        }
        Ok(m)
    }

    /// Resolves a path of the manifest against the manifest's folder.
    pub fn resolve(manifest_path: &Path, rel: &str) -> PathBuf {
        let p = Path::new(rel);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            manifest_path
                .parent()
                .unwrap_or_else(|| Path::new(""))
                .join(p)
        }
    }

    fn format_of(item: &str, f: &ImageFormat) -> Result<ProbeFormat, ConvertError> {
        let bad = |message: String| ConvertError::Invalid {
            item: item.to_string(),
            message,
        };
        let projection = f.projection;
        if f.width == 0 || f.height == 0 || f.width > 16384 || f.height > 16384 {
            return Err(bad(format!(
                "image size {}×{} not in 1…16384",
                f.width, f.height
            )));
        }
        if !(0.0..90.0).contains(&f.missing_cone_deg) {
            return Err(bad(format!(
                "missing_cone_deg {} not in [0, 90)",
                f.missing_cone_deg
            )));
        }
        Ok(ProbeFormat {
            projection,
            width: f.width,
            height: f.height,
            missing_cone: f.missing_cone_deg.to_radians(),
        })
    }

    fn bracket_source(
        &self,
        manifest_path: &Path,
        item: &str,
        b: &BracketSpec,
    ) -> Result<Source, ConvertError> {
        let bad = |message: String| ConvertError::Bracket {
            item: item.to_string(),
            message,
        };
        if !self.responses.contains_key(&b.response) {
            return Err(bad(format!(
                "response {:?} is not in the manifest's responses",
                b.response
            )));
        }
        let n = b.exposure_times.len();
        if n < 2 {
            return Err(bad("a bracket needs at least two exposures".into()));
        }
        if let Some(t) = b
            .exposure_times
            .iter()
            .find(|t| !(t.is_finite() && **t > 0.0))
        {
            return Err(bad(format!("exposure time {t} must be > 0")));
        }
        let names: Vec<String> = match &b.files {
            Files::List(l) => l.clone(),
            Files::Pattern(p) => (0..n)
                .map(|e| expand_pattern(p, 'e', e))
                .collect::<Result<_, _>>()
                .map_err(bad)?,
        };
        if names.len() != n {
            return Err(bad(format!("{} files for {n} exposure times", names.len())));
        }
        Ok(Source::Bracket {
            files: names
                .into_iter()
                .map(|s| (Manifest::resolve(manifest_path, &s), s))
                .collect(),
            times: b.exposure_times.clone(),
            response: b.response.clone(),
        })
    }

    fn one_source(
        &self,
        manifest_path: &Path,
        item: &str,
        image: &Option<String>,
        bracket: &Option<BracketSpec>,
    ) -> Result<Source, ConvertError> {
        match (image, bracket) {
            (Some(i), None) => Ok(Source::Hdr(Manifest::resolve(manifest_path, i), i.clone())),
            (None, Some(b)) => self.bracket_source(manifest_path, item, b),
            _ => Err(ConvertError::Invalid {
                item: item.to_string(),
                message: "give exactly one of image and bracket".into(),
            }),
        }
    }

    /// Every probe in manifest order (stages, then explicit probes, then Bundler probes), with
    /// world poses (Eq. 2 and Eq. 3) and resolved files. Poses are not checked here (see
    /// `validate`). Reads the Bundler file when there is one.
    pub fn probes(&self, manifest_path: &Path) -> Result<Vec<ProbeEntry>, ConvertError> {
        let mut out = Vec::new();
        let default_format = Manifest::format_of("image", &self.image)?;
        for s in &self.stages {
            let format = match &s.image {
                Some(f) => Manifest::format_of(&s.name, f)?,
                None => default_format,
            };
            let t = s.transform.rigid();
            let yaw = Mat3::from_rotation_z(s.yaw_deg.to_radians());
            let positions =
                stage_positions(Vec3::from_array(s.start), Vec3::from_array(s.end), s.count);
            let names: Vec<String> = match &s.images {
                Files::List(l) => l.clone(),
                Files::Pattern(p) => (0..s.count as usize)
                    .map(|k| expand_pattern(p, 'k', k))
                    .collect::<Result<_, _>>()
                    .map_err(|message| ConvertError::Invalid {
                        item: s.name.clone(),
                        message,
                    })?,
            };
            if names.len() != s.count as usize {
                return Err(ConvertError::Invalid {
                    item: s.name.clone(),
                    message: format!("{} images for count {}", names.len(), s.count),
                });
            }
            for key in s.brackets.keys() {
                if !key.parse::<u32>().is_ok_and(|k| k < s.count) {
                    return Err(ConvertError::Invalid {
                        item: s.name.clone(),
                        message: format!("bracket key {key:?} is not a probe index < {}", s.count),
                    });
                }
            }
            for (k, (p, file)) in positions.into_iter().zip(names).enumerate() {
                let item = format!("{}:{k}", s.name);
                let source = match s
                    .brackets
                    .iter()
                    .find(|(key, _)| key.parse::<usize>().ok() == Some(k))
                {
                    Some((_, b)) => self.bracket_source(manifest_path, &item, b)?,
                    None => Source::Hdr(Manifest::resolve(manifest_path, &file), file),
                };
                out.push(ProbeEntry {
                    name: item,
                    pose: Pose {
                        position: t.transform_point(p),
                        rotation: t.rotation * yaw,
                    },
                    format,
                    source,
                });
            }
        }
        for (i, p) in self.probes.iter().enumerate() {
            let name = p.name.clone().unwrap_or_else(|| format!("probes[{i}]"));
            let format = match &p.image_format {
                Some(f) => Manifest::format_of(&name, f)?,
                None => default_format,
            };
            let source = self.one_source(manifest_path, &name, &p.image, &p.bracket)?;
            out.push(ProbeEntry {
                pose: Pose {
                    position: Vec3::from_array(p.position),
                    rotation: sslf_model::pose::mat3_from_row_major(&p.rotation),
                },
                name,
                format,
                source,
            });
        }
        if let Some(b) = &self.bundler {
            let path = Manifest::resolve(manifest_path, &b.path);
            // Read within the text budget (a huge file is refused, not read whole), its counts
            // checked against its lines before anything is sized by them.
            let bundle = sslf_io::bundler::read_bundle_out(&path, &sslf_io::Limits::default())
                .map_err(|e| ConvertError::Bundler {
                    path: path.clone(),
                    // The error names the file already: keep only what is wrong.
                    message: match e {
                        sslf_io::IoError::Invalid { message, .. } => message,
                        other => other.to_string(),
                    },
                })?;
            let format = match &b.image {
                Some(f) => Manifest::format_of("bundler", f)?,
                None => default_format,
            };
            let m1 = b.m1.rigid();
            crate::validate::check_rotation("bundler.m1", m1.rotation)?;
            for bp in &b.probes {
                let name = format!("bundler:{}", bp.camera);
                let cam = bundle.cameras.get(bp.camera as usize).ok_or_else(|| {
                    ConvertError::Bundler {
                        path: path.clone(),
                        message: format!("{name}: the file has {} cameras", bundle.cameras.len()),
                    }
                })?;
                if !cam.is_registered() {
                    return Err(ConvertError::Bundler {
                        path: path.clone(),
                        message: format!("{name}: camera was not registered by Bundler"),
                    });
                }
                let m2 = RigidTransform::from(cam.probe_pose());
                let world = compose_eq3(&m1, &m2).map_err(|e| ConvertError::Pose {
                    item: name.clone(),
                    message: e.to_string(),
                })?;
                let source = self.one_source(manifest_path, &name, &bp.image, &bp.bracket)?;
                out.push(ProbeEntry {
                    name,
                    pose: Pose::from(world),
                    format,
                    source,
                });
            }
        }
        if out.is_empty() {
            return Err(ConvertError::Empty("the manifest lists no probes".into()));
        }
        Ok(out)
    }

    /// The parameters as `name → value` strings for the provenance (sorted, deterministic).
    pub fn parameter_strings(&self, max_distance: f32) -> BTreeMap<String, String> {
        let p = &self.parameters;
        let mut m = BTreeMap::new();
        m.insert("idw.max_distance".into(), format!("{max_distance}"));
        m.insert("idw.k".into(), p.k.to_string());
        m.insert("lights.selection".into(), p.light_selection.name().into());
        m.insert(
            "lights.emitter_threshold".into(),
            p.emitter_threshold.to_string(),
        );
        m.insert(
            "lights.visibility_rays".into(),
            p.visibility_rays.to_string(),
        );
        m.insert(
            "table.axis".into(),
            match p.table_axis {
                TableAxis::Normal => "normal",
                TableAxis::Mean => "mean",
            }
            .into(),
        );
        m.insert(
            "table.probe_stride".into(),
            p.table_probe_stride.to_string(),
        );
        m.insert("table.occlusion".into(), p.occlusion.to_string());
        m.insert("table.sample_inset".into(), p.sample_inset.to_string());
        m.insert("table.unmix_edges".into(), p.unmix_edges.to_string());
        m.insert("storage.half".into(), p.half.to_string());
        m.insert("storage.zstd_level".into(), p.zstd_level.to_string());
        m.insert("storage.shuffle".into(), p.shuffle.to_string());
        m.insert("repair.nonfinite".into(), p.repair_nonfinite.to_string());
        m.insert(
            "repair.max_saturated_fraction".into(),
            p.max_saturated_fraction.to_string(),
        );
        m.insert(
            "check.duplicate_tolerance".into(),
            p.duplicate_tolerance.to_string(),
        );
        m.insert(
            "check.duplicates".into(),
            match p.duplicates {
                DuplicatePolicy::Drop => "drop",
                DuplicatePolicy::Error => "error",
            }
            .into(),
        );
        m
    }
}

impl Response {
    /// Checks the response's own numbers.
    pub fn check(&self) -> Result<(), String> {
        match self {
            Response::Gamma { gamma, gain } => {
                if !(gamma.is_finite() && *gamma > 0.0 && gain.is_finite() && *gain > 0.0) {
                    return Err("gamma and gain must be > 0".into());
                }
            }
            Response::Curve { ln_exposure } => {
                if ln_exposure.len() != 256 {
                    return Err(format!(
                        "ln_exposure has {} values, expected 256",
                        ln_exposure.len()
                    ));
                }
                if ln_exposure[1..255].iter().any(|v| !v.is_finite()) {
                    return Err("ln_exposure[1..255] must be finite".into());
                }
                if ln_exposure.windows(2).any(|w| w[1] < w[0]) {
                    return Err("ln_exposure must be non-decreasing".into());
                }
            }
            Response::Recover {
                smoothness,
                samples,
                scale,
            } => {
                if !(smoothness.is_finite() && *smoothness >= 0.0) {
                    return Err("smoothness must be ≥ 0".into());
                }
                if !(16..=4096).contains(samples) {
                    return Err("samples must be in 16…4096".into());
                }
                if !(scale.is_finite() && *scale > 0.0) {
                    return Err("scale must be > 0".into());
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_expand_with_padding() {
        assert_eq!(expand_pattern("p_{k:02}.exr", 'k', 7).unwrap(), "p_07.exr");
        assert_eq!(expand_pattern("p_{k}.exr", 'k', 12).unwrap(), "p_12.exr");
        assert_eq!(expand_pattern("b_{e}_{e:03}", 'e', 3).unwrap(), "b_3_003");
        assert_eq!(expand_pattern("plain.exr", 'k', 3).unwrap(), "plain.exr");
        assert!(expand_pattern("p_{x}.exr", 'k', 1).is_err());
        assert!(expand_pattern("p_{k:2}.exr", 'k', 1).is_err());
        assert!(expand_pattern("p_{k.exr", 'k', 1).is_err());
    }

    #[test]
    fn unknown_keys_and_wrong_format_are_rejected() {
        let ok = r#"{"format":"sslf-capture-manifest","version":1,"mesh":{"path":"m.obj"},
            "image":{"projection":"lat-long","width":8,"height":4},
            "probes":[{"position":[1,1,1],"image":"a.exr"}]}"#;
        assert!(Manifest::parse(ok.as_bytes()).is_ok());
        let typo = ok.replace("\"version\":1", "\"version\":1,\"verison\":1");
        assert!(
            Manifest::parse(typo.as_bytes())
                .unwrap_err()
                .contains("verison")
        );
        let v2 = ok.replace("\"version\":1", "\"version\":2");
        assert!(
            Manifest::parse(v2.as_bytes())
                .unwrap_err()
                .contains("version 2")
        );
        let fmt = ok.replace("sslf-capture-manifest", "other");
        assert!(Manifest::parse(fmt.as_bytes()).is_err());
    }

    /// Eq. 3 through a Bundler file: world poses are built, turned into SfM poses by M₁,
    /// written as Bundler cameras, and must come back from the manifest within f32 rounding.
    #[test]
    fn bundler_probes_get_their_world_pose_back() {
        use sslf_model::pose::PROBE_TO_BUNDLER_CAMERA;
        let dir = tempfile::tempdir().unwrap();
        let m1 = RigidTransform {
            rotation: Mat3::from_rotation_x(0.4) * Mat3::from_rotation_z(-1.1),
            translation: Vec3::new(0.3, -2.0, 0.7),
        };
        let world = [
            Pose {
                position: Vec3::new(1.0, 2.0, 1.2),
                rotation: Mat3::from_rotation_z(0.5),
            },
            Pose {
                position: Vec3::new(2.5, 0.5, 0.4),
                rotation: Mat3::from_rotation_z(-2.0) * Mat3::from_rotation_y(0.1),
            },
        ];
        let mut text = format!("# Bundle file v0.3\n{} 0\n", world.len());
        for w in &world {
            // M₂ = M₁ M; Bundler stores R = P M₂.Rᵀ, t = −R M₂.T.
            let m2 = m1.then_after(&RigidTransform::from(*w));
            let r = PROBE_TO_BUNDLER_CAMERA * m2.rotation.transpose();
            let t = -(r * m2.translation);
            text += "500 0 0\n";
            for row in 0..3 {
                let v = r.row(row);
                text += &format!("{} {} {}\n", v.x, v.y, v.z);
            }
            text += &format!("{} {} {}\n", t.x, t.y, t.z);
        }
        std::fs::write(dir.path().join("bundle.out"), text).unwrap();
        let r = m1.rotation.transpose().to_cols_array();
        let json = format!(
            r#"{{"format":"sslf-capture-manifest","version":1,"mesh":{{"path":"m.obj"}},
            "image":{{"projection":"lat-long","width":8,"height":4}},
            "bundler":{{"path":"bundle.out","m1":{{"rotation":{r:?},"translation":{:?}}},
              "probes":[{{"camera":0,"image":"a.exr"}},{{"camera":1,"image":"b.exr"}}]}}}}"#,
            m1.translation.to_array()
        );
        let path = dir.path().join("manifest.json");
        std::fs::write(&path, json).unwrap();
        let (m, _) = Manifest::load(&path).unwrap();
        let probes = m.probes(&path).unwrap();
        assert_eq!(probes.len(), 2);
        for (p, w) in probes.iter().zip(&world) {
            assert!(
                (p.pose.position - w.position).abs().max_element() < 1e-5,
                "{p:?}"
            );
            let d = (p.pose.rotation - w.rotation).to_cols_array();
            assert!(d.iter().all(|x| x.abs() < 1e-5), "{p:?}");
        }
        assert_eq!(probes[1].name, "bundler:1");
        assert_eq!(
            probes[0].source,
            Source::Hdr(dir.path().join("a.exr"), "a.exr".into())
        );
    }
}
