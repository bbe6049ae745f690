//! Sweep output files, written so that a failed or cancelled run never leaves anything
//! that looks complete: everything is streamed into a staging folder inside the output
//! folder and moved into place only when the sweep has finished (manifest.json last).

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::preset::Preset;
use crate::sweep::schedule::SetupResult;

/// Writing output failed. Its text names the action and the path; the OS error is its
/// source (printed once by an error-chain printer, or by `crate::error_chain`).
#[derive(Debug, thiserror::Error)]
#[error("{action} {path}")]
pub struct OutputError {
    /// What was being done.
    pub action: &'static str,
    /// The file or folder.
    pub path: String,
    /// Why: the OS error, or what else went wrong.
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

fn io_error<'a>(
    action: &'static str,
    path: &'a Path,
) -> impl FnOnce(std::io::Error) -> OutputError + 'a {
    move |source| OutputError {
        action,
        path: path.display().to_string(),
        source: Box::new(source),
    }
}

/// An .npy file was closed with fewer or more rows than its header declares.
#[derive(Debug, thiserror::Error)]
#[error("{written} rows written of the {declared} its header declares")]
pub struct IncompleteNpy {
    /// Rows written.
    pub written: u64,
    /// Rows the header declares.
    pub declared: u64,
}

/// An .npy file of `rows` × `columns` f32, streamed row by row; its header, written
/// first, declares the final shape, and [`NpyWriter::finish`] refuses a file that did not
/// get every row.
pub struct NpyWriter {
    file: BufWriter<File>,
    path: PathBuf,
    columns: usize,
    rows_declared: u64,
    rows: u64,
}

/// Length of the fixed header block (magic, version, length, dict, padding).
const NPY_HEADER_LEN: usize = 128;

fn npy_header(rows: u64, columns: usize) -> Vec<u8> {
    let dict =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({rows}, {columns}), }}");
    let mut header = Vec::with_capacity(NPY_HEADER_LEN);
    header.extend_from_slice(b"\x93NUMPY\x01\x00");
    let body_len = NPY_HEADER_LEN - 10;
    header.extend_from_slice(&(body_len as u16).to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    header.resize(NPY_HEADER_LEN - 1, b' ');
    header.push(b'\n');
    header
}

impl NpyWriter {
    /// Creates `path` for `rows` rows of `columns` f32 values.
    pub fn create(path: &Path, rows: u64, columns: usize) -> Result<Self, OutputError> {
        let mut file = BufWriter::new(File::create(path).map_err(io_error("cannot create", path))?);
        file.write_all(&npy_header(rows, columns))
            .map_err(io_error("cannot write", path))?;
        Ok(Self {
            file,
            path: path.to_owned(),
            columns,
            rows_declared: rows,
            rows: 0,
        })
    }

    /// Appends one row.
    pub fn push_row(&mut self, row: &[f32]) -> Result<(), OutputError> {
        debug_assert_eq!(row.len(), self.columns);
        let bytes: &[u8] = bytemuck::cast_slice(row);
        // .npy '<f4' is little-endian; so is every platform wgpu runs on.
        self.file
            .write_all(bytes)
            .map_err(io_error("cannot write", &self.path))?;
        self.rows += 1;
        Ok(())
    }

    /// Closes the file, which must hold every row its header declares.
    pub fn finish(self) -> Result<(), OutputError> {
        let path = self.path;
        if self.rows != self.rows_declared {
            return Err(OutputError {
                action: "incomplete",
                path: path.display().to_string(),
                source: Box::new(IncompleteNpy {
                    written: self.rows,
                    declared: self.rows_declared,
                }),
            });
        }
        let file = self
            .file
            .into_inner()
            .map_err(|e| io_error("cannot write", &path)(e.into_error()))?;
        file.sync_all().map_err(io_error("cannot write", &path))
    }
}

/// Writes `bytes` to `path` through a temporary name beside it, so a failure never leaves
/// a half-written file under the final name; on failure the temporary file is removed
/// and the error names `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temporary = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let written = fs::write(&temporary, bytes)
        .map_err(io_error("cannot write", path))
        .and_then(|()| fs::rename(&temporary, path).map_err(io_error("cannot write", path)));
    if written.is_err() {
        let _ = fs::remove_file(&temporary);
    }
    written
}

