//! hydrostatic: water at rest in an open tank must stay at rest with `p = rho0 g (H - y)`.
//! The tank, its observer and its metrics are written once for any dimension
//! ([`tank_at_rest`], [`RestObserver`]); `hydrostatic-3d` ([`super::hydrostatic_3d`]) is the
//! same case in a 1 x 1 tank.

use super::user_scene::{derived, export_case, ExportBlock, SceneLayout};
use super::{
    gravity_tank_scene, jitter, json_values, metric_map, open_tank, perturb, surface_level, Case,
    CaseInfo, Curve, Observer, Outcome, Setup, PERTURB_PARAM,
};
use crate::metrics::ErrorNorms;
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::diagnostics::integrals;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::solver::Probe;
use sph_core::{Solver, Vector};
use std::collections::BTreeMap;

/// Density of water.
pub const RHO0: f64 = 1000.0;
/// Gravity.
pub const G: f64 = 9.81;
/// Nominal tank width.
pub const TANK_WIDTH: f64 = 2.0;
/// Tank height.
pub const TANK_HEIGHT: f64 = 1.0;
/// Where the pressure profile is probed: the middle of the nominal width.
pub const PROBE_X: f64 = 0.5 * TANK_WIDTH;

/// The parameters of a tank at rest, in 2D and 3D.
pub const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "depth",
        default: "0.9",
        help: "water depth H (m)",
    },
    PERTURB_PARAM,
];

static INFO: CaseInfo = CaseInfo {
    name: "hydrostatic",
    summary: "water at rest in an open 2 x 1 tank, hydrostatic pressure",
    resolution: "particles across the depth H",
    default_resolution: 30,
    params: PARAMS,
    metrics: &["pressure_linf", "max_velocity", "surface_drift"],
};

/// The hydrostatic case.
pub struct Hydrostatic;

/// The exact pressure `rho0 g (H - y)`.
pub fn exact_pressure(depth: f64, y: f64) -> f64 {
    RHO0 * G * (depth - y)
}

/// The pressure profile on the vertical line through `centre` (every horizontal coordinate)
/// at the particle rows `y = (j + 1/2) dx`: rows `(y, p, exact)`, with `NaN` where the probe
/// finds no fluid.
pub fn pressure_profile<const D: usize>(
    probe: impl Fn(&Vector<D>) -> Option<Probe<D>>,
    centre: f64,
    depth: f64,
    dx: f64,
) -> Vec<[f64; 3]> {
    let rows = (depth / dx).round() as usize;
    (0..rows)
        .map(|j| {
            let y = (j as f64 + 0.5) * dx;
            let mut x = Vector::<D>::from_element(centre);
            x[D - 1] = y;
            let p = probe(&x).map_or(f64::NAN, |q| q.p);
            [y, p, exact_pressure(depth, y)]
        })
        .collect()
}

/// `pressure_linf`: the largest pressure error on the profile below its top two rows, over
/// `rho0 g H`.
pub fn pressure_linf(profile: &[[f64; 3]], depth: f64) -> f64 {
    let mut n = ErrorNorms::new();
    for r in &profile[..profile.len().saturating_sub(2)] {
        n.add(1.0, r[1] - r[2], r[2]);
    }
    n.max_error() / (RHO0 * G * depth)
}

impl Case<2> for Hydrostatic {
    fn scene_file(&self, params: &Params, resolution: usize) -> Option<Result<String>> {
        export_case(self, params, resolution, |setup| {
            let width = derived(setup, "tank_width")?;
            Ok(SceneLayout::walled_box(
                Vector::zeros(),
                Vector::<2>::new(width, derived(setup, "tank_height")?),
                vec!["left", "right", "bottom"],
                ExportBlock::hydrostatic(
                    Vector::zeros(),
                    Vector::<2>::new(width, params.f64("depth")?),
                ),
            ))
        })
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<2>> {
        tank_at_rest(&INFO, params, resolution, TANK_WIDTH)
    }
}

/// Water of depth `depth` (the `depth` parameter) at rest in an open tank `nominal_width`
/// wide on every horizontal axis (rounded to whole spacings, so that the walls sit on the
/// fluid lattice) and [`TANK_HEIGHT`] high, gravity along the last axis; the observer probes
/// the vertical line through the middle of the nominal width.
pub fn tank_at_rest<const D: usize>(
    info: &'static CaseInfo,
    params: &Params,
    resolution: usize,
    nominal_width: f64,
) -> Result<Setup<D>> {
    let depth = params.f64_in("depth", 1e-3, 0.95 * TANK_HEIGHT)?;
    anyhow::ensure!(
        resolution >= 4,
        "{} needs a resolution of at least 4, got {resolution}",
        info.name
    );
    let dx = depth / resolution as f64;
    let width = (nominal_width / dx).round() * dx;
    let height = (TANK_HEIGHT / dx).round() * dx;
    let mut top = Vector::<D>::from_element(width);
    top[D - 1] = depth;
    let mut pts = lattice_box(Vector::<D>::zeros(), top, dx);
    jitter(&mut pts, perturb(params)?, dx, None);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        RHO0,
        |_| Vector::zeros(),
        |x| exact_pressure(depth, x[D - 1]),
    );
    let tank = open_tank::<D>(width, height, dx, RHO0);
    let u_ref = (G * depth).sqrt();
    let c0 = 10.0 * u_ref;
    let t_end = 20.0 * (depth / G).sqrt();
    // The wall condition of Physics' default (the hydrostatic state has no shear).
    let scene = gravity_tank_scene(
        info.name,
        tank,
        fluid,
        dx,
        RHO0,
        G,
        u_ref,
        Default::default(),
        t_end,
    );
    let derived = json_values([
        ("c0", c0),
        ("g", G),
        ("rho0", RHO0),
        ("dx", dx),
        ("tank_width", width),
        ("tank_height", height),
        ("u_ref", u_ref),
    ]);
    let observer = RestObserver {
        depth,
        dx,
        height,
        centre: 0.5 * nominal_width,
        rows: Vec::new(),
    };
    Ok(Setup {
        scene,
        derived,
        observer: Box::new(observer),
    })
}

