//! A user's own scene from a TOML file (`bench-suite run --scene FILE.toml`), 2D or 3D
//! (`dim = 2`, the default, or `dim = 3`): the domain box, periodic axes, fluid blocks (box,
//! circle or sphere, and in 2D polygon) with their initial velocity and pressure (a constant or
//! hydrostatic), walls on the box sides (one may be a moving lid), obstacles (boxes, and in 2D
//! polygons), gravity, viscosity, rho0, c0 (or its factor of the reference speed), dx, t_end,
//! the snapshot interval, and the instruments whose series a run writes: probes inside the
//! fluid (`probes.csv`), wall pressure sensors (`wall_pressure.csv`) and height gauges
//! (`heights.csv`). `bench-suite scene --example` prints a commented example
//! (`scenes/example.toml`; `scenes/dam-break-3d.toml` is a 3D one).
//!
//! The last axis is up (y in 2D, z in 3D). The sides of the domain box: `left` and `right`
//! (x), in 3D `front` and `back` (y, front the lower), and `bottom` and `top` (the last axis).
//!
//! Every problem is found before the run: unknown, missing or mistyped keys (the TOML
//! reader names the line and the key), vectors of the wrong length for `dim`, impossible
//! values (zero or negative dx, density, t_end, ...), fluid outside the domain, fluid blocks
//! that overlap each other, walls on a periodic axis, no fluid, a probe, sensor or gauge
//! outside the domain, a polygon in 3D, a scene too large for the machine. Each message names
//! the file, the line and the key, and says what is expected.
//!
//! The code is written once for any dimension `D` ([`UserScene<D>`]); [`SceneFile`] reads the
//! file's `dim` and holds the scene of that dimension. Modules: `file` (the TOML layout and
//! where a key stands), `check` (the checks), `region` (shapes), `fill` (the particles of
//! blocks and obstacles), `reference_speed` (the default `u_ref`), `observer` (the
//! instruments' series), `export` (a built-in case as a scene file).

mod check;
mod export;
mod file;
mod fill;
mod observer;
mod reference_speed;
mod region;
mod thin;

pub use export::{derived, export_case, ExportBlock, ExportedScene, SceneLayout};
pub use reference_speed::{ReferenceSpeed, SpeedSource};

use super::{box_walls, wall_layers, Case, CaseInfo, Setup};
use crate::params::Params;
use anyhow::{bail, Context, Result};
use file::{File, Source};
use observer::{Instruments, SceneObserver};
use reference_speed::{reference_speed, BlockMotion};
use region::Region;
use sph_core::boundary::WallSlip;
use sph_core::geometry::{lattice_box, WallSides};
use sph_core::{ParticleSet, Physics, Scene, Vector};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The commented example scene (2D).
pub const EXAMPLE: &str = include_str!("../../../scenes/example.toml");

/// A 3D example: a small dam break onto a box (`scenes/dam-break-3d.toml`).
pub const EXAMPLE_3D: &str = include_str!("../../../scenes/dam-break-3d.toml");

/// The sound speed is this factor times the reference speed when the file gives neither
/// `c0` nor `c0_factor` (CASES.md: c0 >= 10 U_max).
pub const DEFAULT_C0_FACTOR: f64 = 10.0;

/// Memory a particle takes at most ([`crate::run`] measures 0.94 to 1.63 kB).
const BYTES_PER_PARTICLE: f64 = 2048.0;

/// The most records of the instruments a file may ask for (`samples`).
const MAX_SAMPLES: usize = 1_000_000;

/// The side names of a box in `D` dimensions, each with its axis and 0 (lower) or 1 (upper).
fn side_names<const D: usize>() -> &'static [(&'static str, usize, usize)] {
    match D {
        2 => &[
            ("left", 0, 0),
            ("right", 0, 1),
            ("bottom", 1, 0),
            ("top", 1, 1),
        ],
        3 => &[
            ("left", 0, 0),
            ("right", 0, 1),
            ("front", 1, 0),
            ("back", 1, 1),
            ("bottom", 2, 0),
            ("top", 2, 1),
        ],
        _ => &[],
    }
}

/// The initial pressure of a block.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Pressure {
    Constant(f64),
    Hydrostatic,
}