/// Removes staging folders left by sweeps that were killed outright (SIGKILL, power loss)
/// and whose process no longer runs (Linux: no /proc/<pid>); elsewhere leaves them.
fn remove_abandoned_staging(out_dir: &Path) {
    let Ok(entries) = fs::read_dir(out_dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix(".ringsweep-partial-") else {
            continue;
        };
        let proc = Path::new("/proc");
        if proc.is_dir() && !proc.join(pid).exists() {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// Staging folders of this process that are still being written: a second interrupt
/// removes them before the process exits (see [`remove_open_staging`]).
static OPEN_STAGING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn register_staging(path: &Path, open: bool) {
    if let Ok(mut list) = OPEN_STAGING.lock() {
        list.retain(|p| p != path);
        if open {
            list.push(path.to_owned());
        }
    }
}

/// Removes every staging folder this process is still writing: for an exit that cannot
/// wait for the writer to clean up (a second Ctrl-C).
pub fn remove_open_staging() {
    if let Ok(list) = OPEN_STAGING.lock() {
        for path in list.iter() {
            let _ = fs::remove_dir_all(path);
        }
    }
}

/// Streams a sweep's summary and coverage into a staging folder.
pub struct SweepWriter {
    out_dir: PathBuf,
    staging: PathBuf,
    json: BufWriter<File>,
    csv: BufWriter<File>,
    coverage: NpyWriter,
    /// Per setup × pixel: the largest |ω| an unambiguous solve reaches.
    coverage_unambiguous: NpyWriter,
    /// Per setup × pixel: the least energy per radian (mJ/rad, NaN: not reached).
    energy: NpyWriter,
    /// Detour maps at 90° and 180°, when detours are computed.
    detour_maps: Option<[NpyWriter; 2]>,
    /// Twist mode: the translation map.
    translation: Option<NpyWriter>,
    labels: Vec<String>,
    rows: u64,
    /// HEALPix nside of the coverage and translation maps.
    nside: u32,
    /// Draws the setup figures; `None`: none are written.
    figures: Option<FigureWriter>,
}

/// A figure of one setup in a sweep's output.
pub enum SetupFigure<'a> {
    /// ρ at 90° and 180° per axis.
    Detour {
        /// Figure title.
        title: String,
        /// ρ at 90° per map pixel (NaN: unreachable).
        map_90: &'a [f32],
        /// ρ at 180° per map pixel.
        map_180: &'a [f32],
        /// HEALPix nside of the maps.
        nside: u32,
    },
    /// Twist mode: the fastest translation per direction.
    Translation {
        /// Figure title.
        title: String,
        /// |v| per map pixel (mm/s; 0: not reached).
        speeds_mm_s: &'a [f32],
        /// HEALPix nside of the map.
        nside: u32,
    },
}

/// Why a figure could not be drawn or written (the writer's own error, as its source).
pub type FigureError = Box<dyn std::error::Error + Send + Sync>;

/// Draws a [`SetupFigure`] into a PNG file (the app's egui figures, `ui::figures`).
pub type FigureWriter = Box<dyn FnMut(&SetupFigure, &Path) -> Result<(), FigureError> + Send>;

/// A setup's detour numbers for the summary and the maps.
pub struct DetourRow<'a> {
    /// The detour statistics of the setup (its summary columns).
    pub stats: &'a crate::sweep::detour::DetourStats,
    /// ρ at 90° per map pixel.
    pub map_90: &'a [f32],
    /// ρ at 180° per map pixel.
    pub map_180: &'a [f32],
    /// HEALPix nside of the maps.
    pub map_nside: u32,
    /// The per-orientation statistics, when the sweep computes them.
    pub orientation: Option<crate::sweep::orientations::OrientationSummary>,
}

/// Detour (and translation) figures are drawn for the setups with an index below this
/// (the first ones of the sweep, whichever shard computes them).
pub const DETOUR_FIGURES: u64 = 8;

impl SweepWriter {
    /// Prepares `out_dir` (created if missing) and a staging folder inside it, for
    /// `setups` setups.
    pub fn create(
        out_dir: &Path,
        setups: u64,
        labels: &[String],
        pixels: usize,
        detour_map_pixels: Option<usize>,
        twist: bool,
        orientation: bool,
    ) -> Result<Self, OutputError> {
        let staging = create_staging(out_dir)?;
        let create = |name: &str| -> Result<BufWriter<File>, OutputError> {
            let path = staging.join(name);
            Ok(BufWriter::new(
                File::create(&path).map_err(io_error("cannot create", &path))?,
            ))
        };
        let mut json = create("summary.json")?;
        let mut csv = create("summary.csv")?;
        let coverage = NpyWriter::create(&staging.join("coverage.npy"), setups, pixels)?;
        let coverage_unambiguous =
            NpyWriter::create(&staging.join("coverage_unambiguous.npy"), setups, pixels)?;
        let energy = NpyWriter::create(&staging.join("energy.npy"), setups, pixels)?;
        let json_path = staging.join("summary.json");
        json.write_all(b"{\"setups\": [")
            .map_err(io_error("cannot write", &json_path))?;
        let header = SummaryRow::columns(labels, detour_map_pixels.is_some(), twist, orientation);
        let csv_path = staging.join("summary.csv");
        write_csv_record(&mut csv, &header).map_err(io_error("cannot write", &csv_path))?;
        let detour_maps = match detour_map_pixels {
            Some(n) => Some([
                NpyWriter::create(&staging.join("detour_90.npy"), setups, n)?,
                NpyWriter::create(&staging.join("detour_180.npy"), setups, n)?,
            ]),
            None => None,
        };
        let translation = if twist {
            Some(NpyWriter::create(
                &staging.join("translation.npy"),
                setups,
                pixels,
            )?)
        } else {
            None
        };
        Ok(Self {
            out_dir: out_dir.to_owned(),
            staging,
            json,
            csv,
            coverage,
            coverage_unambiguous,
            energy,
            detour_maps,
            translation,
            labels: labels.to_vec(),
            rows: 0,
            nside: ((pixels / 12) as f64).sqrt().round() as u32,
            figures: None,
        })
    }

    /// Draws the first setups' figures (detour and translation maps) with `figures`.
    pub fn with_figures(mut self, figures: FigureWriter) -> Self {
        self.figures = Some(figures);
        self
    }

    fn write_figure(&mut self, figure: &SetupFigure, path: &Path) -> Result<(), OutputError> {
        match &mut self.figures {
            Some(write) => write(figure, path).map_err(|source| OutputError {
                action: "cannot write",
                path: path.display().to_string(),
                source,
            }),
            None => Ok(()),
        }
    }

    /// Appends one setup's results (with its detours when the sweep computes them).
    pub fn push(
        &mut self,
        result: &SetupResult,
        detour: Option<DetourRow>,
    ) -> Result<(), OutputError> {
        let mut row = SummaryRow::new(result, &self.labels, detour.as_ref().map(|d| *d.stats));
        row.orientation = detour.as_ref().and_then(|d| d.orientation);
        let json_path = self.staging.join("summary.json");
        let separator = if self.rows == 0 { "\n  " } else { ",\n  " };
        let object = serde_json::to_value(&row).map_err(|e| OutputError {
            action: "cannot write",
            path: json_path.display().to_string(),
            source: Box::new(e),
        })?;
        write!(self.json, "{separator}{object}").map_err(io_error("cannot write", &json_path))?;
        if let Some(d) = &detour {
            if let Some([m90, m180]) = &mut self.detour_maps {
                m90.push_row(d.map_90)?;
                m180.push_row(d.map_180)?;
            }
            if result.setup.index < DETOUR_FIGURES {
                let title = format!(
                    "Detour factor, setup {} (tilt {}°)",
                    result.setup.index,
                    result
                        .setup
                        .tilt_deg
                        .iter()
                        .map(|t| format!("{t:.0}"))
                        .collect::<Vec<_>>()
                        .join("/")
                );
                let path = self
                    .staging
                    .join(format!("detour_setup_{}.png", result.setup.index));
                let figure = SetupFigure::Detour {
                    title,
                    map_90: d.map_90,
                    map_180: d.map_180,
                    nside: d.map_nside,
                };
                self.write_figure(&figure, &path)?;
            }
        }
        if let (Some(writer), Some(speeds)) =
            (&mut self.translation, &result.translation_speed_mm_s)
        {
            writer.push_row(speeds)?;
            if result.setup.index < DETOUR_FIGURES {
                let title = format!("Translation, setup {}", result.setup.index);
                let path = self
                    .staging
                    .join(format!("translation_setup_{}.png", result.setup.index));
                let figure = SetupFigure::Translation {
                    title,
                    speeds_mm_s: speeds,
                    nside: self.nside,
                };
                self.write_figure(&figure, &path)?;
            }
        }
        let csv_path = self.staging.join("summary.csv");
        write_csv_record(&mut self.csv, &row.cells())
            .map_err(io_error("cannot write", &csv_path))?;
        self.coverage.push_row(&result.map_speed_rad_s)?;
        self.coverage_unambiguous
            .push_row(&result.unambiguous_speed_rad_s)?;
        self.energy.push_row(&result.energy_per_rad_mj)?;
        self.rows += 1;
        Ok(())
    }

    /// Closes the files, writes the manifest, and moves everything into place.
    pub fn finish(mut self, manifest: &serde_json::Value) -> Result<Vec<PathBuf>, OutputError> {
        let json_path = self.staging.join("summary.json");
        self.json
            .write_all(b"\n]}\n")
            .and_then(|_| self.json.flush())
            .map_err(io_error("cannot write", &json_path))?;
        let csv_path = self.staging.join("summary.csv");
        self.csv
            .flush()
            .map_err(io_error("cannot write", &csv_path))?;
        self.coverage.finish()?;
        self.coverage_unambiguous.finish()?;
        self.energy.finish()?;
        if let Some([m90, m180]) = self.detour_maps.take() {
            m90.finish()?;
            m180.finish()?;
        }
        if let Some(translation) = self.translation.take() {
            translation.finish()?;
        }
        publish(&self.staging, &self.out_dir, manifest)
    }

    /// Deletes the staging folder (cancel or failure); the output folder keeps whatever
    /// it held before.
    pub fn abandon(self) {
        let staging = self.staging.clone();
        drop(self);
        discard_staging(&staging);
    }
}

/// A new staging folder inside `out_dir` (created if missing), registered so that a
/// second interrupt removes it.
pub fn create_staging(out_dir: &Path) -> Result<PathBuf, OutputError> {
    fs::create_dir_all(out_dir).map_err(io_error("cannot create folder", out_dir))?;
    remove_abandoned_staging(out_dir);
    let staging = out_dir.join(format!(".ringsweep-partial-{}", std::process::id()));
    if staging.exists() {
        fs::remove_dir_all(&staging).map_err(io_error("cannot clear", &staging))?;
    }
    fs::create_dir(&staging).map_err(io_error("cannot create folder", &staging))?;
    register_staging(&staging, true);
    Ok(staging)
}

/// Removes a staging folder that will not be published.
pub fn discard_staging(staging: &Path) {
    let _ = fs::remove_dir_all(staging);
    register_staging(staging, false);
}

/// Writes `manifest` into the complete `staging` folder and moves its files into
/// `out_dir`: everything but the manifest first, then the manifest that vouches for them.
/// An earlier run's sweep outputs that this one does not write go, so that the folder
/// then holds exactly this run's files (files that are not sweep outputs stay).
pub fn publish(
    staging: &Path,
    out_dir: &Path,
    manifest: &serde_json::Value,
) -> Result<Vec<PathBuf>, OutputError> {
    let manifest_path = staging.join("manifest.json");
    let text = serde_json::to_string_pretty(manifest).unwrap_or_default();
    fs::write(&manifest_path, text + "\n").map_err(io_error("cannot write", &manifest_path))?;
    // An old manifest would vouch for a mix of old and new files while they move.
    let old_manifest = out_dir.join("manifest.json");
    if old_manifest.exists() {
        fs::remove_file(&old_manifest).map_err(io_error("cannot remove", &old_manifest))?;
    }
    let mut names: Vec<String> = fs::read_dir(staging)
        .map_err(io_error("cannot list", staging))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n != "manifest.json")
        .collect();
    names.sort();
    let old_outputs: Vec<PathBuf> = fs::read_dir(out_dir)
        .map_err(io_error("cannot list", out_dir))?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| is_sweep_output(n) && !names.contains(n))
        .map(|n| out_dir.join(n))
        .collect();
    for path in old_outputs {
        fs::remove_file(&path).map_err(io_error("cannot remove", &path))?;
    }
    names.push("manifest.json".to_owned());
    let mut written = Vec::new();
    for name in names {
        let to = out_dir.join(&name);
        fs::rename(staging.join(&name), &to).map_err(io_error("cannot move into place", &to))?;
        written.push(to);
    }
    fs::remove_dir(staging).map_err(io_error("cannot remove", staging))?;
    register_staging(staging, false);
    Ok(written)
}