/// Records `max_velocity.csv`; at the end probes the pressure profile and the surface on the
/// vertical line through `centre`.
pub struct RestObserver {
    depth: f64,
    dx: f64,
    height: f64,
    centre: f64,
    rows: Vec<Vec<f64>>,
}

impl<const D: usize> Observer<D> for RestObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<D>) {
        let t = solver.time();
        let i = integrals(solver.fields().fluid, t, RHO0, None);
        self.rows.push(vec![t, i.max_speed]);
    }

    fn finish(&mut self, solver: Option<&dyn Solver<D>>) -> Outcome {
        let mut curves = vec![Curve {
            file: "max_velocity.csv",
            header: &["t", "v"],
            rows: std::mem::take(&mut self.rows),
        }];
        let Some(s) = solver else {
            return Outcome {
                metrics: BTreeMap::new(),
                curves,
            };
        };
        let probe = |x: &Vector<D>| s.probe(x);
        let profile = pressure_profile(probe, self.centre, self.depth, self.dx);
        let mut base = Vector::<D>::from_element(self.centre);
        base[D - 1] = 0.0;
        let level = surface_level(probe, base, D - 1, self.height, self.dx / 4.0);
        let speed = integrals(s.fields().fluid, s.time(), RHO0, None).max_speed;
        let metrics = metric_map([
            ("pressure_linf", pressure_linf(&profile, self.depth)),
            ("max_velocity", speed / (G * self.depth).sqrt()),
            ("surface_drift", (level - self.depth).abs() / self.depth),
        ]);
        curves.push(Curve {
            file: "pressure_profile.csv",
            header: if D == 3 {
                &["z", "p", "exact"]
            } else {
                &["y", "p", "exact"]
            },
            rows: profile.iter().map(|r| r.to_vec()).collect(),
        });
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_is_valid_and_starts_hydrostatic() {
        let p = Params::new("hydrostatic", PARAMS, &[]).unwrap();
        let s = Hydrostatic.setup(&p, 10).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        assert_eq!(sc.fluid.len(), 10 * 22);
        assert!(sc.physics.walls && sc.physics.free_surface && sc.physics.gravity.is_some());
        assert!(sc.physics.viscosity.is_none() && sc.physics.periodic == [false, false]);
        assert!((sc.c0 - 10.0 * (G * 0.9).sqrt()).abs() < 1e-12);
        let top = sc.fluid.x.iter().map(|x| x[1]).fold(0.0, f64::max);
        assert!((top - (0.9 - 0.045)).abs() < 1e-12);
        for i in 0..sc.fluid.len() {
            assert!((sc.fluid.p[i] - RHO0 * G * (0.9 - sc.fluid.x[i][1])).abs() < 1e-9);
        }
        // No wall particle overlaps the fluid; the nearest sit one spacing away.
        let gap = sc
            .walls
            .x
            .iter()
            .flat_map(|w| sc.fluid.x.iter().map(move |f| (w - f).norm()))
            .fold(f64::INFINITY, f64::min);
        assert!((gap - sc.dx).abs() < 1e-9, "gap {gap}");
    }

    #[test]
    fn metric_vanishes_for_the_exact_probe_and_measures_an_offset() {
        let (depth, dx) = (0.9, 0.03);
        let exact = |x: &Vector<2>| {
            Some(Probe {
                v: Vector::zeros(),
                p: exact_pressure(depth, x[1]),
                rho: RHO0,
                shepard: 1.0,
            })
        };
        let prof = pressure_profile(exact, PROBE_X, depth, dx);
        assert_eq!(prof.len(), 30);
        assert_eq!(pressure_linf(&prof, depth), 0.0);
        // A uniform offset of 1 % of rho0 g H.
        let off = |x: &Vector<2>| {
            exact(x).map(|mut p| {
                p.p += 0.01 * RHO0 * G * depth;
                p
            })
        };
        let e = pressure_linf(&pressure_profile(off, PROBE_X, depth, dx), depth);
        assert!((e - 0.01).abs() < 1e-12, "{e}");
        assert!(
            pressure_linf(&pressure_profile::<2>(|_| None, PROBE_X, depth, dx), depth).is_nan()
        );
    }
}