/// Which lattice a block is filled from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Lattice {
    /// The domain's cell-centred lattice (points `min + (i + 1/2) dx` from the domain's
    /// lower corner) inside the block: blocks side by side fill one lattice.
    Domain,
    /// The box's own cell-centred lattice, from its lower corner (as the built-in cases fill
    /// their columns).
    Block,
}

/// A fluid block: its region, initial velocity and pressure, and lattice.
#[derive(Clone, Debug, PartialEq)]
struct FluidBlock<const D: usize> {
    region: Region<D>,
    velocity: Vector<D>,
    pressure: Pressure,
    lattice: Lattice,
}

/// The file's numbers and switches.
#[derive(Clone, Debug, PartialEq)]
struct Settings<const D: usize> {
    dx: f64,
    t_end: f64,
    rho0: f64,
    c0: Option<f64>,
    c0_factor: Option<f64>,
    u_ref: Option<f64>,
    gravity: Option<Vector<D>>,
    viscosity: Option<f64>,
    background_pressure: Option<f64>,
    output_every: Option<f64>,
    free_surface: Option<bool>,
    samples: usize,
}

/// A scene file of `D` dimensions read and checked, ready to build.
#[derive(Debug)]
pub struct UserScene<const D: usize> {
    /// Where it was read from.
    pub path: PathBuf,
    info: &'static CaseInfo,
    text: String,
    settings: Settings<D>,
    /// The domain box (the fluid's; walls stand outside it).
    lo: Vector<D>,
    hi: Vector<D>,
    periodic: [bool; D],
    blocks: Vec<FluidBlock<D>>,
    sides: WallSides<D>,
    lid: Option<(usize, usize, Vector<D>)>,
    slip: WallSlip,
    instruments: Instruments<D>,
    obstacles: Vec<Region<D>>,
}

/// A scene file of either dimension, as its `dim` says.
#[derive(Debug)]
pub enum SceneFile {
    /// `dim = 2` (the default).
    Two(UserScene<2>),
    /// `dim = 3`.
    Three(UserScene<3>),
}

/// Reads a scene file's TOML (its `dim` and keys, not yet checked).
fn read<'a>(text: &'a str, path: &'a Path) -> Result<(File, Source<'a>)> {
    let file: File = toml::from_str(text).map_err(|e| {
        anyhow::anyhow!(
            "{}: {}",
            path.display(),
            e.to_string().trim_end().replace('\n', "\n  ")
        )
    })?;
    Ok((file, Source { path, text }))
}

/// The text of a scene file.
fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path)
        .with_context(|| format!("reading the scene file {}", path.display()))
}

impl SceneFile {
    /// Reads and checks a scene file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::parse(&read_text(path)?, path)
    }

    /// Checks a scene file's text (`path` names it in messages).
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let (file, src) = read(text, path)?;
        match file.dim.unwrap_or(2) {
            2 => Ok(Self::Two(UserScene::from_file(file, src)?)),
            3 => Ok(Self::Three(UserScene::from_file(file, src)?)),
            d => bail!("{} must be 2 or 3, got {d}", src.at(None, "dim")),
        }
    }

    /// Its dimension.
    pub fn dim(&self) -> usize {
        match self {
            Self::Two(_) => 2,
            Self::Three(_) => 3,
        }
    }

    /// Its name and description.
    pub fn info(&self) -> &'static CaseInfo {
        match self {
            Self::Two(s) => s.info,
            Self::Three(s) => s.info,
        }
    }

    /// Why `variant` cannot run it, if it cannot.
    pub fn unsupported(&self, variant: &str) -> Option<&'static str> {
        match self {
            Self::Two(s) => s.unsupported(variant),
            Self::Three(s) => s.unsupported(variant),
        }
    }

    /// The snapshot interval the file asks for.
    pub fn output_every(&self) -> Option<f64> {
        match self {
            Self::Two(s) => s.output_every(),
            Self::Three(s) => s.output_every(),
        }
    }
}

impl<const D: usize> UserScene<D> {
    /// Reads and checks a scene file of `D` dimensions.
    pub fn load(path: &Path) -> Result<Self> {
        Self::parse(&read_text(path)?, path)
    }

