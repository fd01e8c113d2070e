//! The checks of a scene file read by serde ([`File`]) into a [`UserScene`] of its dimension:
//! every key's value, every shape's fit in the domain, before anything of the scene's size is
//! built. Each message names the file, the line and the key, and says what is expected.

use super::file::{flags, vector, File, Source};
use super::observer::{Gauge, Instruments};
use super::region::Region;
use super::{
    side_names, FluidBlock, Lattice, Pressure, Settings, UserScene, BYTES_PER_PARTICLE, MAX_SAMPLES,
};
use crate::cases::CaseInfo;
use anyhow::{bail, Context, Result};
use sph_core::boundary::WallSlip;
use sph_core::Vector;

/// The side `name` of a box in `D` dimensions: its axis and 0 (lower) or 1 (upper).
fn side<const D: usize>(name: &str) -> Option<(usize, usize)> {
    side_names::<D>()
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, a, s)| (*a, *s))
}

/// The side names in `D` dimensions, for messages.
fn known_sides<const D: usize>() -> String {
    side_names::<D>()
        .iter()
        .map(|(n, _, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

impl<const D: usize> UserScene<D> {
    /// Checks a scene file read by serde; `src` names it in messages.
    pub(super) fn from_file(file: File, src: Source<'_>) -> Result<Self> {
        let at = |table: Option<&str>, key: &str| src.at(table, key);
        let positive = |v: f64, table: Option<&str>, key: &str| -> Result<()> {
            if !(v > 0.0 && v.is_finite()) {
                bail!("{} must be a positive number, got {v}", at(table, key));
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
            (Some(_), Some(_)) => bail!("{}: give `c0` or `c0_factor`, not both", src.file()),
            (Some(c), None) => positive(c, None, "c0")?,
            (None, Some(f)) => positive(f, None, "c0_factor")?,
            (None, None) => {}
        }
        if let Some(u) = file.u_ref {
            positive(u, None, "u_ref")?;
        }
        let gravity = match &file.gravity {
            Some(g) => Some(vector::<D>(g, &at(None, "gravity"))?),
            None => None,
        };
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
        let samples = file.samples.unwrap_or(crate::cases::CURVE_SAMPLES);
        if !(1..=MAX_SAMPLES).contains(&samples) {
            bail!(
                "{} must lie in 1..={MAX_SAMPLES}, got {samples}",
                at(None, "samples")
            );
        }
        let d = &file.domain;
        let lo = vector::<D>(&d.min, &at(Some("domain"), "min"))?;
        let hi = vector::<D>(&d.max, &at(Some("domain"), "max"))?;
        for a in 0..D {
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
        let inside = |x: &Vector<D>| (0..D).all(|a| x[a] >= lo[a] && x[a] <= hi[a]);
        let periodic = match &d.periodic {
            Some(p) => flags::<D>(p, &at(Some("domain"), "periodic"))?,
            None => [false; D],
        };
        let mut sides = [[false; 2]; D];
        let mut slip = WallSlip::NoSlip;
        let mut lid = None;
        if let Some(w) = &file.walls {
            for s in &w.sides {
                let (a, k) = side::<D>(s).with_context(|| {
                    format!(
                        "{}: unknown side '{s}' (expected {})",
                        at(Some("walls"), "sides"),
                        known_sides::<D>()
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
                let (a, k) = side::<D>(&l.side).with_context(|| {
                    format!(
                        "{}: unknown side '{}' of the lid (expected {})",
                        at(Some("walls"), "lid"),
                        l.side,
                        known_sides::<D>()
                    )
                })?;
                if !sides[a][k] {
                    bail!(
                        "{}: the lid side '{}' must be one of the wall `sides`",
                        at(Some("walls"), "lid"),
                        l.side
                    );
                }
                let v = vector::<D>(&l.velocity, &at(Some("walls"), "lid"))?;
                if v[a] != 0.0 {
                    bail!(
                        "{}: a lid moves along its side: its velocity on axis {a} must be 0",
                        at(Some("walls"), "lid")
                    );
                }
                lid = Some((a, k, v));
            }
        }
        if file.fluid.is_empty() {
            bail!("{}: no [[fluid]] block: the scene needs fluid", src.file());
        }
        let mut blocks = Vec::new();
        for (k, b) in file.fluid.iter().enumerate() {
            let label = format!("block {}", k + 1);
            let which = src.entry("fluid", k, &label);
            let key = |key: &str| src.entry_key("fluid", k, &label, key);
            let need = |v: &Option<Vec<f64>>, name: &str| -> Result<Vector<D>> {
                let v = v
                    .as_ref()
                    .with_context(|| format!("{which} (shape {}) needs `{name}`", b.shape))?;
                vector::<D>(v, &key(name))
            };
            let region = match b.shape.as_str() {
                "box" => {
                    let (l, h) = (need(&b.min, "min")?, need(&b.max, "max")?);
                    if !(0..D).all(|a| h[a] > l[a]) {
                        bail!("{which}: `max` must be above `min` on every axis");
                    }
                    Region::Box(l, h)
                }
                "circle" | "sphere" => {
                    let (this, other) = if D == 2 {
                        ("circle", "sphere")
                    } else {
                        ("sphere", "circle")
                    };
                    if b.shape == other {
                        bail!(
                            "{}: a {D}D scene's round block is a '{this}', not a '{other}'",
                            key("shape")
                        );
                    }
                    let c = need(&b.centre, "centre")?;
                    let r = b
                        .radius
                        .with_context(|| format!("{which} (shape {this}) needs `radius`"))?;
                    if !(r > 0.0 && r.is_finite()) {
                        bail!("{which}: `radius` must be a positive number, got {r}");
                    }
                    Region::Sphere(c, r)
                }
                "polygon" => Region::Polygon(polygon::<D>(
                    b.points.as_deref(),
                    &which,
                    &key("points"),
                    &key("shape"),
                    "a box or a sphere",
                )?),
                other => bail!(
                    "{which}: unknown shape '{other}' (expected box, {}{})",
                    if D == 2 { "circle" } else { "sphere" },
                    if D == 2 { ", polygon" } else { "" }
                ),
            };
            let lattice = match b.lattice.as_deref() {
                None | Some("domain") => Lattice::Domain,
                Some("block") if matches!(region, Region::Box(..)) => Lattice::Block,
                Some("block") => bail!(
                    "{}: only a box fills its own lattice (`lattice = \"block\"`)",
                    key("lattice")
                ),
                Some(o) => bail!("{}: '{o}' (expected domain or block)", key("lattice")),
            };
            let (blo, bhi) = region.bounds();
            let tol = 1e-9 * file.dx;
            if (0..D).any(|a| blo[a] < lo[a] - tol || bhi[a] > hi[a] + tol) {
                bail!(
                    "{which}: the fluid reaches outside the domain [{:?}, {:?}] (its bounds: [{:?}, {:?}])",
                    d.min,
                    d.max,
                    blo.as_slice(),
                    bhi.as_slice()
                );
            }
            let velocity = match &b.velocity {
                Some(v) => vector::<D>(v, &key("velocity"))?,
                None => Vector::zeros(),
            };
            let pressure = match &b.pressure {
                None => Pressure::Constant(0.0),
                Some(toml::Value::String(s)) if s == "hydrostatic" => {
                    if gravity.is_none() {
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
            blocks.push(FluidBlock {
                region,
                velocity,
                pressure,
                lattice,
            });
        }
        let mut obstacles = Vec::new();
        for (k, o) in file.obstacle.iter().enumerate() {
            let label = (k + 1).to_string();
            let which = src.entry("obstacle", k, &label);
            let key = |key: &str| src.entry_key("obstacle", k, &label, key);
            let shape = match (&o.shape, &o.points) {
                (Some(s), _) => s.as_str(),
                (None, Some(_)) => "polygon",
                (None, None) => bail!(
                    "{which} needs `shape` (box{})",
                    if D == 2 { " or polygon" } else { "" }
                ),
            };
            let region = match shape {
                "polygon" => Region::Polygon(polygon::<D>(
                    o.points.as_deref(),
                    &which,
                    &key("points"),
                    &key("shape"),
                    "a box",
                )?),
                "box" => {
                    let need = |v: &Option<Vec<f64>>, name: &str| -> Result<Vector<D>> {
                        let v = v
                            .as_ref()
                            .with_context(|| format!("{which} (shape box) needs `{name}`"))?;
                        vector::<D>(v, &key(name))
                    };
                    let (l, h) = (need(&o.min, "min")?, need(&o.max, "max")?);
                    if !(0..D).all(|a| h[a] > l[a]) {
                        bail!("{which}: `max` must be above `min` on every axis");
                    }
                    Region::Box(l, h)
                }
                other => bail!(
                    "{}: unknown obstacle shape '{other}' (expected box{})",
                    key("shape"),
                    if D == 2 { " or polygon" } else { "" }
                ),
            };
            let (olo, ohi) = region.bounds();
            if (0..D).any(|a| olo[a] < lo[a] || ohi[a] > hi[a]) {
                bail!(
                    "{which}: the obstacle reaches outside the domain [{:?}, {:?}]",
                    d.min,
                    d.max
                );
            }
            obstacles.push(region);
        }
        let mut instruments = Instruments::default();
        for (k, p) in file.probe.iter().enumerate() {
            let x = vector::<D>(
                &p.at,
                &src.entry_key("probe", k, &format!("'{}'", p.name), "at"),
            )?;
            if !inside(&x) {
                bail!(
                    "{}: [[probe]] '{}' at {:?} lies outside the domain [{:?}, {:?}]",
                    src.file(),
                    p.name,
                    p.at,
                    d.min,
                    d.max
                );
            }
            instruments.probes.push((p.name.clone(), x));
        }
        for (k, s) in file.sensor.iter().enumerate() {
            let label = format!("'{}'", s.name);
            let x = vector::<D>(&s.at, &src.entry_key("sensor", k, &label, "at"))?;
            if !inside(&x) {
                bail!(
                    "{}: the wall pressure sensor at {:?} lies outside the domain [{:?}, {:?}] (a sensor sits on a wall face, which bounds the domain or an obstacle)",
                    src.entry_key("sensor", k, &label, "at"),
                    s.at,
                    d.min,
                    d.max
                );
            }
            instruments.sensors.push((s.name.clone(), x));
        }
        for (k, g) in file.gauge.iter().enumerate() {
            let label = format!("'{}'", g.name);
            let base = vector::<D>(&g.base, &src.entry_key("gauge", k, &label, "base"))?;
            if !inside(&base) {
                bail!(
                    "{}: the gauge's base {:?} lies outside the domain [{:?}, {:?}]",
                    src.entry_key("gauge", k, &label, "base"),
                    g.base,
                    d.min,
                    d.max
                );
            }
            let height = g.height.unwrap_or(hi[D - 1] - base[D - 1]);
            if !(height > 0.0 && height.is_finite()) {
                bail!(
                    "{}: the gauge's line must have a positive length, got {height}",
                    src.entry_key("gauge", k, &label, "height")
                );
            }
            instruments.gauges.push(Gauge {
                name: g.name.clone(),
                base,
                height,
            });
        }
        let mut names: Vec<&str> = instruments
            .probes
            .iter()
            .chain(&instruments.sensors)
            .map(|(n, _)| n.as_str())
            .chain(instruments.gauges.iter().map(|g| g.name.as_str()))
            .collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            bail!(
                "{}: two probes, sensors or gauges are named '{}': each needs its own name",
                src.file(),
                w[0]
            );
        }
        // Estimated before anything of the scene's size is allocated.
        let cells: f64 = (0..D)
            .map(|a| (hi[a] - lo[a]) / file.dx + 2.0 * 5.0)
            .product();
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
            path: src.path.to_path_buf(),
            info,
            text: src.text.to_string(),
            settings: Settings {
                dx: file.dx,
                t_end: file.t_end,
                rho0: file.rho0,
                c0: file.c0,
                c0_factor: file.c0_factor,
                u_ref: file.u_ref,
                gravity,
                viscosity: file.viscosity,
                background_pressure: file.background_pressure,
                output_every: file.output_every,
                free_surface: file.free_surface,
                samples,
            },
            lo,
            hi,
            periodic,
            blocks,
            sides,
            lid,
            slip,
            instruments,
            obstacles,
        })
    }
}

/// The points of a polygon, which only a 2D scene has: `which` names the block or obstacle,
/// `points_at` and `shape_at` the keys, `instead` the shapes a 3D scene has.
fn polygon<const D: usize>(
    points: Option<&[Vec<f64>]>,
    which: &str,
    points_at: &str,
    shape_at: &str,
    instead: &str,
) -> Result<Vec<Vector<D>>> {
    if D != 2 {
        bail!("{shape_at}: a polygon is a 2D shape, but the scene is {D}D (`dim = {D}`): use {instead}");
    }
    let p = points.with_context(|| format!("{which} (shape polygon) needs `points`"))?;
    if p.len() < 3 || p.iter().flatten().any(|x| !x.is_finite()) {
        bail!("{which}: `points` must be at least three finite points");
    }
    p.iter().map(|q| vector::<D>(q, points_at)).collect()
}
