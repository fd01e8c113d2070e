//! A user's own 2D scene from a TOML file (`bench-suite run --scene FILE.toml`): the domain
//! box, periodic axes, fluid blocks (box, circle, polygon) with their initial velocity and
//! pressure (a constant or hydrostatic), walls on the box sides (one may be a moving lid),
//! gravity, viscosity, rho0, c0 (or its factor of the reference speed), dx, t_end, the
//! snapshot interval, and probes whose pressure and velocity are written over time.
//! `bench-suite scene --example` prints a commented example (`scenes/example.toml`).
//!
//! Every problem is found before the run: unknown, missing or mistyped keys (the TOML
//! reader names the line and the key), impossible values (zero or negative dx, density,
//! t_end, ...), fluid outside the domain, fluid blocks that overlap each other, walls on a
//! periodic axis, no fluid, a probe outside the domain, a scene too large for the machine.
//! Each message names the file, the line and the key, and says what is expected.

use super::{box_walls, wall_layers, Case, CaseInfo, Curve, Observer, Outcome, Setup};
use crate::params::Params;
use anyhow::{bail, Context, Result};
use serde::Deserialize;
use sph_core::boundary::WallSlip;
use sph_core::geometry::{lattice_box, WALL_NORMAL};
use sph_core::scene::fluid_from_positions;
use sph_core::{ParticleSet, Physics, Scene, Solver, Vector};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The commented example scene.
pub const EXAMPLE: &str = include_str!("../../scenes/example.toml");

/// The sound speed is this factor times the reference speed when the file gives neither
/// `c0` nor `c0_factor` (CASES.md: c0 >= 10 U_max).
pub const DEFAULT_C0_FACTOR: f64 = 10.0;

