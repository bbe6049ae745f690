//! Presets: named setups in TOML (README "Preset reference"). Loading validates everything
//! a solve needs, and every error names the file, the key and what was expected.

mod bundled;
pub mod reader;
pub mod sweep_tables;
pub mod writer;

use std::path::Path;

use glam::DVec3;

use crate::model::{
    ContactModel, EquilibriumModel, Layout, Motion, RingGeometryError, RingSpec, Shape,
};
use reader::TableReader;

pub use crate::model::fmt_vec;
pub use bundled::{BUNDLED, bundled_text};
pub use sweep_tables::{
    CoverageConfig, DetourConfig, DetourCost, DirectionVariation, SweepConfig, TiltRange, TiltSweep,
};

/// Defaults of optional keys (documented in the README's preset reference).
pub mod defaults {
    /// `[model] friction`.
    pub const FRICTION: f64 = 0.8;
    /// `[model] patch_samples`.
    pub const PATCH_SAMPLES: u32 = 5;
    /// `[[rings]] tilt_deg`.
    pub const TILT_DEG: f64 = 30.0;
    /// `[[rings]] normal_force_n`.
    pub const NORMAL_FORCE_N: f64 = 1.0;
    /// `[[rings]] max_speed_mm_s`.
    pub const MAX_SPEED_MM_S: f64 = 10.0;
    /// `[[rings]] belt_width_mm` (the paper's belt).
    pub const BELT_WIDTH_MM: f64 = 18.0;
}

/// Most patch samples per ring (keeps GPU work per solve bounded).
pub const MAX_PATCH_SAMPLES: i64 = 32;

/// What went wrong loading a preset.
#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    /// The file could not be read.
    #[error("cannot read preset file {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Neither a file nor a bundled preset.
    #[error(
        "no preset file or bundled preset named `{name}` (bundled: {available}; see `ringsweep presets`)"
    )]
    NotFound {
        /// The name given.
        name: String,
        /// The bundled names.
        available: String,
    },
    /// The text is not valid TOML.
    #[error("{origin}:{line}:{column}: TOML syntax error: {message}")]
    Syntax {
        /// File or bundled name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key is missing, unknown or has a bad value.
    #[error("{origin}: {key}: {message}")]
    Invalid {
        /// File or bundled name.
        origin: String,
        /// Full key path, e.g. `rings[1] ("index").tilt_deg`.
        key: String,
        /// What was expected.
        message: String,
    },
}

/// One ring of a preset: its label and the physics.
#[derive(Clone, Debug, PartialEq)]
pub struct RingPreset {
    /// Label shown in outputs (`ring1`, `ring2`, … when absent).
    pub label: String,
    /// The ring as the model sees it.
    pub spec: RingSpec,
}

/// A loaded, validated preset.
#[derive(Clone, Debug, PartialEq)]
pub struct Preset {
    /// Preset name (the file stem when absent).
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Where it came from: a path, or `bundled:NAME`.
    pub origin: String,
    /// Equilibrium model to solve (`[model] equilibrium`).
    pub equilibrium: EquilibriumModel,
    /// Rotation only, or twist with free translation directions (`[model] motion`).
    pub motion: Motion,
    /// Ring labels, same order as `layout.rings`.
    pub labels: Vec<String>,
    /// Belt speed each ring starts at in the explorer (`[[rings]] speed_mm_s`, mm/s, within
    /// ± its max_speed_mm_s); `None`: the explorer's default for that ring.
    pub start_speeds_mm_s: Vec<Option<f64>>,
    /// Object, rings and contact model with computed geometry.
    pub layout: Layout,
    /// What a sweep varies (`[sweep]`; absent: one setup).
    pub sweep: SweepConfig,
    /// Coverage binning (`[coverage]`).
    pub coverage: CoverageConfig,
    /// Detour costs (`[detour]`).
    pub detour: DetourConfig,
    /// When a ring can hold the object (`[grasp]`: edge margin, steepest normal).
    pub grasp: crate::model::GraspLimits,
    /// The TOML text it was loaded from.
    pub text: String,
}

