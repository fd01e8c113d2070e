//! Sensors that a case or a scene places (CASES.md, Common rules): the wall pressure sensor
//! (a transducer on a wall face) and the height gauge (the water height on a vertical line).
//! Probes inside the fluid are [`crate::operators::shepard_probe`].
//!
//! - Wall pressure sensor: the Shepard interpolation over the fluid and the wall particles
//!   within the kernel support of the point, `p(x) = sum_k V_k p_k W(x - x_k) / sum_k V_k W`,
//!   the wall particles carrying the pressure extrapolated from the fluid (Adami, Hu & Adams
//!   2012; [`crate::boundary::extrapolate_one`]). This is how PySPH reads the SPHERIC
//!   pressures: half of the support of a point on the face lies in the wall, and without the
//!   wall particles the reading is that of the fluid a support away, late and low at an
//!   impact (a film one particle thick at the wall is all free surface).
//! - Height gauge: the highest point of a vertical line at which the fluid's kernel sum
//!   `sum_j V_j W(x - x_j)` reaches one half (the sum falls from 1 to 0 across a free surface,
//!   through 1/2 half a spacing above the top particle row).

use crate::boundary::{extrapolate_one, WallSlip};
use crate::eos::EquationOfState;
use crate::kernel::{Kernel, KernelShape};
use crate::neighbours::CellList;
use crate::particles::{ParticleSet, Vector};

/// The kernel sum at which a height gauge reads the surface.
pub const SURFACE_KERNEL_SUM: f64 = 0.5;

/// What a wall pressure sensor reads: the fluid and wall sets with their cell lists, the
/// kernel, the equation of state and the body acceleration of the wall extrapolation.
pub struct WallSensorInput<'a, K: KernelShape, const D: usize> {
    /// Fluid particles (`vol`, `p`, `rho`, `x`).
    pub fluid: &'a ParticleSet<D>,
    /// Cell list of the fluid.
    pub fluid_list: &'a CellList<D>,
    /// Wall particles (`vol`, `x`, `v`, optionally the acceleration field `a`).
    pub walls: &'a ParticleSet<D>,
    /// Cell list of the walls.
    pub wall_list: &'a CellList<D>,
    /// The smoothing kernel.
    pub kernel: &'a Kernel<K, D>,
    /// The equation of state (the rest state of a dry wall particle).
    pub eos: &'a EquationOfState,
    /// Gravity plus body force.
    pub accel: Option<Vector<D>>,
}

/// The wall pressure at `x` (see the module doc); `None` when neither a fluid particle nor a
/// wetted wall particle lies within the support (a dry sensor: the ambient pressure).
pub fn wall_pressure<K: KernelShape, const D: usize>(
    s: &WallSensorInput<'_, K, D>,
    x: &Vector<D>,
) -> Option<f64> {
    let support = s.kernel.support();
    let (fw, fp) =
        s.fluid_list
            .fold_neighbours(x, &s.fluid.x, support, (0.0, 0.0), |(sw, sp), j, _, r| {
                let wv = s.fluid.vol[j] * s.kernel.w(r);
                (sw + wv, sp + s.fluid.p[j] * wv)
            });
    let g = s.accel.unwrap_or_else(Vector::zeros);
    let wall_accel = s.walls.vector("a");
    let (ww, wp, wetted) = if s.walls.is_empty() {
        (0.0, 0.0, false)
    } else {
        s.wall_list.fold_neighbours(
            x,
            &s.walls.x,
            support,
            (0.0, 0.0, false),
            |(sw, sp, wet), w, _, r| {
                let a = wall_accel.map_or(g, |aw| g - aw[w]);
                // The slip condition changes the viscous velocity only, not the pressure.
                let state = extrapolate_one(
                    &s.walls.x[w],
                    &s.walls.v[w],
                    a,
                    s.fluid,
                    s.fluid_list,
                    s.kernel,
                    s.eos,
                    WallSlip::FreeSlip,
                );
                let wv = s.walls.vol[w] * s.kernel.w(r);
                (sw + wv, sp + state.p * wv, wet || state.wetted)
            },
        )
    };
    (fw > 0.0 || wetted).then(|| (fp + wp) / (fw + ww))
}

