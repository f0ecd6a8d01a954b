//! File-level metadata, MessagePack-encoded as a map with string keys so that readers skip keys
//! they do not know.

use std::collections::BTreeMap;
use std::io::Write;

use serde::{Deserialize, Serialize};

use crate::error::{ContainerError, Result};
use crate::reader::Container;
use crate::section::{DType, kinds};
use crate::writer::{ContainerWriter, Storage};

/// Coordinate convention of the world frame.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Coordinates {
    /// Always "right" in version 1.
    pub handedness: String,
    /// Always "+Z" in version 1.
    pub up: String,
    /// Length unit of positions ("m" unless stated).
    pub units: String,
}

impl Default for Coordinates {
    fn default() -> Self {
        Coordinates {
            handedness: "right".into(),
            up: "+Z".into(),
            units: "m".into(),
        }
    }
}

/// Colour space and radiance units of every stored RGB value.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Color {
    /// "linear-rec709" unless stated.
    pub space: String,
    /// "W/(sr m^2)" for absolute radiance, "relative" when the capture's scale is unknown.
    pub radiance_units: String,
}

impl Default for Color {
    fn default() -> Self {
        Color {
            space: "linear-rec709".into(),
            radiance_units: "relative".into(),
        }
    }
}

/// A source file a converter read, with its hash.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct SourceFile {
    /// Path as given to the converter.
    pub path: String,
    /// "sha256:" followed by the hex digest of its bytes.
    pub hash: String,
}

/// Where the file came from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Provenance {
    /// The program that wrote the file ("sslf convert probes", …).
    pub converter: String,
    /// Its version.
    pub converter_version: String,
    /// Its parameters, by name.
    pub parameters: BTreeMap<String, String>,
    /// Hash of the manifest or main input.
    pub manifest_hash: String,
    /// Every input file.
    pub sources: Vec<SourceFile>,
}

/// How the converter means the light field to be read back (spec §7): the reconstruction
/// settings it chose, as numbers, so that a reader renders what the converter decided. A
/// field a writer leaves out (`None`) leaves the choice to the reader.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Reconstruction {
    /// Probes blended per indirect-light estimate (Eq. 6's k), ≥ 1.
    pub idw_k: Option<u32>,
    /// Eq. 6's maximum probe distance d, in `coordinates.units`, finite and > 0.
    pub idw_max_distance: Option<f32>,
}

impl Reconstruction {
    /// Whether it states nothing.
    pub fn is_empty(&self) -> bool {
        self.idw_k.is_none() && self.idw_max_distance.is_none()
    }

    /// Checks the value rules of spec §7 (k ≥ 1, d finite and > 0).
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.idw_k == Some(0) {
            return Err("reconstruction.idw_k must be ≥ 1".into());
        }
        if let Some(d) = self.idw_max_distance {
            if !(d.is_finite() && d > 0.0) {
                return Err(format!(
                    "reconstruction.idw_max_distance {d} must be finite and > 0"
                ));
            }
        }
        Ok(())
    }
}

/// The metadata section (spec §7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Metadata {
    /// "major.minor" of the format the file follows.
    pub format_version: String,
    /// World frame convention.
    pub coordinates: Coordinates,
    /// Colour space and units.
    pub color: Color,
    /// Name of the radiance tables' angular parameterization (conventions §5).
    pub angular_parameterization: String,
    /// Name of the kd-tree layout (conventions §6).
    pub kdtree_layout: String,
    /// Origin of the data.
    pub provenance: Provenance,
    /// The reconstruction settings the converter chose (left out of the bytes when empty, so
    /// files that state none are what they were before the key existed).
    #[serde(skip_serializing_if = "Reconstruction::is_empty")]
    pub reconstruction: Reconstruction,
    /// Free-form keys for users.
    pub user: BTreeMap<String, String>,
}

impl Default for Metadata {
    fn default() -> Self {
        Metadata {
            format_version: format!("{}.{}", crate::header::MAJOR, crate::header::MINOR),
            coordinates: Coordinates::default(),
            color: Color::default(),
            angular_parameterization: "azimuthal-equidistant-v1".into(),
            kdtree_layout: "implicit-median-v1".into(),
            provenance: Provenance::default(),
            reconstruction: Reconstruction::default(),
            user: BTreeMap::new(),
        }
    }
}

impl Metadata {
    /// The MessagePack bytes (a map with named fields; deterministic: maps are sorted).
    pub fn to_msgpack(&self) -> Result<Vec<u8>> {
        rmp_serde::to_vec_named(self)
            .map_err(|e| ContainerError::InvalidInput(format!("metadata: {e}")))
    }

    /// Writes the metadata section.
    pub fn write<W: Write>(&self, w: &mut ContainerWriter<W>) -> Result<()> {
        w.write_section(
            kinds::METADATA,
            DType::Bytes,
            1,
            &self.to_msgpack()?,
            Storage::Raw,
        )
    }
}

impl Container {
    /// The metadata, checked against the memory budget before decoding.
    pub fn metadata(&self) -> Result<Metadata> {
        let e = self
            .section(kinds::METADATA)
            .ok_or(ContainerError::MissingSection("metadata"))?;
        let (offset, len) = (e.offset, e.decoded_len);
        if len > self.limits().max_metadata_bytes {
            return Err(ContainerError::LimitExceeded {
                where_: "metadata".into(),
                offset,
                requested: len,
                limit: self.limits().max_metadata_bytes,
                what: "max_metadata_bytes",
            });
        }
        let bytes = self.read_all::<u8>(kinds::METADATA)?;
        let m: Metadata = rmp_serde::from_slice(&bytes).map_err(|e| {
            ContainerError::format(
                "metadata",
                offset,
                format!("not valid MessagePack metadata: {e}"),
            )
        })?;
        let major = m
            .format_version
            .split('.')
            .next()
            .and_then(|s| s.parse::<u16>().ok());
        m.reconstruction
            .validate()
            .map_err(|message| ContainerError::format("metadata", offset, message))?;
        if major != Some(crate::header::MAJOR) {
            return Err(ContainerError::format(
                "metadata",
                offset,
                format!(
                    "format_version {:?} does not match the header",
                    m.format_version
                ),
            ));
        }
        Ok(m)
    }
}
