//! dam-break: collapse of a water column a wide against the left wall of a tank 4a long
//! (Martin & Moyce 1952; Koshizuka & Oka 1996). The surge front is compared with Martin &
//! Moyce's Table 2 as it is (`front_rms`), after the time delay that fits it best
//! (`front_shift`, `front_rms_shifted`), and with the MPS front of Koshizuka & Oka
//! (`front_rms_mps`). `pressure_noise` measures the particle-to-particle scatter of the
//! pressure, as a mean over the run and at the end (issue 14: isph's pressures spanned +-1.5e5 Pa against a hydrostatic
//! scale of 2.9e3).
//!
//! Inviscid models with an instant release lead the experiment by a time offset (the gate's
//! removal), not a speed error: the MPS front leads the table by 0.25-0.3 in T at Z = 2-4 with the
//! same front speed. Hence the delay fit and the comparison with another inviscid model.
//!
//! How the simulated curve meets a reference: every metric goes through
//! [`rms_against`], which interpolates the recorded front `Z(T)` linearly between its samples
//! at each reference `T` and uses only the reference points inside the recorded time range.
//!
//! Both tables are for a column 2a high (n^2 = 2). With `--set aspect=N` (N != 2) the same
//! metrics still compare with them, there being no other table in `data/`: they then measure the
//! distance from the n^2 = 2 front, not an error.

use super::user_scene::{derived, export_case, ExportBlock, SceneLayout};
use super::{
    jitter, json_values, open_tank, pack_rows, perturb, surface_level, unpack_rows, Case, CaseInfo,
    Curve, Observer, ObserverState, Outcome, Setup, PERTURB_PARAM,
};
use crate::metrics::{noise_about_linear_fit, rms_against};
use crate::params::{ParamSpec, Params};
use crate::reference::{Table, KOSHIZUKA_OKA_MPS, MARTIN_MOYCE};
use anyhow::Result;
use sph_core::boundary::WallSlip;
use sph_core::geometry::lattice_box;
use sph_core::kernel::WendlandC2;
use sph_core::scene::fluid_from_positions;
use sph_core::{CellList, GridSpec, Kernel, Physics, Scene, Solver, Vector};
use std::collections::BTreeMap;

/// Density of water.
pub const RHO0: f64 = 1000.0;
/// Gravity.
pub const G: f64 = 9.81;
/// Column width a (m), Koshizuka & Oka (1996).
pub const A: f64 = 0.146;
/// Tank length over a.
pub const TANK_LENGTH: f64 = 4.0;
/// End time in `T = t sqrt(2 g / a)`: the front reaches the right wall (CASES.md).
pub const T_END: f64 = 3.3;
/// The walls rise this many tank heights (the tank is twice the column high). Past the front's
/// arrival the run-up jet on the right wall rises beyond the tank's height: with isph at N = 40
/// a splash particle crossed 4 a at t = 0.367 s (t sqrt(g/a) = 3.01) and left the domain, ending
/// the run that compares the back wall's residual height up to t sqrt(g/a) = 3 (issue 14).
pub const HEADROOM: f64 = 3.0;
/// `front_rms`, `front_rms_mps` and the delay fit use the reference points with `Z` below this.
pub const Z_MAX: f64 = 3.8;
/// The delay fit (`front_shift`) uses the Martin & Moyce points from this `T` on.
pub const SHIFT_T_MIN: f64 = 0.8;
/// The range of delays, in `T`, that the fit searches.
pub const SHIFT_RANGE: (f64, f64) = (0.0, 0.5);
/// A particle counts for the front when it has at least this many neighbours within
/// [`FRONT_RADIUS`] spacings (drops that broke away do not).
pub const FRONT_NEIGHBOURS: usize = 3;
/// Neighbour radius of the front test, in spacings.
pub const FRONT_RADIUS: f64 = 2.0;
/// The pressure noise: the RMS of the particle pressures about their local linear fit within
/// this many spacings (`metrics::noise_about_linear_fit`), over `rho0 g` times the column
/// height. A smooth pressure gives nearly zero; particle-to-particle scatter counts.
/// `pressure_noise` is its mean over the recorded samples, `pressure_noise_end` its value at
/// the end, when the front meets the right wall (the impact's first instant: one sample, and
/// in an incompressible model a pressure impulse over one step).
pub const NOISE_RADIUS: f64 = FRONT_RADIUS;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "aspect",
        default: "2",
        help: "column height over its width a",
    },
    ParamSpec {
        name: "nu",
        default: "0",
        help: "kinematic viscosity (m^2/s); 0: inviscid, the method's stabilisation only",
    },
    PERTURB_PARAM,
];