/// The header block of an .npy file of `rows` × `columns` little-endian f32 (the fixed
/// 128-byte layout every ringsweep .npy file has).
pub fn npy_header_bytes(rows: u64, columns: usize) -> Vec<u8> {
    npy_header(rows, columns)
}

/// Length of the header of every .npy file ringsweep writes.
pub const NPY_HEADER_BYTES: usize = NPY_HEADER_LEN;

/// The (rows, columns) an .npy header of ours declares, `None` if it is not one.
pub fn npy_shape(bytes: &[u8]) -> Option<(u64, usize)> {
    let header = std::str::from_utf8(bytes.get(10..NPY_HEADER_LEN)?).ok()?;
    let shape = header.split("'shape': (").nth(1)?.split(')').next()?;
    let mut parts = shape.split(',').map(str::trim);
    let rows = parts.next()?.parse().ok()?;
    let columns = parts.next()?.parse().ok()?;
    Some((rows, columns))
}

/// One CSV record (RFC 4180: fields with a comma, quote or line break are quoted, quotes
/// doubled), written by the csv crate.
pub fn write_csv_record(out: &mut impl Write, fields: &[String]) -> std::io::Result<()> {
    let mut writer = csv::WriterBuilder::new().from_writer(Vec::new());
    writer.write_record(fields)?;
    let bytes = writer.into_inner().map_err(|e| e.into_error())?;
    out.write_all(&bytes)?;
    Ok(())
}

