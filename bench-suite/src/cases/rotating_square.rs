//! rotating-square: a square patch of fluid in rigid rotation with a free surface
//! (Colagrossi 2005; Le Touzé et al. 2013). The initial pressure solves `lap p = 2 rho omega^2`
//! with `p = 0` on the sides (a double sine series). There is no exact solution for t > 0:
//! the metrics are conservation drifts and the time a void or a particle pair appears.

use super::{
    drift, json_values, metric_map, pack_option, pack_rows, unpack_option, unpack_rows, Case,
    CaseInfo, Curve, Observer, ObserverState, Outcome, Setup,
};
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::diagnostics::integrals;
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::{CellList, GridSpec, ParticleSet, Physics, Scene, Solver, Vector};
use std::f64::consts::PI;

/// Density.
pub const RHO0: f64 = 1.0;
/// Angular velocity (clockwise: u = omega y, v = -omega x).
pub const OMEGA: f64 = 1.0;
/// Sound speed, 10 omega (the corner speed is omega / sqrt 2).
pub const C0: f64 = 10.0 * OMEGA;
/// End time.
pub const T_END: f64 = 8.0;
/// Half-width of the domain the particles must stay in: the corners fly out at about
/// omega / sqrt 2 (at N = 40 a particle left a domain of half-width 3 at t = 6.2).
pub const DOMAIN: f64 = 8.0;
/// Odd indices `m, n` of the pressure series up to this.
pub const SERIES_TERMS: usize = 199;
/// Radius of the core watched for voids and pairs.
pub const CORE_RADIUS: f64 = 0.3;
/// Two particles closer than this fraction of dx are a pair.
pub const PAIR_DISTANCE: f64 = 0.4;
/// A point of the core where the kernel sum falls below this is a void.
pub const VOID_SHEPARD: f64 = 0.7;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "rotating-square",
    summary: "free-surface square in rigid rotation, tension stability and conservation",
    resolution: "particles per side of the square",
    default_resolution: 40,
    params: PARAMS,
    metrics: &["energy_drift", "angular_momentum_drift", "void_time"],
};

/// The rotating-square case.
pub struct RotatingSquare;

/// The initial pressure at `x` (the square is `[-1/2, 1/2]^2`).
pub fn initial_pressure(x: &Vector<2>) -> f64 {
    let (xs, ys) = (x[0] + 0.5, x[1] + 0.5);
    let odd = || (1..=SERIES_TERMS).step_by(2).map(|k| k as f64);
    let sy: Vec<f64> = odd().map(|n| (n * PI * ys).sin()).collect();
    let mut p = 0.0;
    for m in odd() {
        let sx = (m * PI * xs).sin();
        for (n, sn) in odd().zip(&sy) {
            let c =
                -32.0 * OMEGA * OMEGA / (m * n * PI * PI * ((m * PI).powi(2) + (n * PI).powi(2)));
            p += c * sx * sn;
        }
    }
    RHO0 * p
}

/// Angular momentum about the origin and kinetic energy of a fluid set.
fn invariants(fluid: &ParticleSet<2>) -> (f64, f64) {
    let i = integrals(fluid, 0.0, RHO0, None);
    (i.angular_momentum[2], i.kinetic)
}

impl Case<2> for RotatingSquare {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// The fvpm obstacles are fixed boxes: a turning square has no faces of the geometry.
    fn unsupported(&self, variant: &str) -> Option<&'static str> {
        (variant == "fvpm").then_some("fvpm's obstacles are fixed boxes, and the square turns")
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<2>> {
        anyhow::ensure!(
            resolution >= 6,
            "rotating-square needs a resolution of at least 6, got {resolution}"
        );
        let dx = 1.0 / resolution as f64;
        let half = Vector::<2>::new(0.5, 0.5);
        let pts = lattice_box(-half, half, dx);
        let fluid = fluid_from_positions(
            &pts,
            dx,
            RHO0,
            |x| Vector::<2>::new(OMEGA * x[1], -OMEGA * x[0]),
            initial_pressure,
        );
        let (l0, e0) = invariants(&fluid);
        let u_ref = OMEGA / 2f64.sqrt();
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: Vector::<2>::new(-DOMAIN, -DOMAIN),
            domain_max: Vector::<2>::new(DOMAIN, DOMAIN),
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: 0.0,
            u_ref,
            physics: Physics {
                free_surface: true,
                ..Default::default()
            },
            fluid,
            walls: ParticleSet::new(),
            t_end: T_END,
        };
        let derived = json_values([("c0", C0), ("dx", dx), ("rho0", RHO0), ("omega", OMEGA)]);
        let spec = core_grid(dx)?;
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(SquareObserver {
                dx,
                l0,
                e0,
                grid: spec,
                void_time: None,
                rows: Vec::new(),
            }),
        })
    }
}

/// The cell list of the core, for the pair search.
pub fn core_grid(dx: f64) -> Result<CellList<2>> {
    let c = Vector::<2>::new(CORE_RADIUS, CORE_RADIUS);
    Ok(CellList::new(GridSpec::new(
        -c,
        c,
        PAIR_DISTANCE * dx,
        [false, false],
    )?))
}