/// The height gauge on the line `base + s e_axis`, `s` in `[0, top]`: the largest `s` at which
/// `kernel_sum` reaches [`SURFACE_KERNEL_SUM`], found by scanning down from `top` in steps of
/// `step` and bisecting the last interval to `step / 1024`. 0 when the line is dry.
pub fn height_gauge<const D: usize>(
    kernel_sum: impl Fn(&Vector<D>) -> f64,
    base: Vector<D>,
    axis: usize,
    top: f64,
    step: f64,
) -> f64 {
    let wet = |s: f64| {
        let mut x = base;
        x[axis] += s;
        kernel_sum(&x) >= SURFACE_KERNEL_SUM
    };
    if wet(top) {
        return top;
    }
    let mut above = top;
    while above > 0.0 {
        let below = (above - step).max(0.0);
        if wet(below) {
            let (mut lo, mut hi) = (below, above);
            while hi - lo > step / 1024.0 {
                let mid = 0.5 * (lo + hi);
                if wet(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return 0.5 * (lo + hi);
        }
        above = below;
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{lattice_box, wall_layers_box};
    use crate::kernel::WendlandC2;
    use crate::neighbours::GridSpec;
    use crate::operators::shepard_probe;

    /// Water of depth `depth` at hydrostatic rest in an open box with walls on every side
    /// but the top: fluid and walls of spacing dx on their cell lists.
    struct Tank<const D: usize> {
        fluid: ParticleSet<D>,
        walls: ParticleSet<D>,
        fluid_list: CellList<D>,
        wall_list: CellList<D>,
        kernel: Kernel<WendlandC2, D>,
        eos: EquationOfState,
        accel: Vector<D>,
    }

    const RHO0: f64 = 1000.0;
    const G: f64 = 9.81;

    fn tank<const D: usize>(width: f64, depth: f64, dx: f64) -> Tank<D> {
        let eos = EquationOfState::tait(RHO0, 10.0 * (G * depth).sqrt(), 0.0);
        let mut max = Vector::<D>::from_element(width);
        max[D - 1] = depth;
        let mut fluid = ParticleSet::new();
        let vol = dx.powi(D as i32);
        for x in lattice_box(Vector::<D>::zeros(), max, dx) {
            let p = RHO0 * G * (depth - x[D - 1]);
            let rho = eos.density(p);
            fluid.push(x, Vector::zeros(), rho, p, rho * vol);
            let i = fluid.len() - 1;
            fluid.vol[i] = vol;
        }
        let mut sides = [[true, true]; D];
        sides[D - 1][1] = false;
        let mut walls = ParticleSet::new();
        for x in wall_layers_box(Vector::<D>::zeros(), max, dx, 4, sides) {
            walls.push(x, Vector::zeros(), RHO0, 0.0, RHO0 * vol);
            let w = walls.len() - 1;
            walls.vol[w] = vol;
        }
        let kernel = Kernel::<WendlandC2, D>::new(1.5 * dx);
        let mut lo = Vector::<D>::from_element(-4.0 * dx);
        lo[D - 1] = -4.0 * dx;
        let mut hi = Vector::<D>::from_element(width + 4.0 * dx);
        hi[D - 1] = 2.0 * depth;
        let spec = GridSpec::new(lo, hi, kernel.support(), [false; D]).unwrap();
        let mut fluid_list = CellList::new(spec.clone());
        fluid_list.build(&fluid.x);
        let mut wall_list = CellList::new(spec);
        wall_list.build(&walls.x);
        let mut accel = Vector::<D>::zeros();
        accel[D - 1] = -G;
        Tank {
            fluid,
            walls,
            fluid_list,
            wall_list,
            kernel,
            eos,
            accel,
        }
    }

    impl<const D: usize> Tank<D> {
        fn input(&self) -> WallSensorInput<'_, WendlandC2, D> {
            WallSensorInput {
                fluid: &self.fluid,
                fluid_list: &self.fluid_list,
                walls: &self.walls,
                wall_list: &self.wall_list,
                kernel: &self.kernel,
                eos: &self.eos,
                accel: Some(self.accel),
            }
        }
    }

    /// On a side wall and on the floor of a tank at rest the sensor reads the hydrostatic
    /// pressure at its point (the wall particles continue the linear profile); a fluid-only
    /// Shepard probe at the same point reads the pressure half a support into the fluid.
    fn reads_the_hydrostatic_pressure<const D: usize>(n: usize) {
        let (width, depth) = (0.5, 0.4);
        let dx = depth / n as f64;
        let t = tank::<D>(width, depth, dx);
        let input = t.input();
        let scale = RHO0 * G * depth;
        for k in 1..8 {
            let z = depth * k as f64 / 10.0;
            let mut x = Vector::<D>::from_element(0.5 * width);
            x[0] = 0.0; // on the face of the wall x = 0
            x[D - 1] = z;
            let exact = RHO0 * G * (depth - z);
            let p = wall_pressure(&input, &x).unwrap();
            // Exact but for the density variation of the Tait EOS in rho_f (below 1e-3).
            assert!(
                (p - exact).abs() < 2e-3 * scale,
                "{D}D z {z}: {p} vs {exact}"
            );
        }
        let mut floor = Vector::<D>::from_element(0.5 * width);
        floor[D - 1] = 0.0;
        let p = wall_pressure(&input, &floor).unwrap();
        assert!((p - scale).abs() < 2e-3 * scale, "{D}D floor: {p}");
        // The fluid-only probe at the floor reads about half a support above it.
        let q = shepard_probe(&floor, &t.fluid, &t.fluid_list, &t.kernel).unwrap();
        assert!(scale - q.p > 0.02 * scale, "{D}D fluid-only {}", q.p);
        // Above the water the sensor is dry.
        let mut dry = floor;
        dry[0] = 0.0;
        dry[D - 1] = depth + 2.0 * t.kernel.support();
        assert_eq!(wall_pressure(&input, &dry), None);
    }

    #[test]
    fn the_wall_sensor_reads_the_hydrostatic_pressure_in_2d_and_3d() {
        reads_the_hydrostatic_pressure::<2>(20);
        reads_the_hydrostatic_pressure::<3>(10);
    }

    /// The gauge of a tank at rest reads the depth to a small part of dx (the half level of
    /// the kernel sum lies half a spacing above the top row, which is the surface), and a dry
    /// line reads 0.
    fn gauge_reads_the_depth<const D: usize>(n: usize) {
        let (width, depth) = (0.5, 0.4);
        let dx = depth / n as f64;
        let t = tank::<D>(width, depth, dx);
        let sum = |x: &Vector<D>| {
            shepard_probe(x, &t.fluid, &t.fluid_list, &t.kernel).map_or(0.0, |q| q.shepard)
        };
        let base = Vector::<D>::from_element(0.5 * width);
        let mut base = base;
        base[D - 1] = 0.0;
        let h = height_gauge(sum, base, D - 1, 2.0 * depth, 0.5 * dx);
        assert!((h - depth).abs() < 0.1 * dx, "{D}D: {h} vs {depth}");
        let mut outside = base;
        // Beyond the support of the last fluid column (at width - dx / 2), inside the grid.
        outside[0] = width + 3.0 * dx;
        assert_eq!(
            height_gauge(sum, outside, D - 1, 2.0 * depth, 0.5 * dx),
            0.0
        );
    }

    #[test]
    fn the_height_gauge_reads_the_depth_in_2d_and_3d() {
        gauge_reads_the_depth::<2>(20);
        gauge_reads_the_depth::<3>(10);
    }
}