/// A whole CSV table (header and rows) as bytes, quoted as [`write_csv_record`] does.
pub fn csv_table(rows: &[Vec<String>]) -> Vec<u8> {
    let mut bytes = Vec::new();
    for row in rows {
        // Writing into memory cannot fail.
        let _ = write_csv_record(&mut bytes, row);
    }
    bytes
}

/// The .npy files a sweep may write, one row per setup.
pub const NPY_FILES: [&str; 6] = [
    "coverage.npy",
    "coverage_unambiguous.npy",
    "energy.npy",
    "detour_90.npy",
    "detour_180.npy",
    "translation.npy",
];

/// Whether `name` is a file a sweep writes into its output folder.
pub fn is_sweep_output(name: &str) -> bool {
    const TABLES: [&str; 3] = ["summary.json", "summary.csv", "manifest.json"];
    let numbered = |prefix: &str| {
        name.strip_prefix(prefix)
            .and_then(|rest| rest.strip_suffix(".png"))
            .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
    };
    TABLES.contains(&name)
        || NPY_FILES.contains(&name)
        || numbered("detour_setup_")
        || numbered("translation_setup_")
}

/// One setup's row of summary.json and summary.csv: the one definition of both files'
/// keys, columns and values. JSON: an object per setup (keys sorted); CSV: the fields in
/// this order, the per-ring arrays spread over one column per ring
/// (`tilt_deg_<label>`, `direction_<label>_<x|y|z>`, `finger_axis_<label>_<x|y|z>`,
/// `normal_force_n_<label>`, …), empty cells for missing or non-finite values.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SummaryRow {
    /// Setup index in the whole sweep.
    pub setup: u64,
    /// Tilt per ring (degrees).
    pub tilt_deg: Vec<f64>,
    /// Contact direction per ring (hand frame, unit).
    pub directions: Vec<[f64; 3]>,
    /// Finger axis per ring (hand frame).
    pub finger_axes: Vec<[f64; 3]>,
    /// Normal force per ring (N).
    pub normal_force_n: Vec<f64>,
    /// Friction coefficient per ring.
    pub friction: Vec<f64>,
    /// Belt width per ring (mm).
    pub belt_width_mm: Vec<f64>,
    /// Largest belt speed per ring (mm/s).
    pub max_speed_mm_s: Vec<f64>,
    /// The object: `sphere`, `box`, `cylinder`, `ellipsoid` or `mesh`.
    pub object_shape: String,
    /// Radius (mm) of a sphere or cylinder.
    pub object_radius_mm: Option<f64>,
    /// Half length (mm) of a cylinder.
    pub object_half_length_mm: Option<f64>,
    /// Half extents (mm) of a box or ellipsoid along x, y, z.
    pub object_half_extent_x_mm: Option<f64>,
    /// See `object_half_extent_x_mm`.
    pub object_half_extent_y_mm: Option<f64>,
    /// See `object_half_extent_x_mm`.
    pub object_half_extent_z_mm: Option<f64>,
    /// The mesh file of a mesh object (a path, or `bundled:NAME`).
    pub object_mesh: Option<String>,
    /// The factor the mesh file's coordinates are multiplied by to give mm.
    pub object_mesh_scale: Option<f64>,
    /// Ring labels (JSON only; the CSV names its per-ring columns with them).
    pub labels: Vec<String>,
    /// The metrics (their refinement flattened in).
    #[serde(flatten)]
    pub metrics: crate::sweep::coverage::SetupMetrics,
    /// The detour statistics, when the sweep computes detours.
    #[serde(flatten)]
    pub detour: Option<crate::sweep::detour::DetourStats>,
    /// The per-orientation statistics (`[detour] per_orientation`, contacts that move).
    #[serde(flatten)]
    pub orientation: Option<crate::sweep::orientations::OrientationSummary>,
    /// Twist mode's translation results.
    #[serde(flatten)]
    pub translation: Option<crate::sweep::coverage::TranslationMetrics>,
}

