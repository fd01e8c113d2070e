//! What poiseuille and couette share (Morris, Fox & Zhu 1997): the channel between plates
//! y = 0 and y = L, periodic in x, started from rest; its scene and the observer that
//! compares the velocity with the case's exact transient series.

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

/// The exact velocity `u(y, t)` of a channel flow.
pub type ExactProfile = fn(y: f64, t: f64) -> f64;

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

/// What differs between the two channel flows.
pub struct ChannelSpec {
    /// Case name.
    pub name: &'static str,
    /// Body-force acceleration along x (Poiseuille), if any.
    pub body_force: f64,
    /// Upper plate speed (Couette).
    pub plate_speed: f64,
    /// Largest steady speed.
    pub u_max: f64,
    /// The exact transient solution.
    pub exact: ExactProfile,
}

/// Builds the channel at `resolution` particles across L.
pub fn setup(spec: &ChannelSpec, resolution: usize) -> Result<Setup<2>> {
    anyhow::ensure!(
        resolution >= 4,
        "{} needs a resolution of at least 4, got {resolution}",
        spec.name
    );
    let dx = L / resolution as f64;
    let length = (0.4 * resolution as f64).round().max(MIN_CELLS) * dx;
    let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(length, L));
    let fluid = fluid_from_positions(
        &lattice_box(lo, hi, dx),
        dx,
        RHO0,
        |_| Vector::zeros(),
        |_| 0.0,
    );
    let plate = spec.plate_speed;
    let walls = box_walls(lo, hi, dx, RHO0, [[false, false], [true, true]], |x| {
        Vector::<2>::new(if x[1] > L { plate } else { 0.0 }, 0.0)
    });
    let ext = wall_layers(dx) as f64 * dx;
    let c0 = 10.0 * spec.u_max;
    let scene = Scene {
        name: spec.name.into(),
        domain_min: Vector::<2>::new(0.0, -ext),
        domain_max: Vector::<2>::new(length, L + ext),
        dx,
        rho0: RHO0,
        c0,
        background_pressure: 0.0,
        u_ref: spec.u_max,
        physics: Physics {
            viscosity: Some(NU),
            walls: true,
            wall_slip: WallSlip::NoSlip,
            periodic: [true, false],
            body_force: (spec.body_force != 0.0).then(|| Vector::<2>::new(spec.body_force, 0.0)),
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
            length,
            rows: resolution,
            transient: Vec::new(),
            profiles: Vec::new(),
        }),
    })
}

/// Relative norms of the fluid's `u` against the exact profile at time `t` (volume weights).
pub fn velocity_norms(solver: &dyn Solver<2>, exact: ExactProfile) -> ErrorNorms {
    let f = solver.fields().fluid;
    let t = solver.time();
    let mut n = ErrorNorms::new();
    for i in 0..f.len() {
        let ue = exact(f.x[i][1], t);
        n.add(f.m[i] / f.rho[i], f.v[i][0] - ue, ue);
    }
    n
}

/// Takes the transient errors and profiles at [`TRANSIENT_TIMES`] and at the end.
struct ChannelObserver {
    exact: ExactProfile,
    dx: f64,
    length: f64,
    rows: usize,
    transient: Vec<f64>,
    profiles: Vec<Vec<f64>>,
}

impl ChannelObserver {
    fn profile(&mut self, solver: &dyn Solver<2>) {
        let t = solver.time();
        for j in 0..self.rows {
            let y = (j as f64 + 0.5) * self.dx;
            let u = solver
                .probe(&Vector::<2>::new(0.5 * self.length, y))
                .map_or(f64::NAN, |p| p.v[0]);
            self.profiles.push(vec![t, y, u, (self.exact)(y, t)]);
        }
    }
}

impl Observer<2> for ChannelObserver {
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

    fn record(&mut self, solver: &dyn Solver<2>) {
        let next = self.transient.len();
        if let Some(&tau) = TRANSIENT_TIMES.get(next) {
            if solver.time() >= tau * L * L / NU {
                self.transient.push(velocity_norms(solver, self.exact).l2());
                self.profile(solver);
            }
        }
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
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
                header: &["t", "y", "u", "exact"],
                rows: std::mem::take(&mut self.profiles),
            }],
        }
    }
}
