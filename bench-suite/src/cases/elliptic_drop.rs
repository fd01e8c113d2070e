//! elliptic-drop: a circular drop in a linear straining flow stretches into an ellipse
//! (Monaghan 1994, J. Comput. Phys. 110:399). The flow stays `u = -A x`, `v = A y` with
//! semi-axes `a` and `1/a`, `dA/dt = A^2 (a^4 - 1)/(a^4 + 1)`, `da/dt = -a A`.

use super::{json_values, metric_map, Case, CaseInfo, Curve, Observer, Outcome, Setup};
use crate::metrics::rms;
use crate::params::{ParamSpec, Params};
use anyhow::Result;
use sph_core::diagnostics::integrals;
use sph_core::geometry::lattice_sphere;
use sph_core::scene::fluid_from_positions;
use sph_core::{ParticleSet, Physics, Scene, Solver, Vector};
use std::collections::BTreeMap;

/// Density.
pub const RHO0: f64 = 1.0;
/// Drop radius.
pub const RADIUS: f64 = 1.0;
/// Initial strain rate A0 (1/s).
pub const A0: f64 = 100.0;
/// Sound speed (Monaghan 1994).
pub const C0: f64 = 1400.0;
/// End time.
pub const T_END: f64 = 0.0076;
/// Step of the reference RK4 integration.
pub const ODE_DT: f64 = 1e-7;
/// Half extent of the domain on x and y: the drop reaches b = 1.94 at the default end time;
/// the margin lets `--t-end` run about twice as long.
pub const DOMAIN: [f64; 2] = [1.5, 4.0];

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "elliptic-drop",
    summary: "circular drop stretched by a straining flow, semi-axis ODE (Monaghan 1994)",
    resolution: "particles across the radius",
    default_resolution: 40,
    params: PARAMS,
    metrics: &["semi_axis_error", "shape_rms", "energy_drift"],
};

/// The elliptic-drop case.
pub struct EllipticDrop;

/// State of the drop ODE: semi-axis ratio `a` (x semi-axis over R) and strain rate `A`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DropState {
    /// x semi-axis over R (y semi-axis over R is 1/a).
    pub a: f64,
    /// Strain rate (1/s).
    pub strain: f64,
}

impl DropState {
    /// The state at t = 0.
    pub const INITIAL: DropState = DropState { a: 1.0, strain: A0 };

    fn rate(&self) -> DropState {
        let a4 = self.a.powi(4);
        DropState {
            a: -self.a * self.strain,
            strain: self.strain * self.strain * (a4 - 1.0) / (a4 + 1.0),
        }
    }

    fn plus(&self, k: &DropState, s: f64) -> DropState {
        DropState {
            a: self.a + s * k.a,
            strain: self.strain + s * k.strain,
        }
    }

    /// One classical Runge-Kutta step of size `dt`.
    pub fn rk4(&self, dt: f64) -> DropState {
        let k1 = self.rate();
        let k2 = self.plus(&k1, 0.5 * dt).rate();
        let k3 = self.plus(&k2, 0.5 * dt).rate();
        let k4 = self.plus(&k3, dt).rate();
        DropState {
            a: self.a + dt / 6.0 * (k1.a + 2.0 * k2.a + 2.0 * k3.a + k4.a),
            strain: self.strain
                + dt / 6.0 * (k1.strain + 2.0 * k2.strain + 2.0 * k3.strain + k4.strain),
        }
    }

    /// Centre pressure `p_c = rho a^2 (A^2 - dA/dt) / 2` (`p = p_c (1 - x^2/a^2 - y^2 a^2)`).
    pub fn centre_pressure(&self) -> f64 {
        0.5 * RHO0 * self.a * self.a * (self.strain * self.strain - self.rate().strain)
    }
}

/// The ODE solution, integrated with RK4 at [`ODE_DT`] and extended on demand; a time between
/// two nodes is reached by one RK4 step from the node below.
#[derive(Clone, Debug)]
pub struct DropOde {
    nodes: Vec<DropState>,
}

impl Default for DropOde {
    fn default() -> Self {
        Self {
            nodes: vec![DropState::INITIAL],
        }
    }
}