/// Whether the core of `fluid` holds a particle pair closer than [`PAIR_DISTANCE`] dx, or a
/// point (on a lattice of spacing dx) whose kernel sum `shepard(x)` is below [`VOID_SHEPARD`].
pub fn core_defect(
    fluid: &ParticleSet<2>,
    dx: f64,
    grid: &mut CellList<2>,
    shepard: impl Fn(&Vector<2>) -> f64,
) -> bool {
    let core: Vec<Vector<2>> = fluid
        .x
        .iter()
        .filter(|x| x.norm() < CORE_RADIUS)
        .copied()
        .collect();
    grid.build(&core);
    let r = PAIR_DISTANCE * dx;
    let paired = core.iter().any(|x| {
        let mut n = 0;
        grid.for_each_neighbour(x, &core, r, |_, _, d| n += usize::from(d > 0.0));
        n > 0
    });
    let c = Vector::<2>::new(CORE_RADIUS, CORE_RADIUS);
    paired
        || lattice_box(-c, c, dx)
            .iter()
            .filter(|x| x.norm() < CORE_RADIUS)
            .any(|x| shepard(x) < VOID_SHEPARD)
}

/// Records `centre_pressure.csv`, watches the core, measures the drifts at the end.
struct SquareObserver {
    dx: f64,
    l0: f64,
    e0: f64,
    grid: CellList<2>,
    void_time: Option<f64>,
    rows: Vec<Vec<f64>>,
}

impl Observer<2> for SquareObserver {
    fn save(&self) -> ObserverState {
        vec![
            pack_rows("rows", &self.rows),
            pack_option("void_time", self.void_time),
        ]
    }

    fn load(&mut self, state: &ObserverState) -> Result<()> {
        self.rows = unpack_rows(state, "rows")?;
        self.void_time = unpack_option(state, "void_time")?;
        Ok(())
    }

    fn record(&mut self, solver: &dyn Solver<2>) {
        let t = solver.time();
        let p = solver.probe(&Vector::zeros()).map_or(f64::NAN, |q| q.p);
        self.rows.push(vec![t, p]);
        if self.void_time.is_none() {
            let shepard = |x: &Vector<2>| solver.probe(x).map_or(0.0, |q| q.shepard);
            if core_defect(solver.fields().fluid, self.dx, &mut self.grid, shepard) {
                self.void_time = Some(t);
            }
        }
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let mut metrics = Default::default();
        if let Some(s) = solver {
            let (l, e) = invariants(s.fields().fluid);
            metrics = metric_map([
                ("angular_momentum_drift", drift(self.l0, l)),
                ("energy_drift", drift(self.e0, e)),
            ]);
            if let Some(t) = self.void_time {
                metrics.insert("void_time".into(), t);
            }
        }
        Outcome {
            metrics,
            curves: vec![Curve {
                file: "centre_pressure.csv",
                header: &["t", "p"],
                rows: std::mem::take(&mut self.rows),
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_series_solves_the_poisson_problem() {
        let p0 = initial_pressure(&Vector::zeros());
        assert!((p0 + 0.14734).abs() < 2e-5, "{p0}");
        assert!(initial_pressure(&Vector::<2>::new(0.5, 0.2)).abs() < 1e-12);
        assert!(initial_pressure(&Vector::<2>::new(0.1, -0.5)).abs() < 1e-12);
        let e = 1e-3;
        for (x, y) in [(0.0, 0.0), (0.2, -0.1), (-0.3, 0.25)] {
            let p = |dx: f64, dy: f64| initial_pressure(&Vector::<2>::new(x + dx, y + dy));
            let lap =
                (p(e, 0.0) + p(-e, 0.0) + p(0.0, e) + p(0.0, -e) - 4.0 * p(0.0, 0.0)) / (e * e);
            assert!(
                (lap - 2.0 * RHO0 * OMEGA * OMEGA).abs() < 0.02,
                "lap {lap} at ({x}, {y})"
            );
        }
    }

    #[test]
    fn scene_rotates_and_a_lattice_has_no_defect() {
        let p = Params::new("rotating-square", PARAMS, &[]).unwrap();
        let s = RotatingSquare.setup(&p, 20).unwrap();
        s.scene.validate().unwrap();
        let f = &s.scene.fluid;
        assert!(f.p.iter().all(|&p| p <= 0.0));
        let (l, _) = invariants(f);
        assert!(l < 0.0, "clockwise");
        let dx = s.scene.dx;
        let mut grid = core_grid(dx).unwrap();
        assert!(!core_defect(f, dx, &mut grid, |_| 1.0));
        assert!(core_defect(f, dx, &mut grid, |x| if x.norm() < 0.05 {
            0.2
        } else {
            1.0
        }));
        let mut paired = f.clone();
        let k = paired.x.iter().position(|x| x.norm() < 0.1).unwrap();
        let near = paired.x[k] + Vector::<2>::new(0.1 * dx, 0.0);
        paired.push(near, Vector::zeros(), 1.0, 0.0, 1.0);
        assert!(core_defect(&paired, dx, &mut grid, |_| 1.0));
    }
}