/// At most `max` of `items`, comma separated, with how many there are in all when some
/// are left out: error lines stay short however many rings a preset has.
pub fn short_list(items: &[String], max: usize) -> String {
    if items.len() <= max {
        items.join(", ")
    } else {
        format!("{}, … ({} in all)", items[..max].join(", "), items.len())
    }
}

/// `name` as one safe path component for default output paths: ASCII letters, digits,
/// `-`, `_` and `.` kept, anything else (separators, spaces, `..`) replaced by `_`,
/// leading dots dropped; `preset` when nothing is left.
pub fn path_component(name: &str) -> String {
    let kept: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let kept = kept.trim_start_matches('.').replace("..", "_");
    if kept.is_empty() {
        "preset".to_owned()
    } else {
        kept
    }
}

impl Preset {
    /// What its sweep is planned from (`SweepSchedule::new`).
    pub fn sweep_spec(&self) -> crate::sweep::config::SweepSpec<'_> {
        crate::sweep::config::SweepSpec {
            name: &self.name,
            layout: &self.layout,
            labels: &self.labels,
            motion: &self.motion,
            sweep: &self.sweep,
            coverage: &self.coverage,
        }
    }

    /// Its sweep planned with `model`.
    pub fn sweep_schedule(
        &self,
        model: EquilibriumModel,
    ) -> Result<crate::sweep::schedule::SweepSchedule, crate::sweep::schedule::PlanError> {
        crate::sweep::schedule::SweepSchedule::new(&self.sweep_spec(), model)
    }

    /// The preset's name as one safe path component ([`path_component`]): what default
    /// output paths under `ringsweep-out/` are named after.
    pub fn output_name(&self) -> String {
        path_component(&self.name)
    }

    /// Loads `name_or_path`: a file if one exists there (or the name looks like a path),
    /// otherwise a bundled preset of that name.
    pub fn resolve(name_or_path: &str) -> Result<Self, PresetError> {
        let path = Path::new(name_or_path);
        let looks_like_path = name_or_path.ends_with(".toml") || name_or_path.contains('/');
        if path.exists() || looks_like_path {
            return Self::load(path);
        }
        Self::bundled(name_or_path)
    }

    /// Loads the bundled preset `name`.
    pub fn bundled(name: &str) -> Result<Self, PresetError> {
        match bundled_text(name) {
            Some(text) => Self::from_toml_str(text, &format!("bundled:{name}"), name),
            None => Err(PresetError::NotFound {
                name: name.to_owned(),
                available: BUNDLED
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    /// Loads a preset file.
    pub fn load(path: &Path) -> Result<Self, PresetError> {
        let text = std::fs::read_to_string(path).map_err(|source| PresetError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Self::from_toml_str(&text, &path.display().to_string(), &stem)
    }

    /// Parses and validates preset text. `origin` names it in errors; `default_name` is used
    /// when the text has no `name`.
    pub fn from_toml_str(
        text: &str,
        origin: &str,
        default_name: &str,
    ) -> Result<Self, PresetError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| syntax_error(text, origin, &e))?;
        let top = TableReader::top(origin, &table);
        top.deny_unknown(&[
            "name",
            "description",
            "object",
            "model",
            "rings",
            "sweep",
            "coverage",
            "detour",
            "grasp",
        ])?;
        let name = top
            .string("name")?
            .unwrap_or_else(|| default_name.to_owned());
        let description = top.string("description")?.unwrap_or_default();

        let object = top.sub_table("object")?;
        let object = top.required("object", object, "an [object] table")?;
        let shape = read_shape(&object, origin)?;

        let (equilibrium, contact, default_friction, motion) = match top.sub_table("model")? {
            Some(model) => read_model(&model)?,
            None => (
                EquilibriumModel::Dissipation,
                ContactModel::Point,
                defaults::FRICTION,
                Motion::Rotation,
            ),
        };

        let ring_tables = top.table_array("rings")?;
        if ring_tables.is_empty() {
            return Err(top.error("rings", "no rings; add at least one [[rings]] table"));
        }
        let mut labels = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut rings = Vec::new();
        let mut start_speeds_mm_s = Vec::new();
        for (index, ring_table) in ring_tables.iter().enumerate() {
            let (label, spec, start_speed) =
                read_ring(origin, index, ring_table, default_friction)?;
            start_speeds_mm_s.push(start_speed);
            if !seen.insert(label.clone()) {
                return Err(top.error(
                    &format!("{}.label", ring_prefix(index, &label)),
                    "duplicate label; ring labels must be unique",
                ));
            }
            labels.push(label);
            rings.push(spec);
        }
        let sweep = sweep_tables::read_sweep(top.sub_table("sweep")?, &labels)?;
        let coverage = sweep_tables::read_coverage(top.sub_table("coverage")?)?;
        let detour = sweep_tables::read_detour(top.sub_table("detour")?, coverage.nside)?;
        let grasp = match top.sub_table("grasp")? {
            Some(table) => read_grasp(&table)?,
            None => crate::model::GraspLimits::default(),
        };
        let layout = Layout::new(shape, rings, contact).map_err(|e| {
            let ring = TableReader {
                origin,
                prefix: ring_prefix(e.ring, &labels[e.ring]),
                table: ring_tables[e.ring],
            };
            match e.source {
                RingGeometryError::Parallel(parallel) => ring.error(
                    "finger_axis",
                    format!(
                        "{} is parallel to the contact normal {} at direction {}; the belt direction is undefined",
                        fmt_vec(parallel.finger_axis),
                        fmt_vec(parallel.normal),
                        fmt_vec(layout_direction(ring_tables[e.ring])),
                    ),
                ),
                RingGeometryError::RayMisses { direction } => ring.error(
                    "direction",
                    format!("the ray along {} misses the object's mesh", fmt_vec(direction)),
                ),
            }
        })?;
        Ok(Self {
            name,
            description,
            origin: origin.to_owned(),
            equilibrium,
            motion,
            labels,
            start_speeds_mm_s,
            layout,
            sweep,
            coverage,
            detour,
            grasp,
            text: text.to_owned(),
        })
    }
}

fn layout_direction(table: &toml::Table) -> DVec3 {
    let reader = TableReader::top("", table);
    reader
        .vec3("direction")
        .ok()
        .flatten()
        .unwrap_or(DVec3::ZERO)
}

fn ring_prefix(index: usize, label: &str) -> String {
    format!("rings[{index}] (\"{label}\")")
}

fn syntax_error(text: &str, origin: &str, error: &toml::de::Error) -> PresetError {
    let offset = error.span().map(|s| s.start).unwrap_or(0).min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    PresetError::Syntax {
        origin: origin.to_owned(),
        line,
        column,
        message: error.message().replace('\n', " ").trim().to_owned(),
    }
}

/// Reads `[object]`. A mesh's file is found relative to the folder of the preset named
/// by `origin` (a bundled preset's meshes are bundled).
fn read_shape(object: &TableReader, origin: &str) -> Result<Shape, PresetError> {
    let kind = object.string("shape")?;
    let kind = object.required(
        "shape",
        kind,
        "one of sphere, box, cylinder, ellipsoid, mesh",
    )?;
    let keys: &[&str] = match kind.as_str() {
        "mesh" => &["shape", "mesh", "scale"],
        "sphere" => &["shape", "radius_mm"],
        "box" | "ellipsoid" => &["shape", "half_extents_mm"],
        "cylinder" => &["shape", "radius_mm", "half_length_mm"],
        other => {
            return Err(object.error(
                "shape",
                format!(
                    "unknown shape `{other}`; expected one of sphere, box, cylinder, ellipsoid, mesh"
                ),
            ));
        }
    };
    if let Some(key) = object.table.keys().find(|k| !keys.contains(&k.as_str())) {
        return Err(object.error(
            key,
            format!(
                "unknown key for shape `{kind}`; expected one of: {}",
                keys.join(", ")
            ),
        ));
    }
    let radius = || {
        let r = object.positive("radius_mm")?;
        object.required("radius_mm", r, "a radius in mm (> 0)")
    };
    let half_extents = || {
        let h = object.vec3("half_extents_mm")?;
        let h = object.required("half_extents_mm", h, "[x, y, z] half extents in mm")?;
        if h.min_element() <= 0.0 {
            return Err(object.error(
                "half_extents_mm",
                format!("every half extent must be > 0, found {}", fmt_vec(h)),
            ));
        }
        for x in h.to_array() {
            object.within_range("half_extents_mm", x)?;
        }
        Ok(h)
    };
    Ok(match kind.as_str() {
        "mesh" => {
            let file = object.string("mesh")?;
            let file = object.required(
                "mesh",
                file,
                "a .obj or .stl file, relative to the preset file (or bundled:NAME)",
            )?;
            let scale = object.positive("scale")?.unwrap_or(1.0);
            object.within_range("scale", scale)?;
            let preset_dir = match origin.strip_prefix("bundled:") {
                Some(_) => None,
                None => Some(
                    Path::new(origin)
                        .parent()
                        .map(Path::to_path_buf)
                        .unwrap_or_default(),
                ),
            };
            let mesh = crate::model::Mesh::load(&file, preset_dir.as_deref(), scale)
                .map_err(|e| object.error("mesh", e.to_string()))?;
            Shape::Mesh(std::sync::Arc::new(mesh))
        }
        "sphere" => Shape::Sphere {
            radius_mm: radius()?,
        },
        "box" => Shape::Box {
            half_extents_mm: half_extents()?,
        },
        "ellipsoid" => Shape::Ellipsoid {
            half_extents_mm: half_extents()?,
        },
        _ => {
            let half_length = object.positive("half_length_mm")?;
            Shape::Cylinder {
                radius_mm: radius()?,
                half_length_mm: object.required(
                    "half_length_mm",
                    half_length,
                    "a half length along z in mm (> 0)",
                )?,
            }
        }
    })
}

fn read_grasp(grasp: &TableReader) -> Result<crate::model::GraspLimits, PresetError> {
    grasp.deny_unknown(&["edge_margin_mm", "max_normal_angle_deg"])?;
    let defaults = crate::model::GraspLimits::default();
    let edge_margin_mm = grasp
        .number("edge_margin_mm")?
        .unwrap_or(defaults.edge_margin_mm);
    if edge_margin_mm < 0.0 {
        return Err(grasp.error(
            "edge_margin_mm",
            format!("must be ≥ 0 mm, found {edge_margin_mm}"),
        ));
    }
    let max_normal_angle_deg = grasp
        .number("max_normal_angle_deg")?
        .unwrap_or(defaults.max_normal_angle_deg);
    if !(max_normal_angle_deg > 0.0 && max_normal_angle_deg <= 90.0) {
        return Err(grasp.error(
            "max_normal_angle_deg",
            format!("must be in (0, 90] degrees, found {max_normal_angle_deg}"),
        ));
    }
    Ok(crate::model::GraspLimits {
        edge_margin_mm,
        max_normal_angle_deg,
    })
}

fn read_motion(model: &TableReader) -> Result<Motion, PresetError> {
    let list = match model.table.get("free_translation") {
        None => None,
        Some(toml::Value::Array(items)) => Some(items),
        Some(other) => {
            return Err(model.error(
                "free_translation",
                format!(
                    "expected an array of [x, y, z] directions, found {}",
                    other.type_str()
                ),
            ));
        }
    };
    match (model.string("motion")?.as_deref(), list) {
        (None | Some("rotation"), None) => Ok(Motion::Rotation),
        (None | Some("rotation"), Some(_)) => Err(model.error(
            "free_translation",
            "only used with motion = \"twist\"; set motion = \"twist\" or remove it",
        )),
        (Some("twist"), None) => Err(model.error(
            "free_translation",
            "missing; motion = \"twist\" needs the directions the object may slide along, e.g. [[0.0, 0.0, 1.0]]",
        )),
        (Some("twist"), Some(items)) => {
            if items.is_empty() || items.len() > 3 {
                return Err(model.error(
                    "free_translation",
                    format!("expected 1 to 3 directions, found {}", items.len()),
                ));
            }
            let mut directions = Vec::new();
            for (i, item) in items.iter().enumerate() {
                let key = format!("free_translation[{i}]");
                let mut probe = toml::Table::new();
                probe.insert(key.clone(), item.clone());
                let reader = TableReader {
                    origin: model.origin,
                    prefix: model.prefix.clone(),
                    table: &probe,
                };
                let v = reader.vec3(&key)?.unwrap_or(DVec3::ZERO);
                if v.length() < 1e-9 {
                    return Err(reader.error(&key, format!("must not be the zero vector, found {}", fmt_vec(v))));
                }
                directions.push(v);
            }
            let basis = crate::model::twist::orthonormal_basis(&directions);
            if basis.len() < directions.len() {
                return Err(model.error(
                    "free_translation",
                    "the directions are linearly dependent; give independent ones",
                ));
            }
            Ok(Motion::Twist(basis))
        }
        (Some(other), _) => Err(model.error(
            "motion",
            format!("unknown motion `{other}`; expected rotation or twist"),
        )),
    }
}

fn read_model(
    model: &TableReader,
) -> Result<(EquilibriumModel, ContactModel, f64, Motion), PresetError> {
    model.deny_unknown(&[
        "equilibrium",
        "contact",
        "patch_samples",
        "friction",
        "motion",
        "free_translation",
    ])?;
    let equilibrium = match model.string("equilibrium")? {
        None => EquilibriumModel::Dissipation,
        Some(name) => EquilibriumModel::from_name(&name).ok_or_else(|| {
            model.error(
                "equilibrium",
                format!("unknown model `{name}`; expected dissipation or paper"),
            )
        })?,
    };
    let samples = model.integer_in("patch_samples", 1..=MAX_PATCH_SAMPLES)?;
    let samples = samples.map(|s| s as u32).unwrap_or(defaults::PATCH_SAMPLES);
    let contact = match model.string("contact")?.as_deref() {
        None | Some("point") => ContactModel::Point,
        Some("patch") => ContactModel::Patch { samples },
        Some(other) => {
            return Err(model.error(
                "contact",
                format!("unknown contact `{other}`; expected point or patch"),
            ));
        }
    };
    let friction = model.positive("friction")?.unwrap_or(defaults::FRICTION);
    Ok((equilibrium, contact, friction, read_motion(model)?))
}

fn read_ring(
    origin: &str,
    index: usize,
    table: &toml::Table,
    default_friction: f64,
) -> Result<(String, RingSpec, Option<f64>), PresetError> {
    let unlabelled = TableReader {
        origin,
        prefix: format!("rings[{index}]"),
        table,
    };
    let label = unlabelled
        .string("label")?
        .unwrap_or_else(|| format!("ring{}", index + 1));
    let ring = TableReader {
        origin,
        prefix: ring_prefix(index, &label),
        table,
    };
    ring.deny_unknown(&[
        "label",
        "direction",
        "finger_axis",
        "tilt_deg",
        "normal_force_n",
        "max_speed_mm_s",
        "belt_width_mm",
        "friction",
        "speed_mm_s",
    ])?;
    let nonzero = |key: &str| -> Result<DVec3, PresetError> {
        let v = ring.vec3(key)?;
        let v = ring.required(key, v, "[x, y, z], not all zero")?;
        // Only the direction matters: scaled so that its largest component is ±1, any
        // finite non-zero vector (1e300 or 1e-300 alike) has a unit direction.
        let largest = v.abs().max_element();
        if largest == 0.0 {
            return Err(ring.error(
                key,
                format!("must not be the zero vector, found {}", fmt_vec(v)),
            ));
        }
        Ok(v / largest)
    };
    let spec = RingSpec {
        direction: nonzero("direction")?,
        finger_axis: nonzero("finger_axis")?,
        tilt_deg: ring.number("tilt_deg")?.unwrap_or(defaults::TILT_DEG),
        normal_force_n: ring
            .positive("normal_force_n")?
            .unwrap_or(defaults::NORMAL_FORCE_N),
        friction: ring.positive("friction")?.unwrap_or(default_friction),
        belt_width_mm: ring
            .positive("belt_width_mm")?
            .unwrap_or(defaults::BELT_WIDTH_MM),
        max_speed_mm_s: ring
            .positive("max_speed_mm_s")?
            .unwrap_or(defaults::MAX_SPEED_MM_S),
    };
    let start_speed = ring.number("speed_mm_s")?;
    if let Some(speed) = start_speed
        && speed.abs() > spec.max_speed_mm_s
    {
        return Err(ring.error(
            "speed_mm_s",
            format!(
                "{speed} mm/s is beyond the ring's max_speed_mm_s = {}",
                spec.max_speed_mm_s
            ),
        ));
    }
    Ok((label, spec, start_speed))
}
