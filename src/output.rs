//! Sweep output files, written so that a failed or cancelled run never leaves anything
//! that looks complete: everything is streamed into a staging folder inside the output
//! folder and moved into place only when the sweep has finished (manifest.json last).

use std::fs::{self, File};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::preset::Preset;
use crate::sweep::plan::SetupResult;

/// Writing output failed. Its text names the action and the path; the OS error is its
/// source (printed once by an error-chain printer, or by `crate::error_chain`).
#[derive(Debug, thiserror::Error)]
#[error("{action} {path}")]
pub struct OutputError {
    /// What was being done.
    pub action: &'static str,
    /// The file or folder.
    pub path: String,
    /// The OS error.
    pub source: std::io::Error,
}

fn io_error<'a>(
    action: &'static str,
    path: &'a Path,
) -> impl FnOnce(std::io::Error) -> OutputError + 'a {
    move |source| OutputError {
        action,
        path: path.display().to_string(),
        source,
    }
}

/// An .npy file of f32 rows, streamed; the header's row count is patched at the end.
pub struct NpyWriter {
    file: BufWriter<File>,
    path: PathBuf,
    columns: usize,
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
    /// Creates `path` for rows of `columns` f32 values.
    pub fn create(path: &Path, columns: usize) -> Result<Self, OutputError> {
        let mut file = BufWriter::new(File::create(path).map_err(io_error("cannot create", path))?);
        file.write_all(&npy_header(0, columns))
            .map_err(io_error("cannot write", path))?;
        Ok(Self {
            file,
            path: path.to_owned(),
            columns,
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

    /// Writes the final row count and closes the file.
    pub fn finish(mut self) -> Result<(), OutputError> {
        let path = self.path.clone();
        self.file.flush().map_err(io_error("cannot write", &path))?;
        let mut file = self
            .file
            .into_inner()
            .map_err(|e| io_error("cannot write", &path)(e.into_error()))?;
        file.seek(SeekFrom::Start(0))
            .map_err(io_error("cannot write", &path))?;
        file.write_all(&npy_header(self.rows, self.columns))
            .map_err(io_error("cannot write", &path))?;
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

/// Draws a [`SetupFigure`] into a PNG file (the app's egui figures, `ui::figures`).
pub type FigureWriter = Box<dyn FnMut(&SetupFigure, &Path) -> Result<(), String> + Send>;

/// A setup's detour numbers for the summary and the maps.
pub struct DetourRow<'a> {
    /// Statistics.
    pub stats: &'a crate::sweep::detour::DetourStats,
    /// ρ at 90° per map pixel.
    pub map_90: &'a [f32],
    /// ρ at 180° per map pixel.
    pub map_180: &'a [f32],
    /// HEALPix nside of the maps.
    pub map_nside: u32,
}

/// Detour (and translation) figures are drawn for the setups with an index below this
/// (the first ones of the sweep, whichever shard computes them).
pub const DETOUR_FIGURES: u64 = 8;

fn fmt_f64(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

impl SweepWriter {
    /// Prepares `out_dir` (created if missing) and a staging folder inside it.
    pub fn create(
        out_dir: &Path,
        labels: &[String],
        pixels: usize,
        detour_map_pixels: Option<usize>,
        twist: bool,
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
        let coverage = NpyWriter::create(&staging.join("coverage.npy"), pixels)?;
        let coverage_unambiguous =
            NpyWriter::create(&staging.join("coverage_unambiguous.npy"), pixels)?;
        let energy = NpyWriter::create(&staging.join("energy.npy"), pixels)?;
        let json_path = staging.join("summary.json");
        json.write_all(b"{\"setups\": [")
            .map_err(io_error("cannot write", &json_path))?;
        let mut header = vec!["setup".to_owned()];
        header.extend(labels.iter().map(|l| format!("tilt_deg_{l}")));
        for l in labels {
            for axis in ["x", "y", "z"] {
                header.push(format!("direction_{l}_{axis}"));
            }
        }
        header.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
        if detour_map_pixels.is_some() {
            header.extend(DETOUR_COLUMNS.iter().map(|s| s.to_string()));
        }
        if twist {
            header.extend(TRANSLATION_COLUMNS.iter().map(|s| s.to_string()));
        }
        let csv_path = staging.join("summary.csv");
        write_csv_record(&mut csv, &header).map_err(io_error("cannot write", &csv_path))?;
        let detour_maps = match detour_map_pixels {
            Some(n) => Some([
                NpyWriter::create(&staging.join("detour_90.npy"), n)?,
                NpyWriter::create(&staging.join("detour_180.npy"), n)?,
            ]),
            None => None,
        };
        let translation = if twist {
            Some(NpyWriter::create(&staging.join("translation.npy"), pixels)?)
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
            Some(write) => write(figure, path).map_err(|message| OutputError {
                action: "cannot write",
                path: path.display().to_string(),
                source: std::io::Error::other(message),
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
        let m = &result.metrics;
        let mut object = serde_json::json!({
            "setup": result.setup.index,
            "tilt_deg": result.setup.tilt_deg,
            "directions": result.setup.directions.iter().map(|d| d.to_array()).collect::<Vec<_>>(),
            "labels": self.labels,
            "coverage_2deg": m.coverage_2deg,
            "coverage_5deg": m.coverage_5deg,
            "coverage_10deg": m.coverage_10deg,
            "max_gap_deg": m.max_gap_deg,
            "orthogonality": m.orthogonality,
            "axis_speed_max_rad_s": m.axis_speed_max_rad_s,
            "axis_speed_mean_rad_s": m.axis_speed_mean_rad_s,
            "stall_fraction": m.stall_fraction,
            "unconverged_fraction": m.unconverged_fraction,
            "max_iterations": m.max_iterations,
            "reached_pixels": m.reached_pixels,
            "ambiguous_fraction": m.ambiguous_fraction,
            "ambiguous_only_pixels": m.ambiguous_only_pixels,
            "speed_samples_used": m.refinement.speed_samples_used,
            "refine_levels": m.refinement.levels,
            "converged": m.refinement.converged,
            "coverage_change": m.refinement.coverage_change,
            "max_gap_change_deg": m.refinement.max_gap_change_deg,
            "energy_per_rad_mean_mj": m.energy_per_rad_mean_mj,
            "energy_per_rad_median_mj": m.energy_per_rad_median_mj,
        });
        if let (Some(d), Some(map)) = (&detour, object.as_object_mut())
            && let Ok(serde_json::Value::Object(stats)) = serde_json::to_value(d.stats)
        {
            map.extend(stats);
        }
        if let (Some(t), Some(map)) = (&m.translation, object.as_object_mut())
            && let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(t)
        {
            map.extend(fields);
        }
        let json_path = self.staging.join("summary.json");
        let separator = if self.rows == 0 { "\n  " } else { ",\n  " };
        write!(self.json, "{separator}{object}").map_err(io_error("cannot write", &json_path))?;
        let mut row = vec![result.setup.index.to_string()];
        row.extend(result.setup.tilt_deg.iter().map(|t| fmt_f64(*t)));
        for d in &result.setup.directions {
            row.extend(d.to_array().iter().map(|x| fmt_f64(*x)));
        }
        row.extend([
            fmt_f64(m.coverage_2deg),
            fmt_f64(m.coverage_5deg),
            fmt_f64(m.coverage_10deg),
            m.max_gap_deg.map(fmt_f64).unwrap_or_default(),
            fmt_f64(m.orthogonality),
            fmt_f64(m.axis_speed_max_rad_s),
            fmt_f64(m.axis_speed_mean_rad_s),
            fmt_f64(m.stall_fraction),
            fmt_f64(m.unconverged_fraction),
            m.max_iterations.to_string(),
            m.reached_pixels.to_string(),
            fmt_f64(m.ambiguous_fraction),
            m.ambiguous_only_pixels.to_string(),
            m.refinement.speed_samples_used.to_string(),
            m.refinement.levels.to_string(),
            m.refinement.converged.to_string(),
            fmt_f64(m.refinement.coverage_change),
            fmt_f64(m.refinement.max_gap_change_deg),
            m.energy_per_rad_mean_mj.map(fmt_f64).unwrap_or_default(),
            m.energy_per_rad_median_mj.map(fmt_f64).unwrap_or_default(),
        ]);
        if let Some(d) = &detour {
            let opt = |x: Option<f64>| x.map(fmt_f64).unwrap_or_default();
            let s = d.stats;
            row.extend([
                opt(s.detour_mean),
                opt(s.detour_median),
                opt(s.detour_p95),
                opt(s.detour_max),
                fmt_f64(s.direct_fraction),
                fmt_f64(s.unreachable_fraction),
                s.detour_sweeps.to_string(),
                fmt_f64(s.detour_final_change),
                fmt_f64(s.ambiguous_axis_fraction),
            ]);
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
        if let Some(t) = &m.translation {
            row.extend([
                fmt_f64(t.pure_translation_fraction),
                fmt_f64(t.pure_translation_speed_max_mm_s),
                fmt_f64(t.translation_speed_max_mm_s),
                t.translation_pixels.to_string(),
            ]);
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
        write_csv_record(&mut self.csv, &row).map_err(io_error("cannot write", &csv_path))?;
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
    writer.write_record(fields).map_err(std::io::Error::other)?;
    let bytes = writer
        .into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    out.write_all(&bytes)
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

/// Twist-mode columns of summary.csv, after the detour columns.
pub const TRANSLATION_COLUMNS: [&str; 4] = [
    "pure_translation_fraction",
    "pure_translation_speed_max_mm_s",
    "translation_speed_max_mm_s",
    "translation_pixels",
];

/// Detour columns of summary.csv, after the metric columns, when detours are computed.
pub const DETOUR_COLUMNS: [&str; 9] = [
    "detour_mean",
    "detour_median",
    "detour_p95",
    "detour_max",
    "direct_fraction",
    "unreachable_fraction",
    "detour_sweeps",
    "detour_final_change",
    "ambiguous_axis_fraction",
];

/// Metric columns of summary.csv (after setup, tilts and directions).
pub const METRIC_COLUMNS: [&str; 20] = [
    "coverage_2deg",
    "coverage_5deg",
    "coverage_10deg",
    "max_gap_deg",
    "orthogonality",
    "axis_speed_max_rad_s",
    "axis_speed_mean_rad_s",
    "stall_fraction",
    "unconverged_fraction",
    "max_iterations",
    "reached_pixels",
    "ambiguous_fraction",
    "ambiguous_only_pixels",
    "speed_samples_used",
    "refine_levels",
    "converged",
    "coverage_change",
    "max_gap_change_deg",
    "energy_per_rad_mean_mj",
    "energy_per_rad_median_mj",
];

/// Writes `preset` to `path` as TOML, atomically, after checking that the text loads back
/// to the same object and rings (`preset::writer::checked_toml`).
pub fn save_preset(preset: &Preset, path: &Path) -> Result<(), String> {
    let text = crate::preset::writer::checked_toml(preset, path)?;
    write_atomically(path, text.as_bytes()).map_err(|e| crate::error_chain(&e))
}