impl SummaryRow {
    /// The row of `result`, with its detour statistics when the sweep computes them.
    pub fn new(
        result: &SetupResult,
        labels: &[String],
        detour: Option<crate::sweep::detour::DetourStats>,
    ) -> Self {
        use crate::model::Shape;
        let layout = &result.setup.layout;
        let per_ring = |f: fn(&crate::model::RingSpec) -> f64| layout.rings.iter().map(f).collect();
        let (radius, half_length, half_extents) = match layout.shape {
            Shape::Sphere { radius_mm } => (Some(radius_mm), None, None),
            Shape::Cylinder {
                radius_mm,
                half_length_mm,
            } => (Some(radius_mm), Some(half_length_mm), None),
            Shape::Box { half_extents_mm } | Shape::Ellipsoid { half_extents_mm } => {
                (None, None, Some(half_extents_mm))
            }
            Shape::Mesh(_) => (None, None, None),
        };
        let mesh = match &layout.shape {
            Shape::Mesh(mesh) => Some(mesh),
            _ => None,
        };
        Self {
            setup: result.setup.index,
            tilt_deg: result.setup.tilt_deg.clone(),
            directions: result
                .setup
                .directions
                .iter()
                .map(|d| d.to_array())
                .collect(),
            finger_axes: layout
                .rings
                .iter()
                .map(|r| r.finger_axis.to_array())
                .collect(),
            normal_force_n: per_ring(|r| r.normal_force_n),
            friction: per_ring(|r| r.friction),
            belt_width_mm: per_ring(|r| r.belt_width_mm),
            max_speed_mm_s: per_ring(|r| r.max_speed_mm_s),
            object_shape: layout.shape.kind_name().to_owned(),
            object_radius_mm: radius,
            object_half_length_mm: half_length,
            object_half_extent_x_mm: half_extents.map(|e| e.x),
            object_half_extent_y_mm: half_extents.map(|e| e.y),
            object_half_extent_z_mm: half_extents.map(|e| e.z),
            object_mesh: mesh.map(|m| m.source.to_string()),
            object_mesh_scale: mesh.map(|m| m.scale),
            labels: labels.to_vec(),
            metrics: result.metrics,
            detour,
            orientation: None,
            translation: result.metrics.translation,
        }
    }