static INFO: CaseInfo = CaseInfo {
    name: "dam-break",
    summary: "water column collapse, surge front against Martin & Moyce (1952)",
    resolution: "particles across the column width a",
    default_resolution: 40,
    params: PARAMS,
    metrics: &[
        "front_rms",
        "front_rms_mps",
        "front_shift",
        "front_rms_shifted",
        "pressure_noise",
        "pressure_noise_end",
    ],
};

/// The dam-break case.
pub struct DamBreak;

/// Martin & Moyce Table 2 as `(T, Z)`.
pub fn martin_moyce() -> Vec<(f64, f64)> {
    let t = Table::parse(MARTIN_MOYCE).expect("data/martin_moyce_front_n2_a2.25.csv parses");
    t.rows.iter().map(|r| (r[0], r[1])).collect()
}

/// Koshizuka & Oka (1996) MPS front as `(T, Z)`.
pub fn koshizuka_oka_mps() -> Vec<(f64, f64)> {
    let t =
        Table::parse(KOSHIZUKA_OKA_MPS).expect("data/koshizuka_oka_1996_mps_front_n2.csv parses");
    t.rows.iter().map(|r| (r[0], r[1])).collect()
}

/// `front_rms`: RMS of the simulated `Z(T)` (interpolated) against Martin & Moyce for `Z < 3.8`,
/// no time shift, the initial row (T = 0, Z = 1, matched by construction) left out. Also
/// returns how many reference points fell inside the simulated time range.
pub fn front_rms(t: &[f64], z: &[f64]) -> (f64, usize) {
    let reference = martin_moyce()
        .into_iter()
        .filter(|&(tt, zz)| tt > 0.0 && zz < Z_MAX);
    rms_against(t, z, reference)
}

/// `front_rms_mps`: RMS of the simulated `Z(T)` against Koshizuka & Oka's MPS front for
/// `Z < 3.8`, no time shift; as [`front_rms`] (same interpolation, initial row T = 0 left out,
/// points outside the simulated time range left out), with the MPS table for reference.
pub fn front_rms_mps(t: &[f64], z: &[f64]) -> (f64, usize) {
    let reference = koshizuka_oka_mps()
        .into_iter()
        .filter(|&(tt, zz)| tt > 0.0 && zz < Z_MAX);
    rms_against(t, z, reference)
}

/// The best time delay of a simulated front and the RMS left after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayFit {
    /// The delay `s` in `T`: the simulated front is compared as `Z_sim(T - s)`, so a simulation
    /// that leads the experiment (reaches each `Z` earlier) has `s > 0`.
    pub delay: f64,
    /// RMS of `Z_sim(T_k - s) - Z_k` over the reference points at that delay.
    pub rms: f64,
    /// How many reference points it used (the same for every delay in the range).
    pub points: usize,
}

