//! Writing a preset back to TOML after edits in the explorer: the original text's tables
//! are kept (sweep, coverage, detour, model) and the object and rings are replaced by the
//! edited values. The result is loaded back and checked before anything is written.

use std::path::Path;

use glam::DVec3;
use toml::{Table, Value};

use super::Preset;
use crate::model::Shape;

fn vec3(v: DVec3) -> Value {
    Value::Array(v.to_array().iter().map(|&x| Value::Float(x)).collect())
}

fn object_table(shape: &Shape) -> Table {
    let mut t = Table::new();
    t.insert("shape".into(), Value::String(shape.kind_name().into()));
    match shape {
        Shape::Mesh(mesh) => {
            // A file by its resolved path (the saved preset may live elsewhere); a
            // bundled mesh as `bundled:NAME`.
            t.insert("mesh".into(), Value::String(mesh.source.to_string()));
            if mesh.scale != 1.0 {
                t.insert("scale".into(), Value::Float(mesh.scale));
            }
        }
        &Shape::Sphere { radius_mm } => {
            t.insert("radius_mm".into(), Value::Float(radius_mm));
        }
        &Shape::Box { half_extents_mm } | &Shape::Ellipsoid { half_extents_mm } => {
            t.insert("half_extents_mm".into(), vec3(half_extents_mm));
        }
        &Shape::Cylinder {
            radius_mm,
            half_length_mm,
        } => {
            t.insert("radius_mm".into(), Value::Float(radius_mm));
            t.insert("half_length_mm".into(), Value::Float(half_length_mm));
        }
    }
    t
}

/// Writing a preset as TOML failed, or would not give the same preset back.
#[derive(Debug, thiserror::Error)]
pub enum PresetWriteError {
    /// The preset's own text (the base the edits go into) does not parse.
    #[error("{origin}: the preset's own text does not parse")]
    Unparsable {
        /// Where the preset came from.
        origin: String,
        /// The parser's error.
        #[source]
        source: toml::de::Error,
    },
    /// The TOML serialiser failed.
    #[error("cannot write TOML")]
    Serialise(#[from] toml::ser::Error),
    /// No file name to save to.
    #[error("no file name given to save the preset to")]
    NoFileName,
    /// The text written would not load.
    #[error("the saved preset would not load")]
    WouldNotLoad(#[source] Box<super::PresetError>),
    /// The text written loads to another layout.
    #[error("{path}: the written preset does not reproduce the layout; nothing written")]
    NotReproduced {
        /// The file.
        path: String,
    },
}

/// The preset as TOML text, with its current object and rings.
pub fn to_toml(preset: &Preset) -> Result<String, PresetWriteError> {
    let mut table: Table =
        toml::from_str(&preset.text).map_err(|source| PresetWriteError::Unparsable {
            origin: preset.origin.clone(),
            source,
        })?;
    table.insert("name".into(), Value::String(preset.name.clone()));
    table.insert(
        "description".into(),
        Value::String(preset.description.clone()),
    );
    table.insert(
        "object".into(),
        Value::Table(object_table(&preset.layout.shape)),
    );
    let rings: Vec<Value> = preset
        .layout
        .rings
        .iter()
        .zip(&preset.labels)
        .zip(&preset.start_speeds_mm_s)
        .map(|((ring, label), speed)| {
            let mut t = Table::new();
            t.insert("label".into(), Value::String(label.clone()));
            t.insert("direction".into(), vec3(ring.direction));
            t.insert("finger_axis".into(), vec3(ring.finger_axis));
            t.insert("tilt_deg".into(), Value::Float(ring.tilt_deg));
            t.insert("normal_force_n".into(), Value::Float(ring.normal_force_n));
            t.insert("friction".into(), Value::Float(ring.friction));
            t.insert("belt_width_mm".into(), Value::Float(ring.belt_width_mm));
            t.insert("max_speed_mm_s".into(), Value::Float(ring.max_speed_mm_s));
            if let Some(speed) = speed {
                t.insert("speed_mm_s".into(), Value::Float(*speed));
            }
            Value::Table(t)
        })
        .collect();
    table.insert("rings".into(), Value::Array(rings));
    let body = toml::to_string(&table)?;
    Ok(format!(
        "# Saved by ringsweep from {} (comments of the original are not kept).\n{body}",
        preset.origin
    ))
}

/// The preset's TOML for `path`, checked to load back to the same object, rings and
/// starting speeds (the
/// output layer writes it: `output::save_preset`).
pub fn checked_toml(preset: &Preset, path: &Path) -> Result<String, PresetWriteError> {
    if path.as_os_str().is_empty() {
        return Err(PresetWriteError::NoFileName);
    }
    let text = to_toml(preset)?;
    let reloaded = Preset::from_toml_str(&text, &path.display().to_string(), &preset.name)
        .map_err(|e| PresetWriteError::WouldNotLoad(Box::new(e)))?;
    if reloaded.layout != preset.layout
        || reloaded.labels != preset.labels
        || reloaded.start_speeds_mm_s != preset.start_speeds_mm_s
    {
        return Err(PresetWriteError::NotReproduced {
            path: path.display().to_string(),
        });
    }
    Ok(text)
}