impl DropOde {
    /// The state at time `t >= 0`.
    pub fn at(&mut self, t: f64) -> DropState {
        let k = (t.max(0.0) / ODE_DT).floor() as usize;
        while self.nodes.len() <= k {
            let last = *self.nodes.last().expect("at least the initial node");
            self.nodes.push(last.rk4(ODE_DT));
        }
        self.nodes[k].rk4(t - k as f64 * ODE_DT)
    }
}

/// Distance from the point `(x, y)` to the ellipse of semi-axes `ex` (on x) and `ey` (on y),
/// centred at the origin: the nearest point is found by bisection on the Lagrange parameter
/// (monotone in the first quadrant), so it converges for every point, inside or out.
pub fn distance_to_ellipse(ex: f64, ey: f64, x: f64, y: f64) -> f64 {
    // Work in the first quadrant with the major axis first.
    let (e0, e1, p0, p1) = if ex >= ey {
        (ex, ey, x.abs(), y.abs())
    } else {
        (ey, ex, y.abs(), x.abs())
    };
    if p1 > 0.0 {
        if p0 > 0.0 {
            // Nearest point q_i = e_i^2 p_i / (e_i^2 + s); find s with sum (q_i / e_i)^2 = 1.
            let f = |s: f64| {
                (e0 * p0 / (e0 * e0 + s)).powi(2) + (e1 * p1 / (e1 * e1 + s)).powi(2) - 1.0
            };
            let (mut lo, mut hi) = (
                -e1 * e1 + e1 * p1,
                -e1 * e1 + (e0 * e0 * p0 * p0 + e1 * e1 * p1 * p1).sqrt(),
            );
            if f(lo) < 0.0 {
                lo = -e1 * e1;
            }
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid == lo || mid == hi {
                    break;
                }
                if f(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let s = 0.5 * (lo + hi);
            let q0 = e0 * e0 * p0 / (e0 * e0 + s);
            let q1 = e1 * e1 * p1 / (e1 * e1 + s);
            ((q0 - p0).powi(2) + (q1 - p1).powi(2)).sqrt()
        } else {
            (p1 - e1).abs()
        }
    } else {
        // On the major axis: the nearest point leaves the axis when the point is close to the centre.
        let (num, den) = (e0 * p0, e0 * e0 - e1 * e1);
        if num < den {
            let c = num / den;
            let (q0, q1) = (e0 * c, e1 * (1.0 - c * c).sqrt());
            ((q0 - p0).powi(2) + q1 * q1).sqrt()
        } else {
            (p0 - e0).abs()
        }
    }
}

/// The initial data that the metrics follow, by particle id.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Largest initial |y| (the particle on the y axis rides the semi-axis: y = y0 / a).
    pub y0_max: f64,
    /// Initial distance from the centre, by particle id.
    pub r0: Vec<f64>,
    /// Particles in the outer ring (initial radius within dx of the outermost).
    pub outer: Vec<bool>,
    /// Initial kinetic energy.
    pub kinetic0: f64,
}

impl Reference {
    /// From the initial fluid set.
    pub fn new(fluid: &ParticleSet<2>, dx: f64) -> Self {
        let n = fluid.len();
        let mut r0 = vec![0.0; n];
        for i in 0..n {
            r0[fluid.id[i] as usize] = fluid.x[i].norm();
        }
        let r_max = r0.iter().copied().fold(0.0, f64::max);
        Self {
            y0_max: fluid.x.iter().map(|x| x[1].abs()).fold(0.0, f64::max),
            outer: r0.iter().map(|&r| r > r_max - dx).collect(),
            r0,
            kinetic0: integrals(fluid, 0.0, RHO0, None).kinetic,
        }
    }

    /// The measured y semi-axis over R: largest |y| over its initial value.
    pub fn semi_axis(&self, fluid: &ParticleSet<2>) -> f64 {
        fluid.x.iter().map(|x| x[1].abs()).fold(0.0, f64::max) / self.y0_max
    }