    /// The CSV header of a sweep with these ring labels, with or without detour,
    /// translation and per-orientation columns.
    pub fn columns(
        labels: &[String],
        detours: bool,
        twist: bool,
        orientation: bool,
    ) -> Vec<String> {
        let n = labels.len();
        let template = Self {
            tilt_deg: vec![0.0; n],
            directions: vec![[0.0; 3]; n],
            finger_axes: vec![[0.0; 3]; n],
            normal_force_n: vec![0.0; n],
            friction: vec![0.0; n],
            belt_width_mm: vec![0.0; n],
            max_speed_mm_s: vec![0.0; n],
            labels: labels.to_vec(),
            detour: detours.then(crate::sweep::detour::DetourStats::nothing_reachable),
            orientation: orientation.then_some(crate::sweep::orientations::OrientationSummary {
                orientation_usable_fraction: 0.0,
                orientation_spanning_fraction: 0.0,
                orientation_full_rank_fraction: 0.0,
                orientation_detour_mean: None,
                orientation_unreachable_fraction: 0.0,
                orientation_solves: 0,
            }),
            translation: twist.then_some(crate::sweep::coverage::TranslationMetrics {
                pure_translation_fraction: 0.0,
                pure_translation_speed_max_mm_s: 0.0,
                translation_speed_max_mm_s: 0.0,
                translation_pixels: 0,
            }),
            ..Self::default()
        };
        template
            .fields()
            .into_iter()
            .map(|(name, _)| name)
            .collect()
    }

    /// The CSV cells, in the order of [`SummaryRow::columns`].
    pub fn cells(&self) -> Vec<String> {
        self.fields().into_iter().map(|(_, cell)| cell).collect()
    }

    /// (column, cell) pairs in field order, per-ring arrays spread over their rings.
    fn fields(&self) -> Vec<(String, String)> {
        let mut fields = Vec::new();
        for (key, value) in ordered_fields(self) {
            // Per-ring vectors: one column per ring and coordinate.
            let vector_column = match key.as_str() {
                "directions" => Some("direction"),
                "finger_axes" => Some("finger_axis"),
                _ => None,
            };
            match (key.as_str(), value) {
                ("labels", _) => {}
                (_, serde_json::Value::Array(per_ring)) if vector_column.is_some() => {
                    let name = vector_column.unwrap_or_default();
                    for (label, vector) in self.labels.iter().zip(&per_ring) {
                        for (axis, x) in ["x", "y", "z"]
                            .iter()
                            .zip(vector.as_array().into_iter().flatten())
                        {
                            fields.push((format!("{name}_{label}_{axis}"), csv_cell(x)));
                        }
                    }
                }
                // Per-ring numbers: one column per ring.
                (_, serde_json::Value::Array(per_ring)) => {
                    for (label, x) in self.labels.iter().zip(&per_ring) {
                        fields.push((format!("{key}_{label}"), csv_cell(x)));
                    }
                }
                (_, value) => fields.push((key.clone(), csv_cell(&value))),
            }
        }
        fields
    }
}

/// A JSON value as a CSV cell: numbers as Rust prints them (`1`, not `1.0`), nothing for
/// null (a missing or non-finite value).
fn csv_cell(value: &serde_json::Value) -> String {
    match value {
        serde_json::Value::Null => String::new(),
        serde_json::Value::Number(n) => match (n.as_u64(), n.as_i64(), n.as_f64()) {
            (Some(u), _, _) => u.to_string(),
            (None, Some(i), _) => i.to_string(),
            (None, None, Some(x)) => x.to_string(),
            _ => n.to_string(),
        },
        serde_json::Value::Bool(b) => b.to_string(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The top-level fields of `value`'s JSON object in serialisation order (serde_json's
/// `Value` sorts keys).
fn ordered_fields(value: &impl serde::Serialize) -> Vec<(String, serde_json::Value)> {
    struct Ordered(Vec<(String, serde_json::Value)>);
    impl<'de> serde::Deserialize<'de> for Ordered {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct Visitor;
            impl<'de> serde::de::Visitor<'de> for Visitor {
                type Value = Ordered;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("an object")
                }
                fn visit_map<A: serde::de::MapAccess<'de>>(
                    self,
                    mut map: A,
                ) -> Result<Ordered, A::Error> {
                    let mut fields = Vec::new();
                    while let Some(entry) = map.next_entry()? {
                        fields.push(entry);
                    }
                    Ok(Ordered(fields))
                }
            }
            d.deserialize_map(Visitor)
        }
    }
    serde_json::to_string(value)
        .ok()
        .and_then(|text| serde_json::from_str::<Ordered>(&text).ok())
        .map(|o| o.0)
        .unwrap_or_default()
}

