//! The scene file's TOML layout as serde reads it, before the dimension is known (vectors are
//! lists of numbers, checked against `dim` when the scene is checked), and [`Source`]: where
//! a key stands in the text, for messages that name the file, the line and the key.

use anyhow::{bail, Result};
use serde::Deserialize;
use sph_core::Vector;
use std::path::Path;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub dim: Option<usize>,
    pub name: String,
    pub dx: f64,
    pub t_end: f64,
    pub rho0: f64,
    pub c0: Option<f64>,
    pub c0_factor: Option<f64>,
    pub u_ref: Option<f64>,
    pub gravity: Option<Vec<f64>>,
    pub viscosity: Option<f64>,
    pub background_pressure: Option<f64>,
    pub output_every: Option<f64>,
    pub free_surface: Option<bool>,
    pub samples: Option<usize>,
    pub domain: Domain,
    pub walls: Option<Walls>,
    #[serde(default)]
    pub fluid: Vec<Block>,
    #[serde(default)]
    pub probe: Vec<Point>,
    #[serde(default)]
    pub sensor: Vec<Point>,
    #[serde(default)]
    pub gauge: Vec<GaugeSpec>,
    #[serde(default)]
    pub obstacle: Vec<ObstacleSpec>,
}

/// `[domain]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Domain {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
    pub periodic: Option<Vec<bool>>,
}

/// `[walls]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Walls {
    pub sides: Vec<String>,
    pub slip: Option<String>,
    pub lid: Option<Lid>,
}

/// `lid = { side, velocity }` of `[walls]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Lid {
    pub side: String,
    pub velocity: Vec<f64>,
}

/// A `[[fluid]]` block.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Block {
    pub shape: String,
    pub min: Option<Vec<f64>>,
    pub max: Option<Vec<f64>>,
    pub centre: Option<Vec<f64>>,
    pub radius: Option<f64>,
    pub points: Option<Vec<Vec<f64>>>,
    pub velocity: Option<Vec<f64>>,
    pub pressure: Option<toml::Value>,
    pub lattice: Option<String>,
}

/// A `[[probe]]` or a `[[sensor]]`: a name and a point.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Point {
    pub name: String,
    pub at: Vec<f64>,
}

/// A `[[gauge]]`: the vertical line up from `base`, `height` long.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GaugeSpec {
    pub name: String,
    pub base: Vec<f64>,
    pub height: Option<f64>,
}

/// An `[[obstacle]]`: a polygon (`points`, 2D) or a box (`min`, `max`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObstacleSpec {
    pub shape: Option<String>,
    pub points: Option<Vec<Vec<f64>>>,
    pub min: Option<Vec<f64>>,
    pub max: Option<Vec<f64>>,
}

/// The text of a scene file and its path, to say where a key stands.
#[derive(Clone, Copy)]
pub(super) struct Source<'a> {
    pub path: &'a Path,
    pub text: &'a str,
}

/// Whether a line sets `key` (`key = ...`).
fn sets(line: &str, key: &str) -> bool {
    line.trim_start()
        .strip_prefix(key)
        .is_some_and(|rest| rest.trim_start().starts_with('='))
}

/// Whether a line opens a table (`[name]` or `[[name]]`).
fn opens_table(line: &str) -> bool {
    line.trim_start().starts_with('[')
}

