//! Reading a sweep result folder back (what `ringsweep sweep --out` and the explorer's
//! Export CSV/JSON write: manifest.json, summary.json, coverage.npy and, when present,
//! coverage_unambiguous.npy and energy.npy), so that the explorer can browse it without
//! running the sweep again. Every setup gets its layout from its summary row, its metrics
//! from the same row and its maps from the .npy rows; the per-pixel belt speeds are not
//! stored, so a folder's maps cannot command axes or plan detours (run the sweep for that).

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde_json::Value;

use crate::model::{ContactModel, Layout, RingSpec, Shape};
use crate::preset::Preset;
use crate::sweep::coverage::{Refinement, SetupMetrics, TranslationMetrics};
use crate::sweep::schedule::SetupResult;
use crate::sweep::setup::Setup;

/// A result folder read back.
#[derive(Clone, Debug)]
pub struct ResultFolder {
    /// The preset the sweep ran (from the manifest's origin), with the manifest's layout.
    pub preset: Preset,
    /// Every setup of the summary, in its order.
    pub results: Vec<SetupResult>,
    /// The sweep's wall time (s), from the manifest.
    pub wall_time_s: f64,
}

/// A result folder could not be read; the message names the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum ResultFolderError {
    /// A file is missing or unreadable.
    #[error("{path}: cannot read")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file's content is not what the sweep writes.
    #[error("{path}: {message}")]
    Content {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The manifest's preset cannot be loaded.
    #[error("{path}: the sweep's preset {origin} cannot be loaded")]
    Preset {
        /// The manifest.
        path: PathBuf,
        /// The preset origin it records.
        origin: String,
        /// Why.
        #[source]
        source: Box<crate::preset::PresetError>,
    },
}