    /// The metrics of CASES.md for `fluid` when the exact drop has x semi-axis ratio `a`.
    pub fn metrics(&self, fluid: &ParticleSet<2>, a: f64) -> BTreeMap<String, f64> {
        let b = 1.0 / a;
        let semi_axis_error = (self.semi_axis(fluid) - b).abs() / b;
        // Each outer particle against the exact ellipse through its own initial radius.
        let dists = (0..fluid.len())
            .filter(|&i| self.outer[fluid.id[i] as usize])
            .map(|i| {
                let r = self.r0[fluid.id[i] as usize];
                distance_to_ellipse(r * a, r * b, fluid.x[i][0], fluid.x[i][1])
            });
        let shape_rms = rms(dists) / b;
        let kinetic = integrals(fluid, 0.0, RHO0, None).kinetic;
        let energy_drift = (kinetic - self.kinetic0).abs() / self.kinetic0;
        metric_map([
            ("semi_axis_error", semi_axis_error),
            ("shape_rms", shape_rms),
            ("energy_drift", energy_drift),
        ])
    }
}

impl Case<2> for EllipticDrop {
    /// WCSPH: the velocity divergence renormalised where the free surface cuts the kernel
    /// (N = 40: semi_axis_error 0.0076 with it, 0.021 without; energy_drift 0.027 with it,
    /// 0.005 without).
    fn default_options(&self, variant: &str) -> &'static [(&'static str, &'static str)] {
        match variant {
            "wcsph" => &[("div_correction", "on")],
            // Measured at N = 40: semi_axis_error 0.0060 and shape_rms 0.0125 with the plain
            // pressure gradient, against 0.017 and 0.010 with the renormalised one (the
            // solver default), whose correction at the free surface, where the support is
            // cut, works on surface pressures that sit half a spacing inside the surface.
            "isph" => &[("grad_correction", "false")],
            _ => &[],
        }
    }

    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<2>> {
        anyhow::ensure!(
            resolution >= 4,
            "elliptic-drop needs a resolution of at least 4, got {resolution}"
        );
        let dx = RADIUS / resolution as f64;
        let pts = lattice_sphere(Vector::<2>::zeros(), RADIUS, dx);
        let p_c = DropState::INITIAL.centre_pressure();
        let fluid = fluid_from_positions(
            &pts,
            dx,
            RHO0,
            |x| Vector::<2>::new(-A0 * x[0], A0 * x[1]),
            |x| p_c * (1.0 - x.norm_squared() / (RADIUS * RADIUS)),
        );
        let reference = Reference::new(&fluid, dx);
        let scene = Scene {
            name: INFO.name.into(),
            domain_min: Vector::<2>::new(-DOMAIN[0], -DOMAIN[1]),
            domain_max: Vector::<2>::new(DOMAIN[0], DOMAIN[1]),
            dx,
            rho0: RHO0,
            c0: C0,
            background_pressure: 0.0,
            u_ref: A0 * RADIUS,
            physics: Physics {
                free_surface: true,
                ..Default::default()
            },
            fluid,
            walls: ParticleSet::new(),
            t_end: T_END,
        };
        let derived = json_values([
            ("c0", C0),
            ("rho0", RHO0),
            ("dx", dx),
            ("a0", A0),
            ("p_centre", p_c),
            ("u_max", A0 * RADIUS),
        ]);
        let observer = DropObserver {
            reference,
            ode: DropOde::default(),
            rows: Vec::new(),
        };
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(observer),
        })
    }
}

/// Records `semi_axis.csv`; computes the metrics at the end.
struct DropObserver {
    reference: Reference,
    ode: DropOde,
    rows: Vec<Vec<f64>>,
}