impl Source<'_> {
    /// `file:line` (or `file` where the line is unknown).
    fn place(&self, line: Option<usize>) -> String {
        match line {
            Some(l) => format!("{}:{l}", self.path.display()),
            None => self.path.display().to_string(),
        }
    }

    /// The line of `key` (1-based), the first after the header of `table` when one is given.
    fn line_of(&self, table: Option<&str>, key: &str) -> Option<usize> {
        let start = match table {
            Some(t) => self.text.lines().position(|l| {
                let l = l.trim_start();
                l.starts_with(&format!("[{t}]")) || l.starts_with(&format!("[[{t}]]"))
            })?,
            None => 0,
        };
        self.text
            .lines()
            .enumerate()
            .skip(start)
            .find(|(_, l)| sets(l, key))
            .map(|(k, _)| k + 1)
    }

    /// The line of the header of entry `index` (0-based) of the array of tables `[[table]]`.
    fn entry_line(&self, table: &str, index: usize) -> Option<usize> {
        let header = format!("[[{table}]]");
        self.text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with(&header))
            .nth(index)
            .map(|(k, _)| k + 1)
    }

    /// The line of `key` within entry `index` of `[[table]]`, else of its header.
    fn entry_key_line(&self, table: &str, index: usize, key: &str) -> Option<usize> {
        let header = self.entry_line(table, index)?;
        self.text
            .lines()
            .enumerate()
            .skip(header)
            .take_while(|(_, l)| !opens_table(l))
            .find(|(_, l)| sets(l, key))
            .map(|(k, _)| k + 1)
            .or(Some(header))
    }

    /// `file:line: `key`` of a top-level key or a key of `[table]`.
    pub fn at(&self, table: Option<&str>, key: &str) -> String {
        format!("{}: `{key}`", self.place(self.line_of(table, key)))
    }

    /// `file:line: [[table]] label` of the header of entry `index`, e.g. `[[fluid]] block 2`.
    pub fn entry(&self, table: &str, index: usize, label: &str) -> String {
        format!(
            "{}: [[{table}]] {label}",
            self.place(self.entry_line(table, index))
        )
    }

    /// `file:line: [[table]] label: `key`` of a key of entry `index`.
    pub fn entry_key(&self, table: &str, index: usize, label: &str, key: &str) -> String {
        format!(
            "{}: [[{table}]] {label}: `{key}`",
            self.place(self.entry_key_line(table, index, key))
        )
    }

    /// The file alone.
    pub fn file(&self) -> String {
        self.path.display().to_string()
    }
}

/// A point of `D` finite components; `at` says where it stands (e.g. [`Source::at`]).
pub(super) fn vector<const D: usize>(v: &[f64], at: &str) -> Result<Vector<D>> {
    if v.len() != D {
        bail!(
            "{at} must have {D} components (the scene is {D}D: `dim = {D}`), got {}",
            v.len()
        );
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        bail!("{at} must be finite numbers, got {x}");
    }
    Ok(Vector::<D>::from_fn(|a, _| v[a]))
}

/// `D` flags; `at` says where they stand.
pub(super) fn flags<const D: usize>(v: &[bool], at: &str) -> Result<[bool; D]> {
    if v.len() != D {
        bail!(
            "{at} must have {D} entries (the scene is {D}D: `dim = {D}`), got {}",
            v.len()
        );
    }
    Ok(std::array::from_fn(|a| v[a]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_found_in_their_table_and_entry() {
        let text = "name = \"s\"\n[domain]\nmin = [0, 0]\n[[fluid]]\nmin = [1, 1]\n[[fluid]]\nshape = \"box\"\nmin = [2, 2]\n[[probe]]\n";
        let s = Source {
            path: Path::new("s.toml"),
            text,
        };
        assert_eq!(s.at(None, "name"), "s.toml:1: `name`");
        assert_eq!(s.at(Some("domain"), "min"), "s.toml:3: `min`");
        assert_eq!(
            s.entry("fluid", 1, "block 2"),
            "s.toml:6: [[fluid]] block 2"
        );
        assert_eq!(
            s.entry_key("fluid", 1, "block 2", "min"),
            "s.toml:8: [[fluid]] block 2: `min`"
        );
        // A key the entry lacks: its header.
        assert_eq!(
            s.entry_key("fluid", 0, "block 1", "max"),
            "s.toml:4: [[fluid]] block 1: `max`"
        );
        assert_eq!(s.entry("probe", 3, "x"), "s.toml: [[probe]] x");
        let e = vector::<3>(&[1.0, 2.0], "here").unwrap_err().to_string();
        assert!(
            e.contains("here must have 3 components") && e.contains("got 2"),
            "{e}"
        );
        assert!(vector::<2>(&[1.0, f64::NAN], "here").is_err());
        assert_eq!(
            vector::<2>(&[1.0, 2.0], "").unwrap(),
            Vector::<2>::new(1.0, 2.0)
        );
        assert!(flags::<3>(&[true], "p").is_err());
    }
}