/// The manifest.json of a sweep folder: what was swept, how, and what each .npy file
/// holds. The one manifest format: `ringsweep sweep` writes it, and so does the explorer's
/// results export (with [`ExportInfo`] added).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Manifest {
    /// Preset name.
    pub preset: String,
    /// Where the preset came from (`bundled:<name>` or its path).
    pub preset_origin: String,
    /// FNV-1a hash of the preset's TOML (as swept: the file, or the edited layout).
    pub preset_hash_fnv1a64: String,
    /// ringsweep's version.
    pub ringsweep_version: &'static str,
    /// `gpu` or `cpu`.
    pub backend: String,
    /// The adapter (GPU name and driver, or the CPU twin's threads).
    pub adapter: String,
    /// Equilibrium model.
    pub model: &'static str,
    /// Seed of the speed samples.
    pub seed: u64,
    /// Setups in this folder.
    pub setups: u64,
    /// Setups of the whole sweep (all shards).
    pub setups_total: u64,
    /// Which shard this folder holds (`null`: the whole sweep).
    pub shard: Option<ManifestShard>,
    /// Speed samples per setup before refinement.
    pub speed_samples_per_setup: u32,
    /// Solves planned (setups × samples).
    pub solves: u64,
    /// HEALPix nside of the coverage maps.
    pub nside: u32,
    /// Coverage-map pixels.
    pub pixels: u32,
    /// HEALPix nside of the metric targets.
    pub target_nside: u32,
    /// Metric targets.
    pub targets: usize,
    /// Stall floor as a fraction of the natural angular speed.
    pub stall_rel: f64,
    /// Setups per GPU batch.
    pub batch_setups: u32,
    /// The detour settings, when detours are computed.
    pub detour: Option<ManifestDetour>,
    /// Wall time of the sweep (s).
    pub wall_time_s: f64,
    /// Solves run, refinement included.
    pub solves_run: u64,
    /// solves_run / wall_time_s.
    pub solves_per_s: f64,
    /// Whether the wall time includes the detour value iteration.
    pub solves_per_s_includes_detours: bool,
    /// coverage.npy.
    pub coverage_npy: NpyDescription,
    /// coverage_unambiguous.npy.
    pub coverage_unambiguous_npy: NpyDescription,
    /// energy.npy.
    pub energy_npy: NpyDescription,
    /// The layout swept (as edited, in the explorer): the object and every ring
    /// parameter; the tilts and directions each setup swept are in summary.json.
    pub layout: ManifestLayout,
    /// Written by the explorer: what it kept.
    #[serde(flatten)]
    pub export: Option<ExportInfo>,
}

/// The layout of a sweep as its manifest records it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ManifestLayout {
    /// The object: `shape` and its sizes (mm), as the preset's `[object]` table.
    pub object: serde_json::Map<String, serde_json::Value>,
    /// `point` or `patch`.
    pub contact: &'static str,
    /// Contact samples per ring (1 for point contacts).
    pub contact_samples_per_ring: u32,
    /// The rings, in preset order.
    pub rings: Vec<ManifestRing>,
}

/// One ring of [`ManifestLayout`] (hand frame; the preset's values before any sweep
/// variation).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ManifestRing {
    /// The ring's label.
    pub label: String,
    /// Direction from the object's centre toward the contact.
    pub direction: [f64; 3],
    /// Axis of the finger the ring is worn on.
    pub finger_axis: [f64; 3],
    /// Belt tilt α (degrees).
    pub tilt_deg: f64,
    /// Normal force N (N).
    pub normal_force_n: f64,
    /// Friction coefficient μ.
    pub friction: f64,
    /// Belt width (mm).
    pub belt_width_mm: f64,
    /// Largest belt speed (mm/s).
    pub max_speed_mm_s: f64,
}

impl ManifestLayout {
    /// The record of `layout` with its rings' `labels`.
    pub fn new(layout: &crate::model::Layout, labels: &[String]) -> Self {
        use crate::model::{ContactModel, Shape};
        let mut object = serde_json::Map::new();
        object.insert("shape".into(), layout.shape.kind_name().into());
        match &layout.shape {
            Shape::Mesh(mesh) => {
                object.insert("mesh".into(), mesh.source.to_string().into());
                object.insert("scale".into(), mesh.scale.into());
                object.insert("triangles".into(), mesh.triangles.len().into());
            }
            &Shape::Sphere { radius_mm } => {
                object.insert("radius_mm".into(), radius_mm.into());
            }
            &Shape::Box { half_extents_mm } | &Shape::Ellipsoid { half_extents_mm } => {
                object.insert("half_extents_mm".into(), half_extents_mm.to_array().into());
            }
            &Shape::Cylinder {
                radius_mm,
                half_length_mm,
            } => {
                object.insert("radius_mm".into(), radius_mm.into());
                object.insert("half_length_mm".into(), half_length_mm.into());
            }
        }
        Self {
            object,
            contact: match layout.contact {
                ContactModel::Point => "point",
                ContactModel::Patch { .. } => "patch",
            },
            contact_samples_per_ring: layout.contact.samples_per_ring(),
            rings: layout
                .rings
                .iter()
                .enumerate()
                .map(|(i, ring)| ManifestRing {
                    label: labels.get(i).cloned().unwrap_or_else(|| format!("ring{i}")),
                    direction: ring.direction.to_array(),
                    finger_axis: ring.finger_axis.to_array(),
                    tilt_deg: ring.tilt_deg,
                    normal_force_n: ring.normal_force_n,
                    friction: ring.friction,
                    belt_width_mm: ring.belt_width_mm,
                    max_speed_mm_s: ring.max_speed_mm_s,
                })
                .collect(),
        }
    }
}

/// The shard of a sharded sweep's folder.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ManifestShard {
    /// K of K/N.
    pub index: u64,
    /// N of K/N.
    pub count: u64,
    /// First setup of the shard.
    pub first_setup: u64,
    /// One past its last setup.
    pub end_setup: u64,
}