    /// Checks a scene file's text of `D` dimensions (`path` names it in messages); a file of
    /// another `dim` is an error.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let (file, src) = read(text, path)?;
        let dim = file.dim.unwrap_or(2);
        if dim != D {
            bail!(
                "{}: the scene is {dim}D where a {D}D scene is expected",
                src.at(None, "dim")
            );
        }
        Self::from_file(file, src)
    }

    /// The snapshot interval the file asks for.
    pub fn output_every(&self) -> Option<f64> {
        self.settings.output_every
    }

    /// The file's text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The default reference speed ([`reference_speed`](mod@reference_speed)) of the blocks
    /// with the particles `counts` holds per block, or the file's.
    fn reference_speed(&self, counts: &[usize]) -> ReferenceSpeed {
        let motions: Vec<BlockMotion<'_, D>> = self
            .blocks
            .iter()
            .zip(counts)
            .map(|(b, &n)| BlockMotion {
                region: &b.region,
                velocity: b.velocity,
                filled: n > 0,
            })
            .collect();
        let lid_speed = self.lid.map_or(0.0, |(_, _, v)| v.norm());
        reference_speed(
            self.settings.u_ref,
            &motions,
            &self.lo,
            &self.hi,
            self.settings.gravity,
            lid_speed,
        )
    }
}

