//! What poiseuille, couette (Morris, Fox & Zhu 1997) and duct share: a channel periodic in x
//! whose cross-section is walled on every other axis (the plates y = 0 and y = L in 2D, the
//! square duct in 3D), started from rest; its scene and the observer that compares the
//! velocity with the case's exact transient series, written once for any dimension.

use super::{
    box_walls, json_values, metric_map, pack_rows, unpack_rows, wall_layers, Curve, Observer,
    ObserverState, Outcome, Setup,
};
use crate::metrics::ErrorNorms;
use anyhow::Result;
use sph_core::boundary::WallSlip;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{Physics, Scene, Solver, Vector};

/// Channel width L (m).
pub const L: f64 = 1e-3;
/// Kinematic viscosity.
pub const NU: f64 = 1e-6;
/// Density.
pub const RHO0: f64 = 1000.0;
/// End time (steady).
pub const T_END: f64 = 1.0;
/// Times `t nu / L^2` at which `transient_l2` is taken.
pub const TRANSIENT_TIMES: [f64; 4] = [0.0225, 0.045, 0.1125, 0.225];
/// Shortest periodic length, in spacings (the kernel support must fit twice).
pub const MIN_CELLS: f64 = 16.0;
/// Terms of the series at most.
pub const MAX_TERMS: usize = 4000;

/// The exact velocity `u(x, t)` of a channel flow (it depends on the cross-section
/// coordinates only).
pub type ExactProfile<const D: usize> = fn(x: &Vector<D>, t: f64) -> f64;

/// Sums `term(n)` for `n = 0, 1, ...` until a term's bound `bound(n)` falls below `1e-16`
/// times `scale`, or [`MAX_TERMS`].
pub fn series(term: impl Fn(usize) -> f64, bound: impl Fn(usize) -> f64, scale: f64) -> f64 {
    let mut sum = 0.0;
    for n in 0..MAX_TERMS {
        if bound(n) < 1e-16 * scale {
            break;
        }
        sum += term(n);
    }
    sum
}

/// wcsph options of both channel flows: `hdx=1.5` (also wcsph's own default since main's
/// 348071d; kept so that the figures hold if that default moves). Measured at N = 40: poiseuille
/// velocity_linf 0.0040 and transient_l2 0.0030 (0.028 and 0.012 at the 1.3 default;
/// shifting or delta = 0 change nothing); couette 0.00030 and 0.0020 (0.00020 and 0.0099).
pub const WCSPH_OPTIONS: &[(&str, &str)] = &[("hdx", "1.5")];

/// What differs between the channel flows.
pub struct ChannelSpec<const D: usize> {
    /// Case name.
    pub name: &'static str,
    /// The cross-section `[lo, lo + width]` on every axis but x.
    pub lo: f64,
    /// The width of the cross-section (the length of the transient times `t nu / width^2`).
    pub width: f64,
    /// The periodic length in units of `resolution` spacings (at least [`MIN_CELLS`]).
    pub length_per_resolution: f64,
    /// Body-force acceleration along x (Poiseuille), if any.
    pub body_force: f64,
    /// Upper plate speed (Couette).
    pub plate_speed: f64,
    /// Largest steady speed.
    pub u_max: f64,
    /// The exact transient solution.
    pub exact: ExactProfile<D>,
}

impl ChannelSpec<2> {
    /// The 2D channel between the plates y = 0 and y = L, 0.4 N spacings long.
    pub fn plates(
        name: &'static str,
        body_force: f64,
        plate_speed: f64,
        u_max: f64,
        exact: ExactProfile<2>,
    ) -> Self {
        Self {
            name,
            lo: 0.0,
            width: L,
            length_per_resolution: 0.4,
            body_force,
            plate_speed,
            u_max,
            exact,
        }
    }
}

