//! A built-in case as a scene file (`bench-suite scene --from-case`), in 2D or 3D: boxes of
//! fluid in a box with walls, box obstacles, wall pressure sensors and height gauges. Every
//! number is written in full (round-trip), and [`export_case`] builds the written file and
//! refuses it unless it builds the case's scene exactly.

use super::UserScene;
use crate::cases::{Case, Setup};
use crate::params::Params;
use anyhow::{bail, Context, Result};
use sph_core::boundary::WallSlip;
use sph_core::{Scene, Vector};
use std::path::Path;

/// A box of fluid of an exported scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportBlock<const D: usize> {
    /// Lower corner.
    pub min: Vector<D>,
    /// Upper corner.
    pub max: Vector<D>,
    /// Initial velocity.
    pub velocity: Vector<D>,
    /// Initial pressure (`None`: hydrostatic).
    pub pressure: Option<f64>,
    /// Filled from its own lattice (`lattice = "block"`) rather than the domain's: for a box
    /// whose lower corner the case computes apart from the domain's lattice.
    pub own_lattice: bool,
}

impl<const D: usize> ExportBlock<D> {
    /// A box at rest on the domain's lattice with the hydrostatic pressure.
    pub fn hydrostatic(min: Vector<D>, max: Vector<D>) -> Self {
        Self {
            min,
            max,
            velocity: Vector::zeros(),
            pressure: None,
            own_lattice: false,
        }
    }
}

/// What a case states of its scene beyond the built scene's constants: the domain box, the
/// walls, the lid, the fluid, the obstacles and the instruments.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneLayout<const D: usize> {
    /// Domain box (the fluid's; walls stand outside it).
    pub min: Vector<D>,
    /// Domain box.
    pub max: Vector<D>,
    /// Wall sides (`left`, `right`, `front`, `back`, `bottom`, `top`).
    pub sides: Vec<&'static str>,
    /// A lid: its side and velocity.
    pub lid: Option<(&'static str, Vector<D>)>,
    /// The fluid boxes.
    pub fluid: Vec<ExportBlock<D>>,
    /// Box obstacles, lower and upper corners.
    pub obstacles: Vec<(Vector<D>, Vector<D>)>,
    /// Wall pressure sensors: name and point.
    pub sensors: Vec<(String, Vector<D>)>,
    /// Height gauges: name, base and the line's length.
    pub gauges: Vec<(String, Vector<D>, f64)>,
    /// Records of the instruments over the run (`None`: the default).
    pub samples: Option<usize>,
}

impl<const D: usize> SceneLayout<D> {
    /// The box `[min, max]` with walls on `sides` and the fluid `fluid`, nothing else.
    pub fn walled_box(
        min: Vector<D>,
        max: Vector<D>,
        sides: Vec<&'static str>,
        fluid: ExportBlock<D>,
    ) -> Self {
        Self {
            min,
            max,
            sides,
            lid: None,
            fluid: vec![fluid],
            obstacles: Vec::new(),
            sensors: Vec::new(),
            gauges: Vec::new(),
            samples: None,
        }
    }
}

/// A scene file's content, written by [`ExportedScene::text`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExportedScene<const D: usize> {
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
    pub gravity: Option<Vector<D>>,
    /// Kinematic viscosity.
    pub viscosity: Option<f64>,
    /// Background pressure.
    pub background_pressure: f64,
    /// Whether the fluid has a free surface.
    pub free_surface: bool,
    /// Periodic axes.
    pub periodic: [bool; D],
    /// Free-slip walls.
    pub free_slip: bool,
    /// The geometry and the instruments.
    pub layout: SceneLayout<D>,
}

/// `[a, b, c]` with every number in full.
fn list<const D: usize>(v: &Vector<D>) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", parts.join(", "))
}