/// The delay `s` in `[lo, hi]` that minimises the RMS of `Z_sim(T_k - s) - Z_k` over the
/// reference points `(T_k, Z_k)`, `Z_sim` the linear interpolation of `(t, z)` (through
/// [`rms_against`], as every front metric).
///
/// The points used are those with `T_k - hi >= t[0]` and `T_k <= t[last]`, so that the same
/// points count at every delay; `None` when there is none (or `t` is empty).
///
/// Exact minimisation: between the breakpoints `s = T_k - t_i` every `Z_sim(T_k - s)` is linear
/// in `s`, so the mean square is a quadratic there; it is identified from its values at both
/// ends and the middle of each interval, and its vertex, when inside, is a candidate beside the
/// breakpoints and `lo`, `hi`. The least candidate wins, the smallest delay on a tie.
pub fn fit_delay(
    t: &[f64],
    z: &[f64],
    reference: &[(f64, f64)],
    lo: f64,
    hi: f64,
) -> Option<DelayFit> {
    let (&first, &last) = (t.first()?, t.last()?);
    let points: Vec<(f64, f64)> = reference
        .iter()
        .copied()
        .filter(|&(tk, _)| tk - hi >= first && tk - lo <= last)
        .collect();
    if points.is_empty() {
        return None;
    }
    let mean_square = |s: f64| {
        let (r, n) = rms_against(t, z, points.iter().map(|&(tk, zk)| (tk - s, zk)));
        debug_assert_eq!(n, points.len());
        r * r
    };
    let mut breaks: Vec<f64> = vec![lo, hi];
    for &(tk, _) in &points {
        breaks.extend(t.iter().map(|&ti| tk - ti).filter(|&s| s > lo && s < hi));
    }
    breaks.sort_by(f64::total_cmp);
    breaks.dedup();
    let mut candidates = breaks.clone();
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (f0, fm, f1) = (mean_square(a), mean_square(0.5 * (a + b)), mean_square(b));
        // f(x) = f0 + bx x + c x^2 on x = (s - a) / (b - a) in [0, 1].
        let c = 2.0 * (f1 - 2.0 * fm + f0);
        let bx = f1 - f0 - c;
        if c > 0.0 {
            let x = -bx / (2.0 * c);
            if x > 0.0 && x < 1.0 {
                candidates.push(a + x * (b - a));
            }
        }
    }
    candidates.sort_by(f64::total_cmp);
    let (delay, ms) = candidates.into_iter().map(|s| (s, mean_square(s))).fold(
        (f64::NAN, f64::INFINITY),
        |best, (s, m)| {
            if m < best.1 {
                (s, m)
            } else {
                best
            }
        },
    );
    Some(DelayFit {
        delay,
        // No finite candidate (a non-finite front): NaN, reported as null.
        rms: if delay.is_nan() { f64::NAN } else { ms.sqrt() },
        points: points.len(),
    })
}

/// `front_shift` and `front_rms_shifted`: [`fit_delay`] of the simulated front against Martin &
/// Moyce's points with `T >= 0.8` and `Z < 3.8`, over delays in [0, 0.5].
pub fn front_shift(t: &[f64], z: &[f64]) -> Option<DelayFit> {
    let reference: Vec<(f64, f64)> = martin_moyce()
        .into_iter()
        .filter(|&(tt, zz)| tt >= SHIFT_T_MIN && zz < Z_MAX)
        .collect();
    fit_delay(t, z, &reference, SHIFT_RANGE.0, SHIFT_RANGE.1)
}

/// Largest x of fluid particles with at least [`FRONT_NEIGHBOURS`] neighbours within
/// [`FRONT_RADIUS`] dx.
pub fn front_position(x: &[Vector<2>], dx: f64, grid: &mut CellList<2>) -> f64 {
    grid.build(x);
    let r = FRONT_RADIUS * dx;
    let mut front = f64::NEG_INFINITY;
    for xi in x {
        if xi[0] <= front {
            continue;
        }
        let mut n = 0usize;
        grid.for_each_neighbour(xi, x, r, |_, _, d| n += usize::from(d > 0.0));
        if n >= FRONT_NEIGHBOURS {
            front = xi[0];
        }
    }
    front
}