/// The detour settings of a sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ManifestDetour {
    /// Rotation grid step (degrees).
    pub grid_deg: f64,
    /// HEALPix nside of the action axes.
    pub axis_nside: u32,
    /// Target rotations.
    pub targets: u32,
    /// Value-iteration sweep cap.
    pub max_sweeps: u32,
    /// HEALPix nside of the detour maps.
    pub map_nside: u32,
    /// What detour_90.npy and detour_180.npy hold.
    pub detour_npy: &'static str,
}

/// Shape, type and meaning of one .npy file.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NpyDescription {
    /// (setups, pixels).
    pub shape: [u64; 2],
    /// Always float32.
    pub dtype: &'static str,
    /// What a value means, with its unit.
    pub meaning: &'static str,
}

/// What the explorer's export adds to a manifest.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ExportInfo {
    /// Whether the sweep had finished (not cancelled) when exported.
    pub complete: bool,
    /// `ringsweep gui`.
    pub exported_by: &'static str,
    /// Setups whose maps the explorer did not keep (their rows are NaN).
    pub maps_dropped: usize,
    /// What a dropped map's NaN rows mean.
    pub maps_dropped_meaning: String,
}

/// How a sweep ran, for its manifest.
#[derive(Clone, Debug)]
pub struct SweepRun {
    /// `gpu` or `cpu`.
    pub backend: String,
    /// The adapter's description.
    pub adapter: String,
    /// Setups of the whole sweep.
    pub setups_total: u64,
    /// The shard swept, if any.
    pub shard: Option<crate::sweep::schedule::Shard>,
    /// Wall time (s).
    pub wall_time_s: f64,
    /// Solves run, refinement included.
    pub solves_run: u64,
}

impl Manifest {
    /// The manifest of `plan` of `preset` (whose TOML hashes to `preset_hash`), run as
    /// `run` says.
    pub fn new(
        preset: &Preset,
        preset_hash: String,
        plan: &crate::sweep::schedule::SweepSchedule,
        run: SweepRun,
    ) -> Self {
        let detour = &preset.detour;
        let npy = |meaning| NpyDescription {
            shape: [plan.setup_count(), u64::from(plan.pixel_count())],
            dtype: "float32",
            meaning,
        };
        Self {
            preset: preset.name.clone(),
            preset_origin: preset.origin.clone(),
            preset_hash_fnv1a64: preset_hash,
            ringsweep_version: env!("CARGO_PKG_VERSION"),
            backend: run.backend,
            adapter: run.adapter,
            model: plan.model.name(),
            seed: plan.seed,
            setups: plan.setup_count(),
            setups_total: run.setups_total,
            shard: run.shard.map(|s| ManifestShard {
                index: s.index,
                count: s.count,
                first_setup: plan.setups.start,
                end_setup: plan.setups.end,
            }),
            speed_samples_per_setup: plan.samples_per_setup,
            solves: plan.total_solves(),
            nside: plan.coverage.nside,
            pixels: plan.pixel_count(),
            target_nside: plan.coverage.target_nside,
            targets: plan.cover.target_count(),
            stall_rel: plan.coverage.stall_rel,
            batch_setups: plan.batch_setups,
            detour: detour.enabled.then_some(ManifestDetour {
                grid_deg: detour.grid_deg,
                axis_nside: detour.axis_nside,
                targets: detour.targets,
                max_sweeps: detour.max_sweeps,
                map_nside: detour.map_nside,
                detour_npy: "detour_90.npy and detour_180.npy: float32, setups x map pixels (nested HEALPix at map_nside), the detour factor of a 90 / 180 degree turn about each pixel's axis; NaN where unreachable",
            }),
            wall_time_s: run.wall_time_s,
            solves_run: run.solves_run,
            solves_per_s: run.solves_run as f64 / run.wall_time_s.max(1e-9),
            solves_per_s_includes_detours: detour.enabled,
            coverage_npy: npy("largest angular speed (rad/s) reached per setup (rows, summary order) and nested HEALPix pixel (columns); 0 where no axis reached"),
            coverage_unambiguous_npy: npy("as coverage.npy, over the solves whose equilibrium is unique (equally good axes at most 1 degree apart); 0 where only ambiguous solves, or none, reach the axis"),
            energy_npy: npy("least frictional energy per radian turned, P/|omega| (mJ/rad), over the speed samples whose axis lies in the pixel, per setup (rows) and nested HEALPix pixel (columns); NaN where no axis reached"),
            layout: ManifestLayout::new(&preset.layout, &preset.labels),
            export: None,
        }
    }

    /// As JSON (keys sorted, as every manifest ringsweep writes).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }
}

/// Writes `preset` to `path` as TOML, atomically, after checking that the text loads back
/// to the same object and rings (`preset::writer::checked_toml`).
pub fn save_preset(preset: &Preset, path: &Path) -> Result<(), SavePresetError> {
    let text = crate::preset::writer::checked_toml(preset, path)?;
    Ok(write_atomically(path, text.as_bytes())?)
}

/// Saving a preset failed: its TOML, or the file.
#[derive(Debug, thiserror::Error)]
pub enum SavePresetError {
    /// The TOML could not be made, or would not load back the same.
    #[error(transparent)]
    Toml(#[from] crate::preset::writer::PresetWriteError),
    /// Writing the file failed.
    #[error(transparent)]
    Write(#[from] OutputError),
}