impl<const D: usize> ExportedScene<D> {
    /// The scene file, its first line a comment naming `source`.
    pub fn text(&self, source: &str) -> String {
        let l = &self.layout;
        let mut t = format!(
            "# {source}, exported by `bench-suite scene --from-case`.\ndim = {D}\nname = \"{}\"\ndx = {:?}\nt_end = {:?}\nrho0 = {:?}\nc0 = {:?}\nu_ref = {:?}\n",
            self.name, self.dx, self.t_end, self.rho0, self.c0, self.u_ref
        );
        if let Some(g) = self.gravity {
            t += &format!("gravity = {}\n", list(&g));
        }
        if let Some(nu) = self.viscosity {
            t += &format!("viscosity = {nu:?}\n");
        }
        t += &format!("background_pressure = {:?}\n", self.background_pressure);
        t += &format!("free_surface = {}\n", self.free_surface);
        if let Some(n) = l.samples {
            t += &format!("samples = {n}\n");
        }
        let periodic: Vec<String> = self.periodic.iter().map(bool::to_string).collect();
        t += &format!(
            "\n[domain]\nmin = {}\nmax = {}\nperiodic = [{}]\n",
            list(&l.min),
            list(&l.max),
            periodic.join(", ")
        );
        if !l.sides.is_empty() {
            let sides: Vec<String> = l.sides.iter().map(|s| format!("\"{s}\"")).collect();
            t += &format!(
                "\n[walls]\nsides = [{}]\nslip = \"{}\"\n",
                sides.join(", "),
                if self.free_slip {
                    "free-slip"
                } else {
                    "no-slip"
                }
            );
            if let Some((side, u)) = l.lid {
                t += &format!("lid = {{ side = \"{side}\", velocity = {} }}\n", list(&u));
            }
        }
        for b in &l.fluid {
            t += &format!(
                "\n[[fluid]]\nshape = \"box\"\nmin = {}\nmax = {}\nvelocity = {}\npressure = {}\n",
                list(&b.min),
                list(&b.max),
                list(&b.velocity),
                b.pressure
                    .map_or("\"hydrostatic\"".to_string(), |p| format!("{p:?}"))
            );
            if b.own_lattice {
                t += "lattice = \"block\"\n";
            }
        }
        for (lo, hi) in &l.obstacles {
            t += &format!(
                "\n[[obstacle]]\nshape = \"box\"\nmin = {}\nmax = {}\n",
                list(lo),
                list(hi)
            );
        }
        for (name, at) in &l.sensors {
            t += &format!("\n[[sensor]]\nname = \"{name}\"\nat = {}\n", list(at));
        }
        for (name, base, height) in &l.gauges {
            t += &format!(
                "\n[[gauge]]\nname = \"{name}\"\nbase = {}\nheight = {height:?}\n",
                list(base)
            );
        }
        t
    }
}

/// What of two scenes differs, if anything (every number compared to the bit).
fn difference<const D: usize>(a: &Scene<D>, b: &Scene<D>) -> Option<&'static str> {
    let bits = |x: f64, y: f64| x.to_bits() == y.to_bits();
    [
        (a.fluid == b.fluid, "the fluid particles"),
        (a.walls == b.walls, "the wall particles"),
        (a.physics == b.physics, "the physics"),
        (bits(a.dx, b.dx), "dx"),
        (bits(a.rho0, b.rho0), "rho0"),
        (bits(a.c0, b.c0), "c0"),
        (bits(a.u_ref, b.u_ref), "u_ref"),
        (bits(a.t_end, b.t_end), "t_end"),
        (
            bits(a.background_pressure, b.background_pressure),
            "the background pressure",
        ),
        (a.domain_min == b.domain_min, "the domain"),
        (a.domain_max == b.domain_max, "the domain"),
    ]
    .into_iter()
    .find(|(same, _)| !same)
    .map(|(_, what)| what)
}

/// A case's [`Case::scene_file`]: `None` with a jittered lattice (a scene file cannot state
/// it), else the file of the case's scene at `resolution` laid out by `layout` (which reads
/// the case's setup, e.g. its derived tank size). The file is built back and compared with
/// the case's scene to the bit: a difference is an error that names it.
pub fn export_case<const D: usize>(
    case: &dyn Case<D>,
    params: &Params,
    resolution: usize,
    layout: impl FnOnce(&Setup<D>) -> Result<SceneLayout<D>>,
) -> Option<Result<String>> {
    if crate::cases::perturb(params).is_ok_and(|p| p > 0.0) {
        return None;
    }
    let made = || -> Result<String> {
        let setup = case.setup(params, resolution)?;
        let layout = layout(&setup)?;
        let s = &setup.scene;
        let name = case.info().name;
        let file = ExportedScene {
            name: format!("{name}-{resolution}"),
            dx: s.dx,
            t_end: s.t_end,
            rho0: s.rho0,
            c0: s.c0,
            u_ref: s.u_ref,
            gravity: s.physics.gravity,
            viscosity: s.physics.viscosity,
            background_pressure: s.background_pressure,
            free_surface: s.physics.free_surface,
            periodic: s.physics.periodic,
            free_slip: s.physics.wall_slip == WallSlip::FreeSlip,
            layout,
        };
        let text = file.text(&format!(
            "The built-in case {name} at resolution {resolution}"
        ));
        let back = UserScene::<D>::parse(&text, Path::new(&format!("{name}.toml")))
            .and_then(|u| {
                let none = Params::new(u.info().name, &[], &[])?;
                u.setup(&none, 1)
            })
            .with_context(|| format!("the scene file written for '{name}' does not build"))?;
        if let Some(what) = difference(&back.scene, s) {
            bail!(
                "the scene file written for '{name}' at resolution {resolution} does not rebuild the case's scene exactly: {what} differ"
            );
        }
        Ok(text)
    };
    Some(made())
}

/// A derived value of a case's setup, by name.
pub fn derived<const D: usize>(setup: &Setup<D>, key: &str) -> Result<f64> {
    setup
        .derived
        .get(key)
        .and_then(|v| v.as_f64())
        .with_context(|| format!("the case derives no '{key}'"))
}