/// Builds the channel at `resolution` particles across its width; the upper plate (the wall
/// beyond `lo + width` on axis 1) moves at `plate_speed` along x.
pub fn setup<const D: usize>(spec: &ChannelSpec<D>, resolution: usize) -> Result<Setup<D>> {
    anyhow::ensure!(
        resolution >= 4,
        "{} needs a resolution of at least 4, got {resolution}",
        spec.name
    );
    let dx = spec.width / resolution as f64;
    let length = (spec.length_per_resolution * resolution as f64)
        .round()
        .max(MIN_CELLS)
        * dx;
    let mut lo = Vector::<D>::from_element(spec.lo);
    let mut hi = Vector::<D>::from_element(spec.lo + spec.width);
    (lo[0], hi[0]) = (0.0, length);
    let fluid = fluid_from_positions(
        &lattice_box(lo, hi, dx),
        dx,
        RHO0,
        |_| Vector::zeros(),
        |_| 0.0,
    );
    let (plate, top) = (spec.plate_speed, hi[1]);
    let mut sides = [[true, true]; D];
    sides[0] = [false, false];
    let walls = box_walls(lo, hi, dx, RHO0, sides, |x| {
        let mut v = Vector::<D>::zeros();
        v[0] = if x[1] > top { plate } else { 0.0 };
        v
    });
    let ext = wall_layers(dx) as f64 * dx;
    let mut periodic = [false; D];
    periodic[0] = true;
    let body_force = (spec.body_force != 0.0).then(|| {
        let mut f = Vector::<D>::zeros();
        f[0] = spec.body_force;
        f
    });
    let c0 = 10.0 * spec.u_max;
    let scene = Scene {
        name: spec.name.into(),
        domain_min: lo
            .add_scalar(-ext)
            .map_with_location(|a, _, v| if a == 0 { 0.0 } else { v }),
        domain_max: hi
            .add_scalar(ext)
            .map_with_location(|a, _, v| if a == 0 { length } else { v }),
        dx,
        rho0: RHO0,
        c0,
        background_pressure: 0.0,
        u_ref: spec.u_max,
        physics: Physics {
            viscosity: Some(NU),
            walls: true,
            wall_slip: WallSlip::NoSlip,
            periodic,
            body_force,
            ..Default::default()
        },
        fluid,
        walls,
        t_end: T_END,
    };
    let derived = json_values([
        ("c0", c0),
        ("nu", NU),
        ("dx", dx),
        ("rho0", RHO0),
        ("length", length),
        ("u_max", spec.u_max),
    ]);
    Ok(Setup {
        scene,
        derived,
        observer: Box::new(ChannelObserver {
            exact: spec.exact,
            dx,
            lo: spec.lo,
            width: spec.width,
            length,
            rows: resolution,
            transient: Vec::new(),
            profiles: Vec::new(),
        }),
    })
}

/// Relative norms of the fluid's `u` against the exact profile at time `t` (volume weights).
pub fn velocity_norms<const D: usize>(
    solver: &dyn Solver<D>,
    exact: ExactProfile<D>,
) -> ErrorNorms {
    let f = solver.fields().fluid;
    let t = solver.time();
    let mut n = ErrorNorms::new();
    for i in 0..f.len() {
        let ue = exact(&f.x[i], t);
        n.add(f.m[i] / f.rho[i], f.v[i][0] - ue, ue);
    }
    n
}

/// Takes the transient errors and profiles at [`TRANSIENT_TIMES`] and at the end.
struct ChannelObserver<const D: usize> {
    exact: ExactProfile<D>,
    dx: f64,
    lo: f64,
    width: f64,
    length: f64,
    rows: usize,
    transient: Vec<f64>,
    profiles: Vec<Vec<f64>>,
}

impl<const D: usize> ChannelObserver<D> {
    /// Rows `(t, cross-section coordinates, u, exact)` at the particle rows along each
    /// cross-section axis, on the line through the middle of the others (in 2D the one line
    /// across the plates), at half the periodic length.
    fn profile(&mut self, solver: &dyn Solver<D>) {
        let t = solver.time();
        let middle = self.lo + 0.5 * self.width;
        for axis in 1..D {
            for j in 0..self.rows {
                let mut x = Vector::<D>::from_element(middle);
                x[0] = 0.5 * self.length;
                x[axis] = self.lo + (j as f64 + 0.5) * self.dx;
                let u = solver.probe(&x).map_or(f64::NAN, |p| p.v[0]);
                let mut row = vec![t];
                row.extend(x.iter().skip(1));
                row.extend([u, (self.exact)(&x, t)]);
                self.profiles.push(row);
            }
        }
    }
}

impl<const D: usize> Observer<D> for ChannelObserver<D> {
    fn save(&self) -> ObserverState {
        vec![
            pack_rows("transient", std::slice::from_ref(&self.transient)),
            pack_rows("profiles", &self.profiles),
        ]
    }

    fn load(&mut self, state: &ObserverState) -> Result<()> {
        self.transient = unpack_rows(state, "transient")?.pop().unwrap_or_default();
        self.profiles = unpack_rows(state, "profiles")?;
        Ok(())
    }

    fn record(&mut self, solver: &dyn Solver<D>) {
        let next = self.transient.len();
        if let Some(&tau) = TRANSIENT_TIMES.get(next) {
            if solver.time() >= tau * self.width * self.width / NU {
                self.transient.push(velocity_norms(solver, self.exact).l2());
                self.profile(solver);
            }
        }
    }

    fn finish(&mut self, solver: Option<&dyn Solver<D>>) -> Outcome {
        let mut metrics = Default::default();
        if let Some(s) = solver {
            self.profile(s);
            metrics = metric_map([("velocity_linf", velocity_norms(s, self.exact).linf())]);
            if self.transient.len() == TRANSIENT_TIMES.len() {
                let mean = self.transient.iter().sum::<f64>() / self.transient.len() as f64;
                metrics.insert("transient_l2".into(), mean);
            }
        }
        Outcome {
            metrics,
            curves: vec![Curve {
                file: "profiles.csv",
                header: if D == 3 {
                    &["t", "y", "z", "u", "exact"]
                } else {
                    &["t", "y", "u", "exact"]
                },
                rows: std::mem::take(&mut self.profiles),
            }],
        }
    }
}
