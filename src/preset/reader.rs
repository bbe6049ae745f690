//! Typed, path-aware reading of TOML tables, so every preset error names the file, the key
//! and what was expected.

use glam::DVec3;
use toml::{Table, Value};

use super::PresetError;

/// Where in which file a table sits, e.g. file `presets/a.toml`, key prefix `rings[1] ("index")`.
#[derive(Clone, Debug)]
pub struct TableReader<'a> {
    /// The file (or bundled name) being read, for messages.
    pub origin: &'a str,
    /// The key path of this table, empty for the top level.
    pub prefix: String,
    /// The table itself.
    pub table: &'a Table,
}

impl<'a> TableReader<'a> {
    /// A reader for the top-level table of `origin`.
    pub fn top(origin: &'a str, table: &'a Table) -> Self {
        Self {
            origin,
            prefix: String::new(),
            table,
        }
    }

    /// The full key path of `key` in this table.
    pub fn key_path(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    /// An error about `key` in this table.
    pub fn error(&self, key: &str, message: impl Into<String>) -> PresetError {
        PresetError::Invalid {
            origin: self.origin.to_owned(),
            key: self.key_path(key),
            message: message.into(),
        }
    }

    /// An error about this table as a whole.
    pub fn table_error(&self, message: impl Into<String>) -> PresetError {
        PresetError::Invalid {
            origin: self.origin.to_owned(),
            key: if self.prefix.is_empty() {
                "(top level)".to_owned()
            } else {
                self.prefix.clone()
            },
            message: message.into(),
        }
    }

    /// Fails on the first key that is not in `allowed` (in file order).
    pub fn deny_unknown(&self, allowed: &[&str]) -> Result<(), PresetError> {
        match self.table.keys().find(|k| !allowed.contains(&k.as_str())) {
            Some(key) => Err(self.error(
                key,
                format!("unknown key; expected one of: {}", allowed.join(", ")),
            )),
            None => Ok(()),
        }
    }

    fn value(&self, key: &str) -> Option<&'a Value> {
        self.table.get(key)
    }

    /// A sub-table, or `None` if absent.
    pub fn sub_table(&self, key: &str) -> Result<Option<TableReader<'a>>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(Value::Table(table)) => Ok(Some(TableReader {
                origin: self.origin,
                prefix: self.key_path(key),
                table,
            })),
            Some(other) => {
                Err(self.error(key, format!("expected a table, found {}", other.type_str())))
            }
        }
    }

    /// An array of tables (`[[key]]`), empty if absent.
    pub fn table_array(&self, key: &str) -> Result<Vec<&'a Table>, PresetError> {
        match self.value(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(items)) => items
                .iter()
                .enumerate()
                .map(|(i, item)| match item {
                    Value::Table(table) => Ok(table),
                    other => Err(self.error(
                        &format!("{key}[{i}]"),
                        format!("expected a table, found {}", other.type_str()),
                    )),
                })
                .collect(),
            Some(other) => Err(self.error(
                key,
                format!(
                    "expected an array of tables ([[{key}]]), found {}",
                    other.type_str()
                ),
            )),
        }
    }

    /// An optional string.
    pub fn string(&self, key: &str) -> Result<Option<String>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(self.error(
                key,
                format!("expected a string, found {}", other.type_str()),
            )),
        }
    }

    /// An optional boolean.
    pub fn boolean(&self, key: &str) -> Result<Option<bool>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(Value::Boolean(b)) => Ok(Some(*b)),
            Some(other) => Err(self.error(
                key,
                format!("expected true or false, found {}", other.type_str()),
            )),
        }
    }

    /// An optional finite number (integers are accepted).
    pub fn number(&self, key: &str) -> Result<Option<f64>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(value) => self.as_finite(key, value).map(Some),
        }
    }

    fn as_finite(&self, key: &str, value: &Value) -> Result<f64, PresetError> {
        let number = match value {
            Value::Float(f) => *f,
            Value::Integer(i) => *i as f64,
            other => {
                return Err(self.error(
                    key,
                    format!("expected a number, found {}", other.type_str()),
                ));
            }
        };
        if number.is_finite() {
            Ok(number)
        } else {
            Err(self.error(key, format!("expected a finite number, found {number}")))
        }
    }

    /// An optional number that must be > 0 and within the key's [`accepted_range`].
    pub fn positive(&self, key: &str) -> Result<Option<f64>, PresetError> {
        match self.number(key)? {
            Some(x) if x <= 0.0 => Err(self.error(key, format!("must be > 0, found {x}"))),
            Some(x) => {
                self.within_range(key, x)?;
                Ok(Some(x))
            }
            None => Ok(None),
        }
    }

    /// An error unless `x` lies in the key's [`accepted_range`].
    pub fn within_range(&self, key: &str, x: f64) -> Result<(), PresetError> {
        let (lo, hi) = accepted_range(key);
        if (lo..=hi).contains(&x) {
            Ok(())
        } else {
            Err(self.error(
                key,
                format!(
                    "must be between {lo:e} and {hi:e} (what the f32 sweep kernels carry without overflow or lost digits), found {x:e}"
                ),
            ))
        }
    }

    /// An optional integer in `range`.
    pub fn integer_in(
        &self,
        key: &str,
        range: std::ops::RangeInclusive<i64>,
    ) -> Result<Option<i64>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(Value::Integer(i)) if range.contains(i) => Ok(Some(*i)),
            Some(Value::Integer(i)) => Err(self.error(
                key,
                format!(
                    "must be an integer in {}..={}, found {i}",
                    range.start(),
                    range.end()
                ),
            )),
            Some(other) => Err(self.error(
                key,
                format!("expected an integer, found {}", other.type_str()),
            )),
        }
    }

    /// An optional [x, y, z] of finite numbers.
    pub fn vec3(&self, key: &str) -> Result<Option<DVec3>, PresetError> {
        match self.value(key) {
            None => Ok(None),
            Some(Value::Array(items)) if items.len() == 3 => {
                let mut v = DVec3::ZERO;
                for (i, item) in items.iter().enumerate() {
                    v[i] = self.as_finite(key, item)?;
                }
                Ok(Some(v))
            }
            Some(Value::Array(items)) => Err(self.error(
                key,
                format!("expected [x, y, z], found an array of {}", items.len()),
            )),
            Some(other) => Err(self.error(
                key,
                format!("expected [x, y, z], found {}", other.type_str()),
            )),
        }
    }

    /// A required value: turns `None` into a "missing key" error.
    pub fn required<T>(&self, key: &str, value: Option<T>, what: &str) -> Result<T, PresetError> {
        value.ok_or_else(|| self.error(key, format!("missing; expected {what}")))
    }
}

/// The accepted magnitudes of a positive preset quantity, by key (README, "Preset
/// reference"): lengths 10⁻³–10⁵ mm, speeds 10⁻⁶–10⁶ mm/s, forces 10⁻⁶–10⁶ N, friction
/// 10⁻⁶–10³. Beyond them the f32 kernels lose the answer (squares of lengths and
/// speeds, and their ratios, must stay well inside f32) while the f64 solve would not.
pub fn accepted_range(key: &str) -> (f64, f64) {
    match key {
        "radius_mm" | "half_length_mm" | "half_extents_mm" | "belt_width_mm" => (1e-3, 1e5),
        "max_speed_mm_s" => (1e-6, 1e6),
        "normal_force_n" => (1e-6, 1e6),
        "friction" => (1e-6, 1e3),
        "scale" => (1e-6, 1e6),
        _ => (f64::MIN_POSITIVE, f64::MAX),
    }
}