impl Case<2> for DamBreak {
    fn scene_file(&self, params: &Params, resolution: usize) -> Option<Result<String>> {
        export_case(self, params, resolution, |setup| {
            Ok(SceneLayout::walled_box(
                Vector::zeros(),
                Vector::<2>::new(derived(setup, "tank_length")?, derived(setup, "wall_top")?),
                vec!["left", "right", "bottom"],
                ExportBlock::hydrostatic(
                    Vector::zeros(),
                    Vector::<2>::new(A, derived(setup, "column_height")?),
                ),
            ))
        })
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, params: &Params, resolution: usize) -> Result<Setup<2>> {
        let aspect = params.f64_in("aspect", 0.1, 10.0)?;
        let nu = params.f64_in("nu", 0.0, 1.0)?;
        anyhow::ensure!(
            resolution >= 4,
            "dam-break needs a resolution of at least 4, got {resolution}"
        );
        let dx = A / resolution as f64;
        let column = (aspect * A / dx).round().max(1.0) * dx;
        let length = TANK_LENGTH * A;
        // The tank is twice the column high; its walls rise HEADROOM times that, so the run-up
        // on the right wall stays inside when a run goes on past the front's arrival.
        let height = 2.0 * column;
        let wall_top = HEADROOM * height;
        let mut pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(A, column), dx);
        jitter(&mut pts, perturb(params)?, dx, None);
        let fluid = fluid_from_positions(
            &pts,
            dx,
            RHO0,
            |_| Vector::zeros(),
            |x| RHO0 * G * (column - x[1]),
        );
        let tank = open_tank(length, wall_top, dx, RHO0);
        let u_ref = (2.0 * G * column).sqrt();
        let c0 = 10.0 * u_ref;
        let time_scale = (A / (2.0 * G)).sqrt();
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: tank.domain_min,
            domain_max: tank.domain_max,
            dx,
            rho0: RHO0,
            c0,
            background_pressure: 0.0,
            u_ref,
            physics: Physics {
                gravity: Some(Vector::<2>::new(0.0, -G)),
                viscosity: (nu > 0.0).then_some(nu),
                // Inviscid: the walls exert no shear.
                wall_slip: if nu > 0.0 {
                    WallSlip::NoSlip
                } else {
                    WallSlip::FreeSlip
                },
                walls: true,
                free_surface: true,
                outflow: super::OpenTank::<2>::outflow(),
                ..Default::default()
            },
            fluid,
            walls: tank.walls,
            t_end: T_END * time_scale,
        };
        let mut derived = json_values([
            ("c0", c0),
            ("g", G),
            ("rho0", RHO0),
            ("dx", dx),
            ("a", A),
            ("column_height", column),
            ("tank_length", length),
            ("tank_height", height),
            ("wall_top", wall_top),
            ("u_ref", u_ref),
        ]);
        derived.insert(
            "wall_slip".into(),
            format!("{:?}", scene.physics.wall_slip).into(),
        );
        let spec = GridSpec::new(
            tank.domain_min,
            tank.domain_max,
            FRONT_RADIUS * dx,
            [false, false],
        )?;
        let observer = SurgeObserver {
            dx,
            column,
            height,
            grid: CellList::new(spec),
            noise_kernel: Kernel::new(0.5 * NOISE_RADIUS * dx),
            front: Vec::new(),
            wall: Vec::new(),
            noise: Vec::new(),
        };
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(observer),
        })
    }
}

/// Records the front (`front.csv`), the water height on the left wall (`height.csv`) and the
/// pressure noise (`pressure_noise.csv`).
struct SurgeObserver {
    dx: f64,
    /// The column's initial height (`rho0 g column` scales the pressure).
    column: f64,
    height: f64,
    /// Built on the fluid at each record (by [`front_position`]), used by the noise too.
    grid: CellList<2>,
    /// The weight of the pressure noise's fit: Wendland C2 of support [`NOISE_RADIUS`] dx.
    noise_kernel: Kernel<WendlandC2, 2>,
    front: Vec<Vec<f64>>,
    wall: Vec<Vec<f64>>,
    noise: Vec<Vec<f64>>,
}

impl SurgeObserver {
    /// The pressure noise of the present state over `rho0 g column` ([`NOISE_RADIUS`]);
    /// `self.grid` must be built on the present positions.
    fn pressure_noise(&self, solver: &dyn Solver<2>) -> Option<f64> {
        let fluid = &solver.fields().fluid;
        noise_about_linear_fit(&self.noise_kernel, &fluid.x, &fluid.p, &self.grid)
            .map(|n| n / (RHO0 * G * self.column))
    }
}

impl Observer<2> for SurgeObserver {
    fn save(&self) -> ObserverState {
        vec![
            pack_rows("front", &self.front),
            pack_rows("wall", &self.wall),
            pack_rows("noise", &self.noise),
        ]
    }

    fn load(&mut self, state: &ObserverState) -> Result<()> {
        self.front = unpack_rows(state, "front")?;
        self.wall = unpack_rows(state, "wall")?;
        self.noise = unpack_rows(state, "noise")?;
        Ok(())
    }