impl<const D: usize> Case<D> for UserScene<D> {
    fn info(&self) -> &'static CaseInfo {
        self.info
    }

    fn unsupported(&self, variant: &str) -> Option<&'static str> {
        let boxes = self.obstacles.iter().all(|o| matches!(o, Region::Box(..)));
        (variant == "fvpm" && !boxes).then_some(
            "fvpm's obstacles are axis-aligned boxes: this scene has a polygon or sphere obstacle",
        )
    }

    fn setup(&self, _params: &Params, _resolution: usize) -> Result<Setup<D>> {
        let f = &self.settings;
        let (lo, hi) = (self.lo, self.hi);
        let (fluid, counts) = self.fluid()?;
        let walled = self.sides.iter().flatten().any(|&s| s);
        let has_walls = walled || !self.obstacles.is_empty();
        let mut walls = if walled {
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
        for a in 0..D {
            if self.sides[a][0] {
                domain_min[a] -= ext;
            }
            if self.sides[a][1] {
                domain_max[a] += ext;
            }
        }
        let gravity = f.gravity.filter(|g| g.norm() > 0.0);
        let speed = self.reference_speed(&counts);
        let u_ref = speed.value;
        if (u_ref.is_nan() || u_ref <= 0.0) && f.c0.is_none() {
            bail!(
                "{}: the scene has no motion scale (no gravity, no initial velocity, no lid): give `u_ref` or `c0`",
                self.path.display()
            );
        }
        let c0 =
            f.c0.unwrap_or(f.c0_factor.unwrap_or(DEFAULT_C0_FACTOR) * u_ref);
        let fills = fluid.len() == lattice_box(lo, hi, f.dx).len();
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
                periodic: self.periodic,
                // A side with no wall on an axis that is not periodic is open: what leaves
                // there is removed and counted.
                outflow: std::array::from_fn(|a| {
                    [0, 1].map(|k| !self.sides[a][k] && !self.periodic[a])
                }),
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
            ("u_ref_source".to_string(), speed.to_string().into()),
            ("dx".to_string(), super::json(f.dx)),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(SceneObserver {
                instruments: self.instruments.clone(),
                dx: f.dx,
                samples: f.samples,
                rows: Vec::new(),
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::geometry::WALL_NORMAL;

    fn parse(text: &str) -> Result<UserScene<2>> {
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
        let n = s.fluid().unwrap().0.len();
        // pi r^2 / dx^2 = 78.5 lattice points, up to the boundary cells.
        assert!((70..=90).contains(&n), "{n}");
        let tri =
            format!("{base}[[fluid]]\nshape = \"polygon\"\npoints = [[0, 0], [2, 0], [0, 2]]\n");
        let n = parse(&tri).unwrap().fluid().unwrap().0.len();
        // Half of the 400 points, less the diagonal's.
        assert!((180..=210).contains(&n), "{n}");
    }

    #[test]
    fn an_obstacle_carves_the_fluid_and_stands_as_walls_with_outward_normals() {
        let text = EXAMPLE.replace(
            "# [[obstacle]]           # a solid polygon inside the domain (wall particles; fvpm takes box obstacles only)\n# points = [[0.4, 0.0], [0.45, 0.0], [0.45, 0.06], [0.4, 0.06]]",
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
                // Out of the obstacle: away from its centre (or across it, to round-off, on
                // the middle line over the base, which faces the floor).
                let c = Vector::<2>::new(0.075, 0.025);
                assert!(n.dot(&(x - c)) >= -1e-15, "{x:?} {n:?}");
            }
        }
        assert_eq!(
            in_obstacle, 25,
            "a 5 x 5 obstacle is thinner than the wall layers: all of it"
        );
        let two = text.replacen(
            "[[obstacle]]",
            "[[obstacle]]\npoints = [[0.06, 0.0], [0.09, 0.0], [0.09, 0.03]]\n[[obstacle]]",
            1,
        );
        assert!(
            err(&two).contains("[[obstacle]] 1 and 2 overlap"),
            "{}",
            err(&two)
        );
        // A wedge standing on the floor: its base faces the floor's wall, not the fluid, so
        // no normal of its wall particles points down into the floor, even those right over
        // the base.
        let wedge = text.replace(
            "[[0.05, 0.0], [0.1, 0.0], [0.1, 0.05], [0.05, 0.05]]",
            "[[0.3, 0.0], [0.5, 0.0], [0.4, 0.1]]",
        );
        let sc = parse(&wedge)
            .unwrap()
            .setup(&Params::new("x", &[], &[]).unwrap(), 1)
            .unwrap()
            .scene;
        let normals = sc.walls.vector(WALL_NORMAL).unwrap();
        let mut over_the_base = 0;
        for (x, n) in sc.walls.x.iter().zip(normals) {
            let inside = x[1] > 0.0 && (x[0] - 0.4).abs() < 0.1 - x[1] - 1e-9;
            if inside {
                over_the_base += usize::from(x[1] < 0.01);
                assert!((n.norm() - 1.0).abs() < 1e-12, "{x:?} {n:?}");
                // Along one of the two faces' outward normals, (+-1, 1) / sqrt(2).
                assert!(
                    (n[1] - 0.5f64.sqrt()).abs() < 1e-9
                        && (n[0].abs() - 0.5f64.sqrt()).abs() < 1e-9,
                    "{x:?} {n:?}"
                );
            }
        }
        assert!(over_the_base > 10, "{over_the_base}");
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

    fn parse3(text: &str) -> Result<UserScene<3>> {
        UserScene::parse(text, Path::new("s3.toml"))
    }

    fn err3(text: &str) -> String {
        format!(
            "{:#}",
            parse3(text)
                .and_then(|s| s.setup(&Params::new("x", &[], &[]).unwrap(), 1).map(|_| s))
                .unwrap_err()
        )
    }

    #[test]
    fn the_3d_example_builds_a_tank_a_column_a_box_and_its_instruments() {
        let s = parse3(EXAMPLE_3D).unwrap();
        let setup = s.setup(&Params::new("x", &[], &[]).unwrap(), 1).unwrap();
        let sc = &setup.scene;
        sc.validate().unwrap();
        // The column 0.2 x 0.3 x 0.3 at dx = 0.02: 10 x 15 x 15 points, none in the box.
        assert_eq!(sc.fluid.len(), 10 * 15 * 15);
        assert!(sc.physics.walls && sc.physics.free_surface);
        assert_eq!(sc.physics.gravity, Some(Vector::<3>::new(0.0, 0.0, -9.81)));
        assert_eq!(sc.physics.wall_slip, WallSlip::FreeSlip);
        for (x, p) in sc.fluid.x.iter().zip(&sc.fluid.p) {
            assert!((p - 1000.0 * 9.81 * (0.3 - x[2])).abs() < 1e-9);
        }
        // Walls outside the six sides; the box's 3 x 5 x 4 cells are walls (all within the
        // wall layers), none pointing into the floor it stands on.
        let ext = wall_layers(0.02) as f64 * 0.02;
        assert!((sc.domain_min - Vector::<3>::repeat(-ext)).norm() < 1e-12);
        assert!((sc.domain_max - Vector::<3>::new(0.8, 0.3, 0.5).add_scalar(ext)).norm() < 1e-12);
        let normals = sc.walls.vector(WALL_NORMAL).unwrap();
        let in_box: Vec<usize> = (0..sc.walls.len())
            .filter(|&k| {
                let x = sc.walls.x[k];
                x[0] > 0.5 && x[0] < 0.56 && x[1] > 0.1 && x[1] < 0.2 && x[2] > 0.0 && x[2] < 0.08
            })
            .collect();
        assert_eq!(in_box.len(), 3 * 5 * 4);
        assert!(in_box.iter().all(|&k| normals[k][2] >= 0.0));
        let m = &s.instruments;
        assert_eq!(m.sensors.len(), 2);
        assert_eq!(
            m.sensors[0],
            ("box_low".into(), Vector::<3>::new(0.5, 0.15, 0.02))
        );
        assert_eq!(m.gauges[0].height, 0.5);
        assert_eq!(m.probes.len(), 1);
        assert_eq!(s.settings.samples, 600);
        let source = setup.derived["u_ref_source"].as_str().unwrap();
        assert_eq!(
            source,
            "u_ref = 2.4261 m/s: free fall of fluid block 1 from z = 0.3 m to the floor at z = 0 m"
        );
        // A 3D file is not a 2D scene, and the other way round.
        let e = format!("{:#}", parse(EXAMPLE_3D).unwrap_err());
        assert!(e.contains("s.toml:6: `dim`: the scene is 3D"), "{e}");
        assert!(matches!(
            SceneFile::parse(EXAMPLE_3D, Path::new("x")).unwrap(),
            SceneFile::Three(_)
        ));
        assert_eq!(SceneFile::parse(EXAMPLE, Path::new("x")).unwrap().dim(), 2);
    }

    #[test]
    fn bad_3d_scenes_are_refused_naming_file_line_and_key() {
        let with = |from: &str, to: &str| {
            let t = EXAMPLE_3D.replacen(from, to, 1);
            assert_ne!(t, EXAMPLE_3D, "{from}");
            t
        };
        let e = err3(&with("max = [0.8, 0.3, 0.5]\n", "max = [0.8, 0.3]\n"));
        assert!(
            e.contains("s3.toml:20: `max` must have 3 components") && e.contains("got 2"),
            "{e}"
        );
        let four = SceneFile::parse(&with("dim = 3 ", "dim = 4 "), Path::new("s3.toml"));
        let e = format!("{:#}", four.unwrap_err());
        assert!(e.contains("s3.toml:6: `dim` must be 2 or 3, got 4"), "{e}");
        let e = err3(&with("\"top\"]", "\"up\"]"));
        assert!(
            e.contains("unknown side 'up' (expected left, right, front, back, bottom, top)"),
            "{e}"
        );
        let e = err3(&with(
            "shape = \"box\"\nmin = [0.0, 0.0, 0.0]",
            "shape = \"polygon\"\npoints = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]",
        ));
        assert!(
            e.contains("s3.toml:29: [[fluid]] block 1: `shape`: a polygon is a 2D shape"),
            "{e}"
        );
        let e = err3(&with(
            "shape = \"box\"\nmin = [0.5",
            "points = [[0.5, 0.1, 0.0], [0.6, 0.1, 0.0], [0.5, 0.2, 0.0]]\n# min = [0.5",
        ));
        assert!(
            e.contains("s3.toml:34: [[obstacle]] 1: `shape`: a polygon is a 2D shape"),
            "{e}"
        );
        let e = err3(&with(
            "shape = \"box\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.3, 0.3]",
            "shape = \"circle\"\ncentre = [0.1, 0.1, 0.1]\nradius = 0.05",
        ));
        assert!(e.contains("a 3D scene's round block is a 'sphere'"), "{e}");
        let e = err3(&with(
            "at = [0.5, 0.15, 0.02]",
            "at = [0.5, 0.15, 0.02, 1.0]",
        ));
        assert!(
            e.contains("s3.toml:41: [[sensor]] 'box_low': `at` must have 3 components"),
            "{e}"
        );
        let e = err3(&with("at = [0.5, 0.15, 0.06]", "at = [0.5, 0.15, 0.6]"));
        assert!(
            e.contains("s3.toml:45: [[sensor]] 'box_high': `at`: the wall pressure sensor")
                && e.contains("outside the domain"),
            "{e}"
        );
        let e = err3(&with("height = 0.5 ", "height = -0.5 "));
        assert!(
            e.contains("s3.toml:50: [[gauge]] 'h_mid': `height`: the gauge's line must have a positive length"),
            "{e}"
        );
        let e = err3(&with("name = \"h_mid\"", "name = \"box_low\""));
        assert!(
            e.contains("two probes, sensors or gauges are named 'box_low'"),
            "{e}"
        );
        let e = err3(&with(
            "pressure = \"hydrostatic\"",
            "pressure = \"hydrostatic\"\nlattice = \"own\"",
        ));
        assert!(
            e.contains("s3.toml:33: [[fluid]] block 1: `lattice`: 'own'"),
            "{e}"
        );
        let e = err3(&with("max = [0.56, 0.2, 0.08]", "max = [0.56, 0.2, 0.9]"));
        assert!(
            e.contains("[[obstacle]] 1: the obstacle reaches outside the domain"),
            "{e}"
        );
        let two = format!("{EXAMPLE_3D}\n[[obstacle]]\nshape = \"box\"\nmin = [0.52, 0.1, 0.0]\nmax = [0.6, 0.2, 0.04]\n");
        assert!(
            err3(&two).contains("[[obstacle]] 1 and 2 overlap"),
            "{}",
            err3(&two)
        );
        let e = err3(&with("samples = 600 ", "samples = 0 "));
        assert!(e.contains("s3.toml:16: `samples` must lie in 1..="), "{e}");
        // 3D side names are no 2D ones.
        let e = err(&EXAMPLE.replacen("\"bottom\"]", "\"front\"]", 1));
        assert!(
            e.contains("unknown side 'front' (expected left, right, bottom, top)"),
            "{e}"
        );
    }

    #[test]
    fn a_box_fills_its_own_lattice_when_asked_and_a_drop_sets_u_ref_by_its_fall() {
        let base = "name = \"s\"\ndx = 0.1\nt_end = 1\nrho0 = 1000\ngravity = [0, -10]\n[domain]\nmin = [0, 0]\nmax = [2, 2]\n[[fluid]]\nshape = \"box\"\nmin = [0.05, 0]\nmax = [1.05, 0.5]\n";
        let on_domain = parse(base).unwrap().fluid().unwrap().0;
        let own = parse(&format!("{base}lattice = \"block\"\n"))
            .unwrap()
            .fluid()
            .unwrap()
            .0;
        // The domain's lattice has 11 columns in the box, x = 0.05 ... 1.05 (on its edges);
        // the box's own 10, x = 0.1 ... 1.0.
        assert_eq!((on_domain.len(), own.len()), (55, 50));
        assert!((on_domain.x[0] - Vector::<2>::new(0.05, 0.05)).norm() < 1e-12);
        assert!((own.x[0] - Vector::<2>::new(0.1, 0.05)).norm() < 1e-12);
        let e = err(&format!(
            "{}[[fluid]]\nshape = \"circle\"\ncentre = [1.5, 1.5]\nradius = 0.2\nlattice = \"block\"\n",
            base
        ));
        assert!(
            e.contains("[[fluid]] block 2: `lattice`: only a box"),
            "{e}"
        );
        // A drop at rest 1.8 m above the floor: u_ref = sqrt(2 g 1.8), not the pool's.
        let drop = format!(
            "{base}[[fluid]]\nshape = \"circle\"\ncentre = [1.5, 1.6]\nradius = 0.2\nvelocity = [0, 0]\n"
        );
        let setup = parse(&drop)
            .unwrap()
            .setup(&Params::new("x", &[], &[]).unwrap(), 1)
            .unwrap();
        assert!((setup.scene.u_ref - (2.0 * 10.0 * 1.8f64).sqrt()).abs() < 1e-12);
        assert!(setup.derived["u_ref_source"]
            .as_str()
            .unwrap()
            .contains("free fall of fluid block 2 from y = 1.8"));
    }
}