/// Memory a particle takes at most ([`crate::run`] measures 0.94 to 1.63 kB).
const BYTES_PER_PARTICLE: f64 = 2048.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    dx: f64,
    t_end: f64,
    rho0: f64,
    c0: Option<f64>,
    c0_factor: Option<f64>,
    u_ref: Option<f64>,
    gravity: Option<[f64; 2]>,
    viscosity: Option<f64>,
    background_pressure: Option<f64>,
    output_every: Option<f64>,
    free_surface: Option<bool>,
    domain: Domain,
    walls: Option<Walls>,
    #[serde(default)]
    fluid: Vec<Block>,
    #[serde(default)]
    probe: Vec<ProbeSpec>,
    #[serde(default)]
    obstacle: Vec<ObstacleSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleSpec {
    points: Vec<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Domain {
    min: [f64; 2],
    max: [f64; 2],
    periodic: Option<[bool; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Walls {
    sides: Vec<String>,
    slip: Option<String>,
    lid: Option<Lid>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Lid {
    side: String,
    velocity: [f64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Block {
    shape: String,
    min: Option<[f64; 2]>,
    max: Option<[f64; 2]>,
    centre: Option<[f64; 2]>,
    radius: Option<f64>,
    points: Option<Vec<[f64; 2]>>,
    velocity: Option<[f64; 2]>,
    pressure: Option<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProbeSpec {
    name: String,
    at: [f64; 2],
}

/// A fluid block's region.
#[derive(Clone, Debug, PartialEq)]
enum Region {
    Box(Vector<2>, Vector<2>),
    Circle(Vector<2>, f64),
    Polygon(Vec<Vector<2>>),
}

impl Region {
    fn contains(&self, x: &Vector<2>) -> bool {
        match self {
            Region::Box(lo, hi) => (0..2).all(|a| x[a] >= lo[a] && x[a] <= hi[a]),
            Region::Circle(c, r) => (x - c).norm() <= *r,
            Region::Polygon(p) => {
                // Even-odd rule.
                let mut inside = false;
                for k in 0..p.len() {
                    let (a, b) = (p[k], p[(k + 1) % p.len()]);
                    if (a[1] > x[1]) != (b[1] > x[1]) {
                        let at = a[0] + (x[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if x[0] < at {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// The bounding box.
    fn bounds(&self) -> (Vector<2>, Vector<2>) {
        match self {
            Region::Box(lo, hi) => (*lo, *hi),
            Region::Circle(c, r) => (c - Vector::<2>::repeat(*r), c + Vector::<2>::repeat(*r)),
            Region::Polygon(p) => p.iter().fold(
                (
                    Vector::<2>::repeat(f64::INFINITY),
                    Vector::<2>::repeat(f64::NEG_INFINITY),
                ),
                |(lo, hi), q| (lo.inf(q), hi.sup(q)),
            ),
        }
    }
}

/// The initial pressure of a block.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Pressure {
    Constant(f64),
    Hydrostatic,
}

/// A scene file read and checked, ready to build.
#[derive(Debug)]
pub struct UserScene {
    /// Where it was read from.
    pub path: PathBuf,
    info: &'static CaseInfo,
    file: File,
    text: String,
    blocks: Vec<(Region, Vector<2>, Pressure)>,
    sides: [[bool; 2]; 2],
    lid: Option<(usize, usize, Vector<2>)>,
    slip: WallSlip,
    probes: Vec<(String, Vector<2>)>,
    obstacles: Vec<Region>,
}

/// The line of `key` in the file (1-based), the first after the header of `table` when one
/// is given, for messages.
fn line_of(text: &str, table: Option<&str>, key: &str) -> Option<usize> {
    let start = match table {
        Some(t) => text.lines().position(|l| {
            l.trim_start().starts_with(&format!("[{t}]"))
                || l.trim_start().starts_with(&format!("[[{t}]]"))
        })?,
        None => 0,
    };
    text.lines()
        .enumerate()
        .skip(start)
        .find(|(_, l)| {
            let l = l.trim_start();
            l.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|(k, _)| k + 1)
}

const SIDES: [(&str, usize, usize); 4] = [
    ("left", 0, 0),
    ("right", 0, 1),
    ("bottom", 1, 0),
    ("top", 1, 1),
];

fn side(name: &str) -> Option<(usize, usize)> {
    SIDES
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, a, s)| (*a, *s))
}

fn vec2(v: [f64; 2]) -> Vector<2> {
    Vector::<2>::new(v[0], v[1])
}

impl UserScene {
    /// Reads and checks a scene file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the scene file {}", path.display()))?;
        Self::parse(&text, path)
    }

    /// Checks a scene file's text (`path` names it in messages).
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let file: File = toml::from_str(text).map_err(|e| {
            anyhow::anyhow!(
                "{}: {}",
                path.display(),
                e.to_string().trim_end().replace('\n', "\n  ")
            )
        })?;
        let at = |table: Option<&str>, key: &str| -> String {
            match line_of(text, table, key) {
                Some(l) => format!("{}:{l}: `{key}`", path.display()),
                None => format!("{}: `{key}`", path.display()),
            }
        };
        let positive = |v: f64, table: Option<&str>, key: &str| -> Result<()> {
            if !(v > 0.0 && v.is_finite()) {
                bail!("{} must be a positive number, got {v}", at(table, key));
            }
            Ok(())
        };
        let finite = |v: &[f64], table: Option<&str>, key: &str| -> Result<()> {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                bail!("{} must be finite numbers, got {x}", at(table, key));
            }
            Ok(())
        };
        if file.name.trim().is_empty() {
            bail!("{} must not be empty", at(None, "name"));
        }
        positive(file.dx, None, "dx")?;
        positive(file.t_end, None, "t_end")?;
        positive(file.rho0, None, "rho0")?;
        match (file.c0, file.c0_factor) {
            (Some(_), Some(_)) => bail!("{}: give `c0` or `c0_factor`, not both", path.display()),
            (Some(c), None) => positive(c, None, "c0")?,
            (None, Some(f)) => positive(f, None, "c0_factor")?,
            (None, None) => {}
        }
        if let Some(u) = file.u_ref {
            positive(u, None, "u_ref")?;
        }
        if let Some(g) = file.gravity {
            finite(&g, None, "gravity")?;
        }
        if let Some(nu) = file.viscosity {
            if !(nu >= 0.0 && nu.is_finite()) {
                bail!("{} must be >= 0, got {nu}", at(None, "viscosity"));
            }
        }
        if let Some(p) = file.background_pressure {
            if !(p >= 0.0 && p.is_finite()) {
                bail!("{} must be >= 0, got {p}", at(None, "background_pressure"));
            }
        }
        if let Some(o) = file.output_every {
            positive(o, None, "output_every")?;
        }
        let d = &file.domain;
        finite(&d.min, Some("domain"), "min")?;
        finite(&d.max, Some("domain"), "max")?;
        let (lo, hi) = (vec2(d.min), vec2(d.max));
        for a in 0..2 {
            if hi[a] <= lo[a] {
                bail!(
                    "{}: `max` must be above `min` on every axis, got {:?} and {:?}",
                    at(Some("domain"), "max"),
                    d.min,
                    d.max
                );
            }
            if (hi[a] - lo[a]) / file.dx < 2.0 {
                bail!(
                    "{}: the domain is less than two spacings across on axis {a}",
                    at(None, "dx")
                );
            }
        }
        let periodic = d.periodic.unwrap_or([false, false]);
        let mut sides = [[false; 2]; 2];
        let mut slip = WallSlip::NoSlip;
        let mut lid = None;
        if let Some(w) = &file.walls {
            for s in &w.sides {
                let (a, k) = side(s).with_context(|| {
                    format!(
                        "{}: unknown side '{s}' (expected left, right, bottom, top)",
                        at(Some("walls"), "sides")
                    )
                })?;
                if periodic[a] {
                    bail!(
                        "{}: a wall on side '{s}' of a periodic axis",
                        at(Some("walls"), "sides")
                    );
                }
                sides[a][k] = true;
            }
            slip = match w.slip.as_deref() {
                None | Some("no-slip") => WallSlip::NoSlip,
                Some("free-slip") => WallSlip::FreeSlip,
                Some(o) => bail!(
                    "{}: '{o}' (expected no-slip or free-slip)",
                    at(Some("walls"), "slip")
                ),
            };
            if let Some(l) = &w.lid {
                let (a, k) = side(&l.side).with_context(|| {
                    format!(
                        "{}: unknown side '{}' of the lid",
                        at(Some("walls"), "lid"),
                        l.side
                    )
                })?;
                if !sides[a][k] {
                    bail!(
                        "{}: the lid side '{}' must be one of the wall `sides`",
                        at(Some("walls"), "lid"),
                        l.side
                    );
                }
                finite(&l.velocity, Some("walls"), "lid")?;
                if l.velocity[a] != 0.0 {
                    bail!(
                        "{}: a lid moves along its side: its velocity on axis {a} must be 0",
                        at(Some("walls"), "lid")
                    );
                }
                lid = Some((a, k, vec2(l.velocity)));
            }
        }
        if file.fluid.is_empty() {
            bail!(
                "{}: no [[fluid]] block: the scene needs fluid",
                path.display()
            );
        }
        let mut blocks = Vec::new();
        for (k, b) in file.fluid.iter().enumerate() {
            let which = format!("{}: [[fluid]] block {}", path.display(), k + 1);
            let need = |v: Option<[f64; 2]>, key: &str| -> Result<Vector<2>> {
                let v = v.with_context(|| format!("{which} (shape {}) needs `{key}`", b.shape))?;
                if v.iter().any(|x| !x.is_finite()) {
                    bail!("{which}: `{key}` must be finite numbers, got {v:?}");
                }
                Ok(vec2(v))
            };
            let region = match b.shape.as_str() {
                "box" => {
                    let (l, h) = (need(b.min, "min")?, need(b.max, "max")?);
                    if !(h[0] > l[0] && h[1] > l[1]) {
                        bail!("{which}: `max` must be above `min` on both axes");
                    }
                    Region::Box(l, h)
                }
                "circle" => {
                    let c = need(b.centre, "centre")?;
                    let r = b
                        .radius
                        .with_context(|| format!("{which} (shape circle) needs `radius`"))?;
                    if !(r > 0.0 && r.is_finite()) {
                        bail!("{which}: `radius` must be a positive number, got {r}");
                    }
                    Region::Circle(c, r)
                }
                "polygon" => {
                    let p = b
                        .points
                        .as_ref()
                        .with_context(|| format!("{which} (shape polygon) needs `points`"))?;
                    if p.len() < 3 || p.iter().flatten().any(|x| !x.is_finite()) {
                        bail!("{which}: `points` must be at least three finite points");
                    }
                    Region::Polygon(p.iter().map(|q| vec2(*q)).collect())
                }
                other => bail!("{which}: unknown shape '{other}' (expected box, circle, polygon)"),
            };
            let (blo, bhi) = region.bounds();
            let tol = 1e-9 * file.dx;
            if (0..2).any(|a| blo[a] < lo[a] - tol || bhi[a] > hi[a] + tol) {
                bail!(
                    "{which}: the fluid reaches outside the domain [{:?}, {:?}] (its bounds: [{:?}, {:?}])",
                    d.min,
                    d.max,
                    [blo[0], blo[1]],
                    [bhi[0], bhi[1]]
                );
            }
            let velocity = b.velocity.map(vec2).unwrap_or_else(Vector::zeros);
            if velocity.iter().any(|x| !x.is_finite()) {
                bail!("{which}: `velocity` must be finite");
            }
            let pressure = match &b.pressure {
                None => Pressure::Constant(0.0),
                Some(toml::Value::String(s)) if s == "hydrostatic" => {
                    if file.gravity.is_none() {
                        bail!("{which}: a hydrostatic pressure needs `gravity`");
                    }
                    Pressure::Hydrostatic
                }
                Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                    Some(p) if p.is_finite() => Pressure::Constant(p),
                    _ => bail!(
                        "{which}: `pressure` must be a number (Pa) or \"hydrostatic\", got {v}"
                    ),
                },
            };
            blocks.push((region, velocity, pressure));
        }
        let mut obstacles = Vec::new();
        for (k, o) in file.obstacle.iter().enumerate() {
            let which = format!("{}: [[obstacle]] {}", path.display(), k + 1);
            if o.points.len() < 3 || o.points.iter().flatten().any(|x| !x.is_finite()) {
                bail!("{which}: `points` must be at least three finite points");
            }
            let region = Region::Polygon(o.points.iter().map(|q| vec2(*q)).collect());
            let (olo, ohi) = region.bounds();
            if (0..2).any(|a| olo[a] < lo[a] || ohi[a] > hi[a]) {
                bail!(
                    "{which}: the obstacle reaches outside the domain [{:?}, {:?}]",
                    d.min,
                    d.max
                );
            }
            obstacles.push(region);
        }
        let mut probes = Vec::new();
        for p in &file.probe {
            let x = vec2(p.at);
            if !(0..2).all(|a| x[a] >= lo[a] && x[a] <= hi[a]) {
                bail!(
                    "{}: [[probe]] '{}' at {:?} lies outside the domain [{:?}, {:?}]",
                    path.display(),
                    p.name,
                    p.at,
                    d.min,
                    d.max
                );
            }
            probes.push((p.name.clone(), x));
        }
        // Estimated before anything of the scene's size is allocated.
        let cells =
            ((hi[0] - lo[0]) / file.dx + 2.0 * 5.0) * ((hi[1] - lo[1]) / file.dx + 2.0 * 5.0);
        if let Some(avail) = crate::machine::available_memory() {
            let need = cells * BYTES_PER_PARTICLE;
            if need > avail {
                bail!(
                    "{}: the scene is too large for this machine: up to {cells:.2e} particles, about {:.3} GB at {BYTES_PER_PARTICLE} bytes a particle, with {:.3} GB available; use a larger dx",
                    at(None, "dx"),
                    need / 1e9,
                    avail / 1e9
                );
            }
        }
        let info: &'static CaseInfo = Box::leak(Box::new(CaseInfo {
            name: Box::leak(file.name.clone().into_boxed_str()),
            summary: "a user scene",
            resolution: "fixed by the scene's dx",
            default_resolution: 1,
            params: &[],
            metrics: &[],
        }));
        Ok(Self {
            path: path.to_path_buf(),
            info,
            file,
            text: text.to_string(),
            blocks,
            sides,
            lid,
            slip,
            probes,
            obstacles,
        })
    }

    /// The one region of `regions` that holds `x`, if any; two that hold it overlap, an
    /// error that names them (`what`: `[[fluid]] blocks`, `[[obstacle]]`).
    fn holder(&self, regions: &[Region], x: &Vector<2>, what: &str) -> Result<Option<usize>> {
        let mut inside = (0..regions.len()).filter(|&k| regions[k].contains(x));
        match (inside.next(), inside.next()) {
            (Some(a), Some(b)) => bail!(
                "{}: {what} {} and {} overlap (both hold the point {:?})",
                self.path.display(),
                a + 1,
                b + 1,
                [x[0], x[1]]
            ),
            (k, _) => Ok(k),
        }
    }

    /// Wall particles of the obstacles: the lattice points inside each polygon within the
    /// wall thickness of its edge, with the normal towards the nearest edge point (out of
    /// the obstacle, into the fluid).
    fn obstacle_walls(&self, walls: &mut ParticleSet<2>) -> Result<()> {
        if self.obstacles.is_empty() {
            return Ok(());
        }
        let f = &self.file;
        let (lo, hi) = (vec2(f.domain.min), vec2(f.domain.max));
        let thickness = wall_layers(f.dx) as f64 * f.dx;
        let k = match walls.vectors.iter().position(|(n, _)| n == WALL_NORMAL) {
            Some(k) => k,
            None => walls.add_vector(WALL_NORMAL),
        };
        let mut placed = 0usize;
        for x in lattice_box(lo, hi, f.dx) {
            let Some(j) = self.holder(&self.obstacles, &x, "[[obstacle]]")? else {
                continue;
            };
            let Region::Polygon(p) = &self.obstacles[j] else {
                unreachable!("obstacles are polygons")
            };
            let nearest = (0..p.len())
                .map(|e| {
                    let (a, b) = (p[e], p[(e + 1) % p.len()]);
                    let ab = b - a;
                    let t = ((x - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                    a + ab * t
                })
                .min_by(|q, r| (q - x).norm().total_cmp(&(r - x).norm()))
                .expect("a polygon has edges");
            let gap = (nearest - x).norm();
            if gap > thickness {
                continue;
            }
            walls.push(x, Vector::zeros(), f.rho0, 0.0, f.rho0 * f.dx * f.dx);
            let normal = if gap > 0.0 {
                (nearest - x) / gap
            } else {
                Vector::zeros()
            };
            let last = walls.len() - 1;
            walls.vectors[k].1[last] = normal;
            placed += 1;
        }
        if placed == 0 {
            bail!(
                "{}: the obstacles hold no lattice point of spacing dx = {}: make them larger or dx smaller",
                self.path.display(),
                f.dx
            );
        }
        Ok(())
    }

    /// The snapshot interval the file asks for.
    pub fn output_every(&self) -> Option<f64> {
        self.file.output_every
    }

    /// The file's text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The fluid lattice: the domain's cell-centred lattice points inside a block, each
    /// with its block.
    fn fluid(&self) -> Result<ParticleSet<2>> {
        let f = &self.file;
        let (lo, hi) = (vec2(f.domain.min), vec2(f.domain.max));
        let g = f.gravity.map(vec2);
        let regions: Vec<Region> = self.blocks.iter().map(|b| b.0.clone()).collect();
        let mut taken: Vec<Vec<Vector<2>>> = vec![Vec::new(); self.blocks.len()];
        let mut set = ParticleSet::new();
        for x in lattice_box(lo, hi, f.dx) {
            if self.obstacles.iter().any(|o| o.contains(&x)) {
                // An obstacle displaces the fluid of the blocks it stands in.
                continue;
            }
            if let Some(k) = self.holder(&regions, &x, "[[fluid]] blocks")? {
                taken[k].push(x);
            }
        }
        if taken.iter().all(Vec::is_empty) {
            bail!(
                "{}: the [[fluid]] blocks hold no lattice point of spacing dx = {}: make them larger or dx smaller",
                self.path.display(),
                f.dx
            );
        }
        for ((region, v, p), pts) in self.blocks.iter().zip(&taken) {
            let pressure: Box<dyn Fn(&Vector<2>) -> f64> = match (*p, g) {
                (Pressure::Constant(p), _) => Box::new(move |_| p),
                (Pressure::Hydrostatic, Some(g)) => {
                    let up = -g / g.norm();
                    let (blo, bhi) = region.bounds();
                    // The block's surface: its highest point along `up`, half a spacing
                    // above the last lattice row (for a box).
                    let top = [
                        blo,
                        bhi,
                        Vector::<2>::new(blo[0], bhi[1]),
                        Vector::<2>::new(bhi[0], blo[1]),
                    ]
                    .iter()
                    .map(|c| up.dot(c))
                    .fold(f64::NEG_INFINITY, f64::max);
                    let (rho0, g) = (f.rho0, g.norm());
                    Box::new(move |x| rho0 * g * (top - up.dot(x)).max(0.0))
                }
                (Pressure::Hydrostatic, None) => unreachable!("checked in parse"),
            };
            let block = fluid_from_positions(pts, f.dx, f.rho0, |_| *v, pressure);
            for i in 0..block.len() {
                set.push(block.x[i], block.v[i], block.rho[i], block.p[i], block.m[i]);
            }
        }
        Ok(set)
    }
}

/// A scene of box-shaped fluid in a box: what `bench-suite scene --from-case` writes for the
/// built-in cases that are such a scene. Every number is written in full (round-trip), so
/// that the file builds the case's scene exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxScene {
    /// Scene name.
    pub name: String,
    /// Spacing.
    pub dx: f64,
    /// End time.
    pub t_end: f64,
    /// Reference density.
    pub rho0: f64,
    /// Sound speed.
    pub c0: f64,
    /// Reference speed.
    pub u_ref: f64,
    /// Gravity.
    pub gravity: Option<[f64; 2]>,
    /// Kinematic viscosity.
    pub viscosity: Option<f64>,
    /// Background pressure.
    pub background_pressure: f64,
    /// Domain box.
    pub min: [f64; 2],
    /// Domain box.
    pub max: [f64; 2],
    /// Periodic axes.
    pub periodic: [bool; 2],
    /// Wall sides (left, right, bottom, top).
    pub sides: Vec<&'static str>,
    /// Free-slip walls.
    pub free_slip: bool,
    /// A lid: its side and velocity.
    pub lid: Option<(&'static str, [f64; 2])>,
    /// The fluid box, its velocity and its pressure (`None`: hydrostatic).
    pub fluid: ([f64; 2], [f64; 2], [f64; 2], Option<f64>),
}

/// The walls, the lid and the fluid of a [`BoxScene`]: what a case states beyond the built
/// scene's constants.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxLayout {
    /// Domain box.
    pub min: [f64; 2],
    /// Domain box.
    pub max: [f64; 2],
    /// Wall sides.
    pub sides: Vec<&'static str>,
    /// A lid: its side and velocity.
    pub lid: Option<(&'static str, [f64; 2])>,
    /// The fluid box, its velocity and its pressure (`None`: hydrostatic).
    pub fluid: ([f64; 2], [f64; 2], [f64; 2], Option<f64>),
}

/// A case's [`Case::scene_file`]: `None` with a jittered lattice (a scene file cannot state
/// it), else the file of the case's scene at `resolution` laid out by `layout` (which reads
/// the case's derived values, e.g. its tank size).
pub fn export_case(
    case: &dyn Case<2>,
    params: &Params,
    resolution: usize,
    layout: impl FnOnce(&Setup<2>) -> Result<BoxLayout>,
) -> Option<Result<String>> {
    if super::perturb(params).is_ok_and(|p| p > 0.0) {
        return None;
    }
    let made = || -> Result<String> {
        let setup = case.setup(params, resolution)?;
        let l = layout(&setup)?;
        let s = &setup.scene;
        let name = case.info().name;
        let file = BoxScene {
            name: format!("{name}-{resolution}"),
            dx: s.dx,
            t_end: s.t_end,
            rho0: s.rho0,
            c0: s.c0,
            u_ref: s.u_ref,
            gravity: s.physics.gravity.map(|g| [g[0], g[1]]),
            viscosity: s.physics.viscosity,
            background_pressure: s.background_pressure,
            min: l.min,
            max: l.max,
            periodic: [s.physics.periodic[0], s.physics.periodic[1]],
            sides: l.sides,
            free_slip: s.physics.wall_slip == WallSlip::FreeSlip,
            lid: l.lid,
            fluid: l.fluid,
        };
        Ok(file.text(&format!(
            "The built-in case {name} at resolution {resolution}"
        )))
    };
    Some(made())
}

/// A derived value of a case's setup, by name.
pub fn derived(setup: &Setup<2>, key: &str) -> Result<f64> {
    setup
        .derived
        .get(key)
        .and_then(|v| v.as_f64())
        .with_context(|| format!("the case derives no '{key}'"))
}

impl BoxScene {
    /// The scene file.
    pub fn text(&self, source: &str) -> String {
        let v = |a: [f64; 2]| format!("[{:?}, {:?}]", a[0], a[1]);
        let mut t = format!(
            "# {source}, exported by `bench-suite scene --from-case`.\nname = \"{}\"\ndx = {:?}\nt_end = {:?}\nrho0 = {:?}\nc0 = {:?}\nu_ref = {:?}\n",
            self.name, self.dx, self.t_end, self.rho0, self.c0, self.u_ref
        );
        if let Some(g) = self.gravity {
            t += &format!("gravity = {}\n", v(g));
        }
        if let Some(nu) = self.viscosity {
            t += &format!("viscosity = {nu:?}\n");
        }
        t += &format!("background_pressure = {:?}\n", self.background_pressure);
        t += &format!(
            "\n[domain]\nmin = {}\nmax = {}\nperiodic = [{}, {}]\n",
            v(self.min),
            v(self.max),
            self.periodic[0],
            self.periodic[1]
        );
        if !self.sides.is_empty() {
            let sides: Vec<String> = self.sides.iter().map(|s| format!("\"{s}\"")).collect();
            t += &format!(
                "\n[walls]\nsides = [{}]\nslip = \"{}\"\n",
                sides.join(", "),
                if self.free_slip {
                    "free-slip"
                } else {
                    "no-slip"
                }
            );
            if let Some((side, u)) = self.lid {
                t += &format!("lid = {{ side = \"{side}\", velocity = {} }}\n", v(u));
            }
        }
        let (lo, hi, u, p) = self.fluid;
        t += &format!(
            "\n[[fluid]]\nshape = \"box\"\nmin = {}\nmax = {}\nvelocity = {}\npressure = {}\n",
            v(lo),
            v(hi),
            v(u),
            p.map_or("\"hydrostatic\"".to_string(), |p| format!("{p:?}"))
        );
        t
    }
}

impl Case<2> for UserScene {
    fn info(&self) -> &'static CaseInfo {
        self.info
    }

    fn unsupported(&self, variant: &str) -> Option<&'static str> {
        (variant == "fvpm" && !self.obstacles.is_empty())
            .then_some("fvpm's walls are the faces of the domain box: it cannot hold an obstacle")
    }

    fn setup(&self, _params: &Params, _resolution: usize) -> Result<Setup<2>> {
        let f = &self.file;
        let (lo, hi) = (vec2(f.domain.min), vec2(f.domain.max));
        let fluid = self.fluid()?;
        let has_walls = self.sides.iter().flatten().any(|&s| s) || !self.obstacles.is_empty();
        let mut walls = if self.sides.iter().flatten().any(|&s| s) {
            let lid = self.lid;
            box_walls(lo, hi, f.dx, f.rho0, self.sides, |x| match lid {
                Some((a, k, v)) if (k == 1 && x[a] > hi[a]) || (k == 0 && x[a] < lo[a]) => v,
                _ => Vector::zeros(),
            })
        } else {
            ParticleSet::new()
        };
        self.obstacle_walls(&mut walls)?;
        let ext = wall_layers(f.dx) as f64 * f.dx;
        let mut domain_min = lo;
        let mut domain_max = hi;
        for a in 0..2 {
            if self.sides[a][0] {
                domain_min[a] -= ext;
            }
            if self.sides[a][1] {
                domain_max[a] += ext;
            }
        }
        let gravity = f.gravity.map(vec2).filter(|g| g.norm() > 0.0);
        let u_ref = match (f.u_ref, gravity) {
            (Some(u), _) => u,
            (None, Some(g)) => {
                let tallest = self
                    .blocks
                    .iter()
                    .map(|(r, _, _)| {
                        let (blo, bhi) = r.bounds();
                        let up = -g / g.norm();
                        up.dot(&bhi).max(up.dot(&blo)) - up.dot(&bhi).min(up.dot(&blo))
                    })
                    .fold(0.0, f64::max);
                (2.0 * g.norm() * tallest).sqrt()
            }
            (None, None) => fluid.max_speed(),
        };
        let lid_speed = self.lid.map_or(0.0, |(_, _, v)| v.norm());
        let u_ref = u_ref.max(lid_speed);
        if (u_ref.is_nan() || u_ref <= 0.0) && f.c0.is_none() {
            bail!(
                "{}: the scene has no motion scale (no gravity, no initial velocity, no lid): give `u_ref` or `c0`",
                self.path.display()
            );
        }
        let c0 =
            f.c0.unwrap_or(f.c0_factor.unwrap_or(DEFAULT_C0_FACTOR) * u_ref);
        let fills = fluid.len() == lattice_box(lo, hi, f.dx).len();
        let periodic = f.domain.periodic.unwrap_or([false, false]);
        let scene = Scene {
            name: self.info.name.to_string(),
            domain_min,
            domain_max,
            dx: f.dx,
            rho0: f.rho0,
            c0,
            background_pressure: f.background_pressure.unwrap_or(0.0),
            u_ref,
            physics: Physics {
                gravity,
                viscosity: f.viscosity.filter(|&nu| nu > 0.0),
                walls: has_walls,
                wall_slip: self.slip,
                free_surface: f.free_surface.unwrap_or(!fills),
                periodic,
                // A side with no wall on an axis that is not periodic is open: what leaves
                // there is removed and counted.
                outflow: [0, 1].map(|a| [0, 1].map(|k| !self.sides[a][k] && !periodic[a])),
                ..Default::default()
            },
            fluid,
            walls,
            t_end: f.t_end,
        };
        let derived = BTreeMap::from([
            (
                "scene_file".to_string(),
                self.path.display().to_string().into(),
            ),
            ("c0".to_string(), super::json(c0)),
            ("u_ref".to_string(), super::json(u_ref)),
            ("dx".to_string(), super::json(f.dx)),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(ProbeObserver {
                probes: self.probes.clone(),
                rows: Vec::new(),
            }),
        })
    }
}

/// Records each probe's pressure and velocity (Shepard-normalised) over time.
struct ProbeObserver {
    probes: Vec<(String, Vector<2>)>,
    rows: Vec<Vec<f64>>,
}

impl Observer<2> for ProbeObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<2>) {
        if self.probes.is_empty() {
            return;
        }
        let mut row = vec![solver.time()];
        for (_, x) in &self.probes {
            match solver.probe(x) {
                Some(p) => row.extend([p.p, p.v[0], p.v[1]]),
                None => row.extend([f64::NAN; 3]),
            }
        }
        self.rows.push(row);
    }

    fn finish(&mut self, _solver: Option<&dyn Solver<2>>) -> Outcome {
        let mut curves = Vec::new();
        if !self.probes.is_empty() {
            let mut header = vec!["t".to_string()];
            for (n, _) in &self.probes {
                header.extend([format!("{n}_p"), format!("{n}_u"), format!("{n}_v")]);
            }
            let header: &'static [&'static str] = Box::leak(
                header
                    .into_iter()
                    .map(|h| &*Box::leak(h.into_boxed_str()))
                    .collect::<Vec<&'static str>>()
                    .into_boxed_slice(),
            );
            curves.push(Curve {
                file: "probes.csv",
                header,
                rows: std::mem::take(&mut self.rows),
            });
        }
        Outcome {
            metrics: BTreeMap::new(),
            curves,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<UserScene> {
        UserScene::parse(text, Path::new("s.toml"))
    }

    fn err(text: &str) -> String {
        format!(
            "{:#}",
            parse(text)
                .and_then(|s| s.setup(&Params::new("x", &[], &[]).unwrap(), 1).map(|_| s))
                .unwrap_err()
        )
    }

    #[test]
    fn the_example_builds_a_dam_break_with_hydrostatic_pressure() {
        let s = parse(EXAMPLE).unwrap();
        let setup = s.setup(&Params::new("x", &[], &[]).unwrap(), 1).unwrap();
        let sc = &setup.scene;
        sc.validate().unwrap();
        assert_eq!(sc.fluid.len(), 15 * 30);
        assert!(sc.physics.walls && sc.physics.free_surface && sc.physics.gravity.is_some());
        let u = (2.0 * 9.81 * 0.3f64).sqrt();
        assert!((sc.u_ref - u).abs() < 1e-12 && (sc.c0 - 10.0 * u).abs() < 1e-12);
        for i in 0..sc.fluid.len() {
            let p = 1000.0 * 9.81 * (0.3 - sc.fluid.x[i][1]);
            assert!((sc.fluid.p[i] - p).abs() < 1e-9, "{} {p}", sc.fluid.p[i]);
        }
        // Open top: the domain ends at the box there; walls outside the three others.
        assert_eq!(sc.domain_max[1], 0.4);
        assert!(sc.domain_min[0] < 0.0 && sc.domain_max[0] > 0.6 && sc.domain_min[1] < 0.0);
        assert_eq!(s.output_every(), Some(0.05));
    }

    #[test]
    fn shapes_fill_their_lattice_points() {
        let base = "name = \"s\"\ndx = 0.1\nt_end = 1\nrho0 = 1\nu_ref = 1\n[domain]\nmin = [0, 0]\nmax = [2, 2]\n";
        let circle =
            format!("{base}[[fluid]]\nshape = \"circle\"\ncentre = [1, 1]\nradius = 0.5\n");
        let s = parse(&circle).unwrap();
        let n = s.fluid().unwrap().len();
        // pi r^2 / dx^2 = 78.5 lattice points, up to the boundary cells.
        assert!((70..=90).contains(&n), "{n}");
        let tri =
            format!("{base}[[fluid]]\nshape = \"polygon\"\npoints = [[0, 0], [2, 0], [0, 2]]\n");
        let n = parse(&tri).unwrap().fluid().unwrap().len();
        // Half of the 400 points, less the diagonal's.
        assert!((180..=210).contains(&n), "{n}");
    }

    #[test]
    fn an_obstacle_carves_the_fluid_and_stands_as_walls_with_outward_normals() {
        let text = EXAMPLE.replace(
            "# [[obstacle]]           # a solid polygon inside the domain (wall particles; not with fvpm)\n# points = [[0.4, 0.0], [0.45, 0.0], [0.45, 0.06], [0.4, 0.06]]",
            "[[obstacle]]\npoints = [[0.05, 0.0], [0.1, 0.0], [0.1, 0.05], [0.05, 0.05]]",
        );
        assert_ne!(text, EXAMPLE, "the example shows an obstacle");
        let s = parse(&text).unwrap();
        assert!(s.unsupported("fvpm").is_some() && s.unsupported("wcsph").is_none());
        let sc = s
            .setup(&Params::new("x", &[], &[]).unwrap(), 1)
            .unwrap()
            .scene;
        // 5 x 5 of the column's 15 x 30 points are the obstacle's.
        assert_eq!(sc.fluid.len(), 15 * 30 - 25);
        let normals = sc.walls.vector(WALL_NORMAL).unwrap();
        let mut in_obstacle = 0;
        for (x, n) in sc.walls.x.iter().zip(normals) {
            if x[0] > 0.05 && x[0] < 0.1 && x[1] > 0.0 && x[1] < 0.05 {
                in_obstacle += 1;
                assert!((n.norm() - 1.0).abs() < 1e-12, "{x:?} {n:?}");
                // Out of the obstacle: away from its centre.
                let c = Vector::<2>::new(0.075, 0.025);
                assert!(n.dot(&(x - c)) >= 0.0, "{x:?} {n:?}");
            }
        }
        assert_eq!(
            in_obstacle, 25,
            "a 5 x 5 obstacle is thinner than the wall layers: all of it"
        );
        let two = text.replace(
            "[[obstacle]]",
            "[[obstacle]]\npoints = [[0.06, 0.0], [0.09, 0.0], [0.09, 0.03]]\n[[obstacle]]",
        );
        assert!(
            err(&two).contains("[[obstacle]] 1 and 2 overlap"),
            "{}",
            err(&two)
        );
        let out = text.replace("[0.1, 0.05], [0.05, 0.05]]", "[0.1, 0.5], [0.05, 0.05]]");
        assert!(
            err(&out).contains("the obstacle reaches outside the domain"),
            "{}",
            err(&out)
        );
    }

    #[test]
    fn bad_scenes_are_refused_naming_file_line_and_key() {
        let with = |from: &str, to: &str| EXAMPLE.replacen(from, to, 1);
        let e = err(&with("dx = 0.01", "dxx = 0.01"));
        assert!(
            e.contains("s.toml") && e.contains("unknown field `dxx`") && e.contains("line 4"),
            "{e}"
        );
        let e = err(&with("dx = 0.01", "dx = -0.01"));
        assert!(
            e.contains("s.toml:4: `dx` must be a positive number, got -0.01"),
            "{e}"
        );
        let e = err(&with("t_end = 0.5", "t_end = \"soon\""));
        assert!(e.contains("line 5") && e.contains("t_end"), "{e}");
        let e = err(&with("rho0 = 1000.0", "rho0 = 0.0"));
        assert!(
            e.contains("s.toml:6: `rho0` must be a positive number"),
            "{e}"
        );
        let e = err(&with("rho0 = 1000.0", "# no rho0"));
        assert!(e.contains("missing field `rho0`"), "{e}");
        let e = err(&with("max = [0.15, 0.3]", "max = [0.15, 0.5]"));
        assert!(
            e.contains("[[fluid]] block 1: the fluid reaches outside the domain"),
            "{e}"
        );
        let e = err(&with("at = [0.59, 0.02]", "at = [0.59, -0.5]"));
        assert!(
            e.contains("[[probe]] 'wall'") && e.contains("outside the domain"),
            "{e}"
        );
        let e = err(&with(
            "sides = [\"left\", \"right\", \"bottom\"]",
            "sides = [\"left\", \"up\"]",
        ));
        assert!(e.contains("unknown side 'up'"), "{e}");
        let e = err(&with(
            "periodic = [false, false]",
            "periodic = [true, false]",
        ));
        assert!(
            e.contains("a wall on side 'left' of a periodic axis"),
            "{e}"
        );
        let no_fluid = EXAMPLE.split("[[fluid]]").next().unwrap().to_string();
        assert!(
            err(&no_fluid).contains("no [[fluid]] block"),
            "{}",
            err(&no_fluid)
        );
        let two =
            format!("{EXAMPLE}\n[[fluid]]\nshape = \"box\"\nmin = [0.1, 0.1]\nmax = [0.2, 0.2]\n");
        let e = err(&two);
        assert!(e.contains("blocks 1 and 2 overlap"), "{e}");
        let e = err(&with("shape = \"box\"", "shape = \"star\""));
        assert!(e.contains("unknown shape 'star'"), "{e}");
        let e = err(&with("pressure = \"hydrostatic\"", "pressure = [1]"));
        assert!(e.contains("`pressure` must be a number"), "{e}");
        let e = err(&with("dx = 0.01", "dx = 1e-7"));
        assert!(e.contains("too large for this machine"), "{e}");
    }
}