    fn record(&mut self, solver: &dyn Solver<2>) {
        let t = solver.time();
        let x_front = front_position(&solver.fields().fluid.x, self.dx, &mut self.grid);
        self.front.push(vec![t * (2.0 * G / A).sqrt(), x_front / A]);
        // On the first fluid column, half a spacing off the wall.
        let probe = |x: &Vector<2>| solver.probe(x);
        let h = surface_level(
            probe,
            Vector::<2>::new(0.5 * self.dx, 0.0),
            1,
            self.height,
            0.25 * self.dx,
        );
        self.wall.push(vec![t * (G / A).sqrt(), h / (2.0 * A)]);
        if let Some(noise) = self.pressure_noise(solver) {
            self.noise.push(vec![t * (2.0 * G / A).sqrt(), noise]);
        }
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let mut metrics = BTreeMap::new();
        if solver.is_some() {
            let t: Vec<f64> = self.front.iter().map(|r| r[0]).collect();
            let z: Vec<f64> = self.front.iter().map(|r| r[1]).collect();
            let (rms, used) = front_rms(&t, &z);
            if used > 0 {
                metrics.insert("front_rms".to_string(), rms);
            }
            let (rms_mps, used_mps) = front_rms_mps(&t, &z);
            if used_mps > 0 {
                metrics.insert("front_rms_mps".to_string(), rms_mps);
            }
            if let Some(fit) = front_shift(&t, &z) {
                metrics.insert("front_shift".to_string(), fit.delay);
                metrics.insert("front_rms_shifted".to_string(), fit.rms);
            }
        }
        if let Some(solver) = solver {
            self.grid.build(&solver.fields().fluid.x);
            if let Some(noise) = self.pressure_noise(solver) {
                metrics.insert("pressure_noise_end".to_string(), noise);
            }
            if !self.noise.is_empty() {
                let mean = self.noise.iter().map(|r| r[1]).sum::<f64>() / self.noise.len() as f64;
                metrics.insert("pressure_noise".to_string(), mean);
            }
        }
        let curves = vec![
            Curve {
                file: "front.csv",
                header: &["T", "Z"],
                rows: std::mem::take(&mut self.front),
            },
            Curve {
                file: "height.csv",
                header: &["tau", "H"],
                rows: std::mem::take(&mut self.wall),
            },
            Curve {
                file: "pressure_noise.csv",
                header: &["T", "noise"],
                rows: std::mem::take(&mut self.noise),
            },
        ];
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::interpolate;

    #[test]
    fn reference_loads_and_rms_measures_a_shift() {
        let mm = martin_moyce();
        assert_eq!(mm.len(), 16);
        assert_eq!(mm[0], (0.0, 1.0));
        let used: Vec<_> = mm.iter().filter(|&&(t, z)| t > 0.0 && z < Z_MAX).collect();
        assert_eq!(used.len(), 13);
        // The table itself as the simulated curve: zero; shifted by 0.1 in Z: 0.1.
        let (t, z): (Vec<f64>, Vec<f64>) = mm.iter().copied().unzip();
        assert_eq!(front_rms(&t, &z), (0.0, 13));
        let z2: Vec<f64> = z.iter().map(|v| v + 0.1).collect();
        let (r, n) = front_rms(&t, &z2);
        assert!((r - 0.1).abs() < 1e-12 && n == 13);
        // A run that stopped at T = 1: only the points before it.
        assert_eq!(front_rms(&t[..4], &z[..4]).1, 3);
    }

    #[test]
    fn rms_against_the_mps_front() {
        let mps = koshizuka_oka_mps();
        assert_eq!(mps.len(), 18);
        // The MPS table itself: zero over its 16 points with 0 < T and Z < 3.8.
        let (t, z): (Vec<f64>, Vec<f64>) = mps.iter().copied().unzip();
        assert_eq!(front_rms_mps(&t, &z), (0.0, 16));
        // Offset by a constant in Z: that constant.
        let z2: Vec<f64> = z.iter().map(|v| v - 0.07).collect();
        let (r, n) = front_rms_mps(&t, &z2);
        assert!((r - 0.07).abs() < 1e-12 && n == 16, "{r} {n}");
        // The MPS front against Martin & Moyce, for the record: no shift 0.30 over the 12 points
        // that its T range (to 2.943) covers; delayed, 0.2559 and RMS 0.0353 over 11 points
        // (issue 14: 0.255 and 0.034).
        let (r, n) = front_rms(&t, &z);
        assert!((r - 0.30).abs() < 0.01 && n == 12, "{r} {n}");
        let fit = front_shift(&t, &z).unwrap();
        assert_eq!(fit.points, 11);
        assert!((fit.delay - 0.2559).abs() < 1e-3, "{fit:?}");
        assert!((fit.rms - 0.0353).abs() < 1e-3, "{fit:?}");
    }

    /// A smooth front-like curve: Z = 1 at T = 0, speed rising towards 1.3.
    fn smooth_front(tt: f64) -> f64 {
        1.0 + 1.3 * tt * tt / (1.0 + tt)
    }

    #[test]
    fn delay_fit_recovers_a_known_delay() {
        // A simulation that leads a known curve by 0.237: Z_sim(T) = f(T + 0.237), sampled every
        // 0.005 to T = 3.3 (as a run records it); the reference is f at 15 points from T = 0.8.
        let t: Vec<f64> = (0..=660).map(|k| k as f64 * 0.005).collect();
        let lead = 0.237;
        let z: Vec<f64> = t.iter().map(|&tt| smooth_front(tt + lead)).collect();
        let reference: Vec<(f64, f64)> = (0..15)
            .map(|k| 0.8 + 0.17 * k as f64)
            .map(|tt| (tt, smooth_front(tt)))
            .collect();
        let fit = fit_delay(&t, &z, &reference, 0.0, 0.5).unwrap();
        assert_eq!(fit.points, 15);
        assert!((fit.delay - lead).abs() < 1e-3, "{fit:?}");
        assert!(fit.rms < 1e-4, "{fit:?}");
        // No lead: zero delay; a lead past the range: the range's end, with a residual.
        let fit = fit_delay(
            &t,
            &t.iter().map(|&v| smooth_front(v)).collect::<Vec<_>>(),
            &reference,
            0.0,
            0.5,
        )
        .unwrap();
        assert!(fit.delay.abs() < 1e-3 && fit.rms < 1e-4, "{fit:?}");
        let z9: Vec<f64> = t.iter().map(|&tt| smooth_front(tt + 0.9)).collect();
        let fit = fit_delay(&t, &z9, &reference, 0.0, 0.5).unwrap();
        assert!(fit.delay == 0.5 && fit.rms > 0.1, "{fit:?}");
        // Martin & Moyce's own curve led by 0.255 (its table, linear between rows, sampled every
        // 0.005): front_shift finds 0.255 over its 12 points with T >= 0.8 and Z < 3.8.
        let mm = martin_moyce();
        let (mt, mz): (Vec<f64>, Vec<f64>) = mm.iter().copied().unzip();
        let z_mm: Vec<f64> = t
            .iter()
            .map(|&tt| interpolate(&mt, &mz, (tt + 0.255).min(3.33)).unwrap())
            .collect();
        let fit = front_shift(&t, &z_mm).unwrap();
        assert_eq!(fit.points, 12);
        assert!(
            (fit.delay - 0.255).abs() < 1e-3 && fit.rms < 1e-3,
            "{fit:?}"
        );
        // A run too short for any point: no fit.
        assert_eq!(front_shift(&t[..100], &z[..100]), None);
    }

    #[test]
    fn scene_is_valid_and_front_ignores_loose_drops() {
        let p = Params::new("dam-break", PARAMS, &[]).unwrap();
        let s = DamBreak.setup(&p, 10).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        assert_eq!(sc.fluid.len(), 10 * 20);
        assert!(sc.physics.walls && sc.physics.free_surface && sc.physics.gravity.is_some());
        assert!(sc.physics.viscosity.is_none());
        assert_eq!(sc.physics.wall_slip, WallSlip::FreeSlip);
        assert!(sc.c0 >= 10.0 * (2.0 * G * 2.0 * A).sqrt() - 1e-9);
        assert!((sc.t_end * (2.0 * G / A).sqrt() - T_END).abs() < 1e-12);
        let dx = sc.dx;
        // The walls rise HEADROOM tank heights (4 a at aspect 2), and the domain with them.
        let wall_top = sc.walls.x.iter().map(|x| x[1]).fold(f64::MIN, f64::max);
        assert!(
            wall_top > HEADROOM * 4.0 * A - dx,
            "walls end at {wall_top}"
        );
        assert!(sc.domain_max[1] >= wall_top);
        let spec = GridSpec::new(
            sc.domain_min,
            sc.domain_max,
            FRONT_RADIUS * dx,
            [false, false],
        )
        .unwrap();
        let mut grid = CellList::new(spec);
        let mut x = sc.fluid.x.clone();
        assert!((front_position(&x, dx, &mut grid) - (A - 0.5 * dx)).abs() < 1e-12);
        x.push(Vector::<2>::new(3.0 * A, 0.5 * dx));
        assert!((front_position(&x, dx, &mut grid) - (A - 0.5 * dx)).abs() < 1e-12);
        let p = Params::new(
            "dam-break",
            PARAMS,
            &[("aspect".into(), "1".into()), ("nu".into(), "1e-6".into())],
        )
        .unwrap();
        let s = DamBreak.setup(&p, 10).unwrap();
        assert_eq!(s.scene.fluid.len(), 100);
        assert_eq!(s.scene.physics.viscosity, Some(1e-6));
        assert_eq!(s.scene.physics.wall_slip, WallSlip::NoSlip);
    }
}