fn content(path: &Path, message: impl Into<String>) -> ResultFolderError {
    ResultFolderError::Content {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn read_json(path: &Path) -> Result<Value, ResultFolderError> {
    let text = std::fs::read_to_string(path).map_err(|source| ResultFolderError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| content(path, format!("not JSON: {e}")))
}

/// A little-endian float32 array of two dimensions, in C order, from a .npy file.
pub fn read_npy_f32(path: &Path) -> Result<(Vec<f32>, [usize; 2]), ResultFolderError> {
    let bytes = std::fs::read(path).map_err(|source| ResultFolderError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(content(path, "not a .npy file"));
    }
    let (header_len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        version => return Err(content(path, format!(".npy version {version} is not read"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .map(String::from_utf8_lossy)
        .ok_or_else(|| content(path, "the .npy header is cut short"))?;
    if !header.contains("'<f4'") || !header.contains("'fortran_order': False") {
        return Err(content(
            path,
            format!("expected little-endian float32 in C order, header {header}"),
        ));
    }
    let shape_text = header
        .split("'shape':")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .map(|s| s.trim_start().trim_start_matches('('))
        .ok_or_else(|| content(path, "no shape in the .npy header"))?;
    let dims: Vec<usize> = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| content(path, format!("bad shape ({shape_text})")))?;
    let [rows, columns] = dims[..] else {
        return Err(content(
            path,
            format!("expected 2 dimensions, found {dims:?}"),
        ));
    };
    let data = &bytes[start + header_len..];
    if data.len() != rows * columns * 4 {
        return Err(content(
            path,
            format!(
                "{} bytes of data for a {rows} x {columns} float32 array",
                data.len()
            ),
        ));
    }
    let values = data
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Ok((values, [rows, columns]))
}

/// The rows of a map file, one per setup; `None` when the file is absent.
fn map_rows(
    path: &Path,
    setups: usize,
    pixels: usize,
) -> Result<Option<Vec<Vec<f32>>>, ResultFolderError> {
    if !path.exists() {
        return Ok(None);
    }
    let (values, [rows, columns]) = read_npy_f32(path)?;
    if rows != setups || columns != pixels {
        return Err(content(
            path,
            format!("{rows} x {columns} maps, the summary has {setups} setups of {pixels} pixels"),
        ));
    }
    Ok(Some(
        values
            .chunks_exact(pixels.max(1))
            .map(|row| {
                // A row of NaN is a setup whose map was not kept.
                if row.iter().all(|v| v.is_nan()) {
                    Vec::new()
                } else {
                    row.to_vec()
                }
            })
            .collect(),
    ))
}

/// One field of a summary row.
struct Row<'a> {
    path: &'a Path,
    index: usize,
    value: &'a Value,
}

impl Row<'_> {
    fn field(&self, key: &str) -> Result<&Value, ResultFolderError> {
        self.value
            .get(key)
            .ok_or_else(|| content(self.path, format!("setups[{}] has no `{key}`", self.index)))
    }

    fn number(&self, key: &str) -> Result<f64, ResultFolderError> {
        self.field(key)?.as_f64().ok_or_else(|| {
            content(
                self.path,
                format!("setups[{}].{key} is not a number", self.index),
            )
        })
    }

    fn optional(&self, key: &str) -> Option<f64> {
        self.value.get(key).and_then(Value::as_f64)
    }

    fn numbers(&self, key: &str) -> Result<Vec<f64>, ResultFolderError> {
        self.field(key)?
            .as_array()
            .and_then(|a| a.iter().map(Value::as_f64).collect())
            .ok_or_else(|| {
                content(
                    self.path,
                    format!("setups[{}].{key} is not a list of numbers", self.index),
                )
            })
    }

    fn vectors(&self, key: &str) -> Result<Vec<DVec3>, ResultFolderError> {
        let bad = || {
            content(
                self.path,
                format!("setups[{}].{key} is not a list of [x, y, z]", self.index),
            )
        };
        self.field(key)?
            .as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|v| {
                let a: Vec<f64> = v
                    .as_array()
                    .and_then(|a| a.iter().map(Value::as_f64).collect())
                    .ok_or_else(bad)?;
                match a[..] {
                    [x, y, z] => Ok(DVec3::new(x, y, z)),
                    _ => Err(bad()),
                }
            })
            .collect()
    }

    fn shape(&self) -> Result<Shape, ResultFolderError> {
        let kind = self.field("object_shape")?.as_str().unwrap_or_default();
        let extents = || -> Result<DVec3, ResultFolderError> {
            Ok(DVec3::new(
                self.number("object_half_extent_x_mm")?,
                self.number("object_half_extent_y_mm")?,
                self.number("object_half_extent_z_mm")?,
            ))
        };
        Ok(match kind {
            "sphere" => Shape::Sphere {
                radius_mm: self.number("object_radius_mm")?,
            },
            "cylinder" => Shape::Cylinder {
                radius_mm: self.number("object_radius_mm")?,
                half_length_mm: self.number("object_half_length_mm")?,
            },
            "box" => Shape::Box {
                half_extents_mm: extents()?,
            },
            "ellipsoid" => Shape::Ellipsoid {
                half_extents_mm: extents()?,
            },
            "mesh" => {
                let reference = self.field("object_mesh")?.as_str().unwrap_or_default();
                let scale = self.optional("object_mesh_scale").unwrap_or(1.0);
                let mesh = crate::model::Mesh::load(reference, Some(Path::new(".")), scale)
                    .map_err(|e| content(self.path, format!("setups[{}]: {e}", self.index)))?;
                Shape::Mesh(std::sync::Arc::new(mesh))
            }
            other => {
                return Err(content(
                    self.path,
                    format!(
                        "setups[{}].object_shape `{other}` is not a shape",
                        self.index
                    ),
                ));
            }
        })
    }

    fn metrics(&self) -> Result<SetupMetrics, ResultFolderError> {
        let count = |key: &str| self.optional(key).unwrap_or(0.0) as u32;
        let translation =
            self.optional("pure_translation_fraction")
                .map(|fraction| TranslationMetrics {
                    pure_translation_fraction: fraction,
                    pure_translation_speed_max_mm_s: self
                        .optional("pure_translation_speed_max_mm_s")
                        .unwrap_or(0.0),
                    translation_speed_max_mm_s: self
                        .optional("translation_speed_max_mm_s")
                        .unwrap_or(0.0),
                    translation_pixels: count("translation_pixels"),
                });
        Ok(SetupMetrics {
            coverage_2deg: self.number("coverage_2deg")?,
            coverage_5deg: self.number("coverage_5deg")?,
            coverage_10deg: self.number("coverage_10deg")?,
            max_gap_deg: self.optional("max_gap_deg"),
            orthogonality: self.number("orthogonality")?,
            axis_speed_max_rad_s: self.number("axis_speed_max_rad_s")?,
            axis_speed_mean_rad_s: self.number("axis_speed_mean_rad_s")?,
            stall_fraction: self.number("stall_fraction")?,
            unconverged_fraction: self.number("unconverged_fraction")?,
            max_iterations: count("max_iterations"),
            reached_pixels: count("reached_pixels"),
            ambiguous_fraction: self.optional("ambiguous_fraction").unwrap_or(0.0),
            ambiguous_only_pixels: count("ambiguous_only_pixels"),
            refinement: Refinement {
                speed_samples_used: count("speed_samples_used"),
                levels: count("refine_levels"),
                converged: self
                    .value
                    .get("converged")
                    .and_then(Value::as_bool)
                    .unwrap_or(false),
                coverage_change: self.optional("coverage_change").unwrap_or(0.0),
                max_gap_change_deg: self.optional("max_gap_change_deg").unwrap_or(0.0),
            },
            energy_per_rad_mean_mj: self.optional("energy_per_rad_mean_mj"),
            energy_per_rad_median_mj: self.optional("energy_per_rad_median_mj"),
            translation,
        })
    }
}

/// The contact model a manifest records.
fn manifest_contact(path: &Path, manifest: &Value) -> Result<ContactModel, ResultFolderError> {
    let layout = manifest
        .get("layout")
        .ok_or_else(|| content(path, "no `layout` (written before ringsweep recorded it?)"))?;
    match layout.get("contact").and_then(Value::as_str) {
        Some("point") => Ok(ContactModel::Point),
        Some("patch") => Ok(ContactModel::Patch {
            samples: layout
                .get("contact_samples_per_ring")
                .and_then(Value::as_u64)
                .unwrap_or(1) as u32,
        }),
        other => Err(content(
            path,
            format!("layout.contact {other:?} is not point or patch"),
        )),
    }
}

/// Reads the result folder `dir`.
pub fn read_result_folder(dir: &Path) -> Result<ResultFolder, ResultFolderError> {
    let manifest_path = dir.join("manifest.json");
    let manifest = read_json(&manifest_path)?;
    let origin = manifest
        .get("preset_origin")
        .and_then(Value::as_str)
        .ok_or_else(|| content(&manifest_path, "no `preset_origin`"))?
        .to_owned();
    let mut preset = match origin.strip_prefix("bundled:") {
        Some(name) => Preset::bundled(name),
        None => Preset::load(Path::new(&origin)),
    }
    .map_err(|source| ResultFolderError::Preset {
        path: manifest_path.clone(),
        origin: origin.clone(),
        source: Box::new(source),
    })?;
    let contact = manifest_contact(&manifest_path, &manifest)?;
    if let Some(name) = manifest.get("preset").and_then(Value::as_str) {
        preset.name = name.to_owned();
    }
    let summary_path = dir.join("summary.json");
    let summary = read_json(&summary_path)?;
    let rows = summary
        .get("setups")
        .and_then(Value::as_array)
        .ok_or_else(|| content(&summary_path, "no `setups` list"))?;
    if rows.is_empty() {
        return Err(content(&summary_path, "no setups"));
    }
    let pixels = manifest
        .get("pixels")
        .and_then(Value::as_u64)
        .ok_or_else(|| content(&manifest_path, "no `pixels`"))? as usize;
    let coverage_path = dir.join("coverage.npy");
    let coverage = map_rows(&coverage_path, rows.len(), pixels)?
        .ok_or_else(|| content(&coverage_path, "missing: the folder has no coverage maps"))?;
    let unambiguous = map_rows(&dir.join("coverage_unambiguous.npy"), rows.len(), pixels)?;
    let energy = map_rows(&dir.join("energy.npy"), rows.len(), pixels)?;
    let mut results = Vec::with_capacity(rows.len());
    for (index, value) in rows.iter().enumerate() {
        let row = Row {
            path: &summary_path,
            index,
            value,
        };
        let tilt_deg = row.numbers("tilt_deg")?;
        let directions = row.vectors("directions")?;
        let finger_axes = row.vectors("finger_axes")?;
        let forces = row.numbers("normal_force_n")?;
        let friction = row.numbers("friction")?;
        let widths = row.numbers("belt_width_mm")?;
        let max_speeds = row.numbers("max_speed_mm_s")?;
        let count = preset.layout.rings.len();
        for (key, n) in [
            ("tilt_deg", tilt_deg.len()),
            ("directions", directions.len()),
            ("finger_axes", finger_axes.len()),
            ("normal_force_n", forces.len()),
            ("friction", friction.len()),
            ("belt_width_mm", widths.len()),
            ("max_speed_mm_s", max_speeds.len()),
        ] {
            if n != count {
                return Err(content(
                    &summary_path,
                    format!("setups[{index}].{key} has {n} rings, the preset {count}"),
                ));
            }
        }
        let rings: Vec<RingSpec> = (0..count)
            .map(|k| RingSpec {
                direction: directions[k],
                finger_axis: finger_axes[k],
                tilt_deg: tilt_deg[k],
                normal_force_n: forces[k],
                friction: friction[k],
                belt_width_mm: widths[k],
                max_speed_mm_s: max_speeds[k],
            })
            .collect();
        let layout = Layout::new(row.shape()?, rings, contact).map_err(|e| {
            content(
                &summary_path,
                format!("setups[{index}]: ring {} cannot be placed ({e})", e.ring),
            )
        })?;
        let metrics = row.metrics()?;
        results.push(SetupResult {
            setup: Setup {
                index: row.number("setup")? as u64,
                tilt_deg,
                directions,
                layout,
            },
            metrics,
            map_speed_rad_s: coverage[index].clone(),
            map_winner: Vec::new(),
            translation_speed_mm_s: None,
            unambiguous_speed_rad_s: unambiguous
                .as_ref()
                .map(|u| u[index].clone())
                .unwrap_or_else(|| coverage[index].clone()),
            energy_per_rad_mj: energy
                .as_ref()
                .map(|e| e[index].clone())
                .unwrap_or_default(),
            energy_winner: Vec::new(),
        });
    }
    Ok(ResultFolder {
        preset,
        results,
        wall_time_s: manifest
            .get("wall_time_s")
            .and_then(Value::as_f64)
            .unwrap_or(0.0),
    })
}