impl Observer<2> for DropObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<2>) {
        let t = solver.time();
        let b = self.reference.semi_axis(solver.fields().fluid);
        self.rows.push(vec![t, b, 1.0 / self.ode.at(t).a]);
    }

    fn finish(&mut self, solver: Option<&dyn Solver<2>>) -> Outcome {
        let metrics = solver
            .map(|s| {
                self.reference
                    .metrics(s.fields().fluid, self.ode.at(s.time()).a)
            })
            .unwrap_or_default();
        let curves = vec![Curve {
            file: "semi_axis.csv",
            header: &["t", "b", "exact"],
            rows: std::mem::take(&mut self.rows),
        }];
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Table, ELLIPTIC_DROP_ODE};

    #[test]
    fn ode_matches_the_reference_table() {
        let table = Table::parse(ELLIPTIC_DROP_ODE).unwrap();
        let mut ode = DropOde::default();
        for r in &table.rows {
            let s = ode.at(r[0]);
            assert!(
                (s.a - r[1]).abs() < 1e-4,
                "a at t = {}: {} vs {}",
                r[0],
                s.a,
                r[1]
            );
            assert!((1.0 / s.a - r[2]).abs() < 1e-4, "b at t = {}", r[0]);
            assert!(
                (s.strain - r[3]).abs() / r[3] < 1e-4,
                "A at t = {}: {} vs {}",
                r[0],
                s.strain,
                r[3]
            );
            assert!(
                (s.centre_pressure() - r[4]).abs() / r[4] < 1e-4,
                "p_c at t = {}",
                r[0]
            );
        }
        // The kinetic energy of the exact flow, A^2 (a^2 + 1/a^2), is conserved.
        let e = |s: DropState| s.strain * s.strain * (s.a * s.a + 1.0 / (s.a * s.a));
        assert!((e(ode.at(T_END)) - e(DropState::INITIAL)).abs() / e(DropState::INITIAL) < 1e-9);
    }

    #[test]
    fn ellipse_distance_on_known_points() {
        // A circle: radial distance.
        assert!((distance_to_ellipse(1.0, 1.0, 0.3, 0.4) - 0.5).abs() < 1e-12);
        assert!((distance_to_ellipse(1.0, 1.0, 3.0, 4.0) - 4.0).abs() < 1e-12);
        // Points on the axes and on the curve.
        assert!((distance_to_ellipse(0.5, 2.0, 0.0, 2.5) - 0.5).abs() < 1e-12);
        assert!((distance_to_ellipse(0.5, 2.0, 0.9, 0.0) - 0.4).abs() < 1e-12);
        let t: f64 = 0.7;
        let (px, py) = (0.5 * t.cos(), 2.0 * t.sin());
        assert!(distance_to_ellipse(0.5, 2.0, px, py) < 1e-9);
        // Along the normal at that point, a small offset d is the distance.
        let n = Vector::<2>::new(px / 0.25, py / 4.0).normalize();
        let d = 0.01;
        assert!((distance_to_ellipse(0.5, 2.0, px + d * n[0], py + d * n[1]) - d).abs() < 1e-9);
        assert!((distance_to_ellipse(0.5, 2.0, px - d * n[0], py - d * n[1]) - d).abs() < 1e-9);
    }

    #[test]
    fn metrics_vanish_on_the_exact_flow_and_measure_a_stretch() {
        let p = Params::new("elliptic-drop", PARAMS, &[]).unwrap();
        let s = EllipticDrop.setup(&p, 20).unwrap();
        s.scene.validate().unwrap();
        assert!(
            s.scene.physics.free_surface
                && !s.scene.physics.walls
                && s.scene.physics.gravity.is_none()
        );
        assert!(s.scene.c0 >= 10.0 * s.scene.max_initial_speed());
        let reference = Reference::new(&s.scene.fluid, s.scene.dx);
        let st = DropOde::default().at(T_END);
        // Move every particle with the exact flow.
        let mut f = s.scene.fluid.clone();
        for i in 0..f.len() {
            let x = f.x[i];
            f.x[i] = Vector::<2>::new(x[0] * st.a, x[1] / st.a);
            f.v[i] = Vector::<2>::new(-st.strain * f.x[i][0], st.strain * f.x[i][1]);
        }
        let m = reference.metrics(&f, st.a);
        for (k, v) in &m {
            assert!(v.abs() < 1e-9, "{k} = {v}");
        }
        // Stretch y by 1 %: the semi-axis is off by 1 %, and each outer particle by the
        // normal component of its displacement, to first order.
        let normal_offsets: Vec<f64> = (0..f.len())
            .filter(|&i| reference.outer[f.id[i] as usize])
            .map(|i| {
                let (x, r) = (f.x[i], reference.r0[f.id[i] as usize]);
                let n = Vector::<2>::new(x[0] / (r * st.a).powi(2), x[1] * (st.a / r).powi(2))
                    .normalize();
                0.01 * x[1] * n[1]
            })
            .collect();
        let expected = rms(normal_offsets) * st.a;
        for x in &mut f.x {
            x[1] *= 1.01;
        }
        let m = reference.metrics(&f, st.a);
        assert!((m["semi_axis_error"] - 0.01).abs() < 1e-9, "{m:?}");
        assert!(
            (m["shape_rms"] - expected).abs() < 0.02 * expected,
            "{m:?} vs {expected}"
        );
    }
}
