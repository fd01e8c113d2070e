//! Riemann solvers for the barotropic (weakly compressible) Euler equations, `p = p(rho)`,
//! along the axis of a particle pair, for the flux methods (SPH-ALE: Vila 1999, Marongiu,
//! Leboeuf, Caro & Parkinson 2010; FVPM: Nestor et al. 2009).
//!
//! A problem is two [`Side`]s (density and the velocity component along the axis, from left
//! to right); the tangential velocity is transported by the mass flux and left to the caller
//! ([`Flux::upwind_left`]). Solvers ([`RiemannChoice`]):
//!
//! - **exact** (Toro 2009, ch. 4, with `p = p(rho)`: no contact wave): the star density solves
//!   `f_L(rho) + f_R(rho) + u_R - u_L = 0` with `f_K = sqrt((p - p_K)(1/rho_K - 1/rho))` across
//!   a shock (`rho > rho_K`, Rankine-Hugoniot) and `f_K = I(rho) - I(rho_K)` across a
//!   rarefaction, `I = int c / rho` ([`EquationOfState::riemann_invariant`]); the state at the
//!   interface is sampled from the wave pattern, fans included;
//! - **acoustic**: the linearised solver of SPH-ALE (Marongiu et al. 2010),
//!   `p* = (p_L + p_R)/2 + rho c (u_L - u_R)/2`, `u* = (u_L + u_R)/2 + (p_L - p_R)/(2 rho c)`
//!   with the mean impedance;
//! - **low-dissipation** (Zhang, Hu & Adams 2017): the acoustic solver with density-weighted
//!   averages and the dissipation of the pressure limited to compression,
//!   `p* = (rho_L p_R + rho_R p_L)/(rho_L + rho_R) + beta rho_L rho_R (u_L - u_R)/(rho_L + rho_R)`,
//!   `beta = min(eta max(u_L - u_R, 0), c)`, `eta = 3`, for viscous low-Mach flows;
//! - **hll** (Harten, Lax & van Leer 1983) and **rusanov** (local Lax-Friedrichs): fluxes
//!   from the two sides' fluxes with the wave-speed estimates `u -+ c`.
//!
//! The fluxes are those through an interface moving at `w` (the ALE frame velocity along
//! the axis): mass `rho (u - w)`, momentum `rho u (u - w) + p` (along the axis). The exact and
//! acoustic solvers are antisymmetric to the last bit: the problem seen from the other side
//! (sides swapped, axis and velocities reversed) gives the same density and the opposite
//! velocity and mass flux.

use crate::eos::EquationOfState;
use crate::options::Choice;

/// One side of a Riemann problem along the pair axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    /// Density.
    pub rho: f64,
    /// Velocity along the axis (left to right positive).
    pub u: f64,
}

impl Side {
    /// The side of a particle (density `rho`, pressure `p0`, `inv_c2 = 1 / c(rho)^2`) whose
    /// reconstructed pressure at the interface is `p`, as a density through the EOS
    /// linearised about the particle (exact for the linear EOS, second order for Tait,
    /// without its power), moving at `u` along the axis.
    #[inline(always)]
    pub fn linearised(rho: f64, p0: f64, inv_c2: f64, p: f64, u: f64) -> Self {
        Self {
            rho: rho + (p - p0) * inv_c2,
            u,
        }
    }

    /// The side seen along the reversed axis.
    #[inline]
    fn mirrored(self) -> Self {
        Self {
            rho: self.rho,
            u: -self.u,
        }
    }
}

/// The state at the interface: density, velocity along the axis, pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterfaceState {
    /// Density.
    pub rho: f64,
    /// Velocity along the axis.
    pub u: f64,
    /// Pressure.
    pub p: f64,
}

/// Fluxes through the interface, per unit area, along the axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flux {
    /// Mass flux `rho (u - w)`.
    pub mass: f64,
    /// Momentum flux along the axis, `rho u (u - w) + p`.
    pub momentum: f64,
    /// Whether the mass flows from left to right (the tangential velocity is the left one).
    pub upwind_left: bool,
}

/// Which Riemann solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RiemannChoice {
    /// Exact, with the barotropic EOS.
    #[default]
    Exact,
    /// Linearised (acoustic).
    Acoustic,
    /// Low-dissipation acoustic solver (Zhang, Hu & Adams 2017).
    LowDissipation,
    /// Harten-Lax-van Leer.
    Hll,
    /// Rusanov (local Lax-Friedrichs).
    Rusanov,
}

impl Choice for RiemannChoice {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "exact",
            RiemannChoice::Exact,
            "exact solver of the barotropic Euler equations (shocks and rarefactions)",
        ),
        (
            "acoustic",
            RiemannChoice::Acoustic,
            "linearised solver (Marongiu et al. 2010)",
        ),
        (
            "low-dissipation",
            RiemannChoice::LowDissipation,
            "acoustic with dissipation limited to compression (Zhang, Hu & Adams 2017)",
        ),
        (
            "hll",
            RiemannChoice::Hll,
            "Harten-Lax-van Leer (1983) with u -+ c wave speeds",
        ),
        (
            "rusanov",
            RiemannChoice::Rusanov,
            "Rusanov / local Lax-Friedrichs",
        ),
    ];
}
crate::choice_str!(RiemannChoice);

/// Newton iterations of the exact solver before it gives up on the tolerance.
const MAX_NEWTON: usize = 60;
/// Relative tolerance on the star density.
const NEWTON_TOL: f64 = 1e-14;
/// Smallest density the solvers return, as a fraction of rho0 (a near-vacuum).
const MIN_DENSITY_FRACTION: f64 = 1e-6;

/// `f_K(rho)` and its derivative: the velocity jump across the wave between `side` and a star
/// density `rho` (shock above `side.rho`, rarefaction below).
#[inline]
fn wave_function(eos: &EquationOfState, side: Side, rho: f64) -> (f64, f64) {
    if rho > side.rho {
        let dp = eos.pressure(rho) - eos.pressure(side.rho);
        let dv = 1.0 / side.rho - 1.0 / rho;
        let f = (dp * dv).sqrt();
        let c = eos.sound_speed(rho);
        let df = if f > 0.0 {
            (c * c * dv + dp / (rho * rho)) / (2.0 * f)
        } else {
            c / rho
        };
        (f, df)
    } else {
        (
            eos.riemann_invariant(rho) - eos.riemann_invariant(side.rho),
            eos.sound_speed(rho) / rho,
        )
    }
}

/// The exact star state (density, velocity) between the two waves.
pub fn exact_star(eos: &EquationOfState, left: Side, right: Side) -> (f64, f64) {
    let rho_min = MIN_DENSITY_FRACTION * eos.rho0();
    let du = right.u - left.u;
    // Start from the acoustic estimate.
    let guess = acoustic_state(eos, left, right);
    let mut rho = guess.rho.max(rho_min);
    for _ in 0..MAX_NEWTON {
        let (fl, dfl) = wave_function(eos, left, rho);
        let (fr, dfr) = wave_function(eos, right, rho);
        let g = fl + fr + du;
        let step = g / (dfl + dfr);
        let next = (rho - step).max(0.5 * rho).max(rho_min);
        let done = (next - rho).abs() <= NEWTON_TOL * rho;
        rho = next;
        if done {
            break;
        }
    }
    let (fl, _) = wave_function(eos, left, rho);
    let (fr, _) = wave_function(eos, right, rho);
    (rho, 0.5 * (left.u + right.u) + 0.5 * (fr - fl))
}

/// The state at `x / t = xi` on the left of the star velocity (`xi < u*`): the left state,
/// the left fan, or the star state.
fn sample_left(eos: &EquationOfState, left: Side, star: (f64, f64), xi: f64) -> (f64, f64) {
    let (rho_s, u_s) = star;
    if rho_s > left.rho {
        // Shock: speed from mass conservation.
        let s = (rho_s * u_s - left.rho * left.u) / (rho_s - left.rho);
        return if xi < s { (left.rho, left.u) } else { star };
    }
    let head = left.u - eos.sound_speed(left.rho);
    let tail = u_s - eos.sound_speed(rho_s);
    if xi <= head {
        return (left.rho, left.u);
    }
    if xi >= tail {
        return star;
    }
    // Inside the fan: u - c(rho) = xi with u = u_L - (I(rho) - I(rho_L)); the left side
    // of that is increasing as rho falls, so bisect on rho in (rho*, rho_L).
    let on_fan = |rho: f64| {
        left.u
            - (eos.riemann_invariant(rho) - eos.riemann_invariant(left.rho))
            - eos.sound_speed(rho)
    };
    let (mut lo, mut hi) = (rho_s, left.rho);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if on_fan(mid) > xi {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= NEWTON_TOL * hi {
            break;
        }
    }
    let rho = 0.5 * (lo + hi);
    (
        rho,
        left.u - (eos.riemann_invariant(rho) - eos.riemann_invariant(left.rho)),
    )
}

/// The exact solution at `x / t = xi` (the interface moving at `xi`).
pub fn exact_state(eos: &EquationOfState, left: Side, right: Side, xi: f64) -> InterfaceState {
    let star = exact_star(eos, left, right);
    let (rho, u) = if xi < star.1 {
        sample_left(eos, left, star, xi)
    } else {
        // The right half is the left half of the problem seen along the reversed axis.
        let (rho, u) = sample_left(eos, right.mirrored(), (star.0, -star.1), -xi);
        (rho, -u)
    };
    InterfaceState {
        rho,
        u,
        p: eos.pressure(rho),
    }
}

/// The linearised (acoustic) interface state of Marongiu et al. (2010).
#[inline(always)]
pub fn acoustic_state(eos: &EquationOfState, left: Side, right: Side) -> InterfaceState {
    let (pl, pr) = (eos.pressure(left.rho), eos.pressure(right.rho));
    let rho = 0.5 * (left.rho + right.rho);
    let c = 0.5 * (eos.sound_speed(left.rho) + eos.sound_speed(right.rho));
    let z = rho * c;
    let p = 0.5 * (pl + pr) + 0.5 * z * (left.u - right.u);
    let u = 0.5 * (left.u + right.u) + 0.5 * (pl - pr) / z;
    linearised_state(eos, left, right, p, u)
}

/// The interface state of a linearised solver with pressure `p` and velocity `u`: the
/// density from the EOS linearised about the mean density of the sides (`rho* = rho_m +
/// (p - p(rho_m)) / c(rho_m)^2`, second-order accurate in the jump like the solver itself,
/// and without the power of the Tait inverse); a near-vacuum is clamped.
#[inline(always)]
fn linearised_state(
    eos: &EquationOfState,
    left: Side,
    right: Side,
    p: f64,
    u: f64,
) -> InterfaceState {
    let rho_m = 0.5 * (left.rho + right.rho);
    let c_m = eos.sound_speed(rho_m);
    let rho = rho_m + (p - eos.pressure(rho_m)) / (c_m * c_m);
    let rho_min = MIN_DENSITY_FRACTION * eos.rho0();
    if rho < rho_min {
        return InterfaceState {
            rho: rho_min,
            u,
            p: eos.pressure(rho_min),
        };
    }
    InterfaceState { rho, u, p }
}

/// `eta` of the low-dissipation limiter (Zhang, Hu & Adams 2017).
pub const LOW_DISSIPATION_ETA: f64 = 3.0;

/// The interface state of the low-dissipation solver of Zhang, Hu & Adams (2017): the
/// acoustic solution with density-weighted averages, and the pressure dissipation
/// `beta (u_L - u_R)` kept only under compression, `beta = min(eta max(u_L - u_R, 0), c)`.
#[inline(always)]
pub fn low_dissipation_state(eos: &EquationOfState, left: Side, right: Side) -> InterfaceState {
    let (pl, pr) = (eos.pressure(left.rho), eos.pressure(right.rho));
    let c = 0.5 * (eos.sound_speed(left.rho) + eos.sound_speed(right.rho));
    let inv_sum = 1.0 / (left.rho + right.rho);
    let du = left.u - right.u;
    let beta = (LOW_DISSIPATION_ETA * du.max(0.0)).min(c);
    let p = (left.rho * pr + right.rho * pl) * inv_sum + beta * left.rho * right.rho * du * inv_sum;
    let u = (left.rho * left.u + right.rho * right.u) * inv_sum + (pl - pr) * inv_sum / c;
    linearised_state(eos, left, right, p, u)
}

/// The fluxes of an interface state through an interface moving at `w`.
#[inline(always)]
pub fn state_flux(s: &InterfaceState, w: f64) -> Flux {
    let rel = s.u - w;
    Flux {
        mass: s.rho * rel,
        momentum: s.rho * s.u * rel + s.p,
        upwind_left: rel >= 0.0,
    }
}

/// One side's own fluxes and conserved variables in the frame moving at `w`:
/// (mass flux, momentum flux, density, momentum, relative velocity, sound speed).
#[inline]
fn side_fluxes(eos: &EquationOfState, s: Side, w: f64) -> (f64, f64, f64, f64, f64, f64) {
    let rel = s.u - w;
    let p = eos.pressure(s.rho);
    (
        s.rho * rel,
        s.rho * s.u * rel + p,
        s.rho,
        s.rho * s.u,
        rel,
        eos.sound_speed(s.rho),
    )
}

/// The HLL flux (Harten, Lax & van Leer 1983) in the frame moving at `w`.
pub fn hll_flux(eos: &EquationOfState, left: Side, right: Side, w: f64) -> Flux {
    let (ml, pl, rl, ql, ul, cl) = side_fluxes(eos, left, w);
    let (mr, pr, rr, qr, ur, cr) = side_fluxes(eos, right, w);
    let sl = (ul - cl).min(ur - cr);
    let sr = (ul + cl).max(ur + cr);
    let (mass, momentum) = if sl >= 0.0 {
        (ml, pl)
    } else if sr <= 0.0 {
        (mr, pr)
    } else {
        let k = 1.0 / (sr - sl);
        (
            (sr * ml - sl * mr + sl * sr * (rr - rl)) * k,
            (sr * pl - sl * pr + sl * sr * (qr - ql)) * k,
        )
    };
    Flux {
        mass,
        momentum,
        upwind_left: mass >= 0.0,
    }
}

/// The Rusanov (local Lax-Friedrichs) flux in the frame moving at `w`.
pub fn rusanov_flux(eos: &EquationOfState, left: Side, right: Side, w: f64) -> Flux {
    let (ml, pl, rl, ql, ul, cl) = side_fluxes(eos, left, w);
    let (mr, pr, rr, qr, ur, cr) = side_fluxes(eos, right, w);
    let s = (ul.abs() + cl).max(ur.abs() + cr);
    let mass = 0.5 * (ml + mr) - 0.5 * s * (rr - rl);
    Flux {
        mass,
        momentum: 0.5 * (pl + pr) - 0.5 * s * (qr - ql),
        upwind_left: mass >= 0.0,
    }
}

/// The star pressure of the chosen solver, for a wall's partial Riemann problem (Marongiu
/// et al. 2010: only the pressure acts on a wall). HLL and Rusanov have no star state: the
/// acoustic one stands in for them.
#[inline]
pub fn star_pressure(choice: RiemannChoice, eos: &EquationOfState, left: Side, right: Side) -> f64 {
    match choice {
        RiemannChoice::Exact => eos.pressure(exact_star(eos, left, right).0),
        RiemannChoice::LowDissipation => low_dissipation_state(eos, left, right).p,
        RiemannChoice::Acoustic | RiemannChoice::Hll | RiemannChoice::Rusanov => {
            acoustic_state(eos, left, right).p
        }
    }
}

/// The flux of the chosen solver through an interface moving at `w`.
#[inline(always)]
pub fn flux(choice: RiemannChoice, eos: &EquationOfState, left: Side, right: Side, w: f64) -> Flux {
    match choice {
        RiemannChoice::Exact => state_flux(&exact_state(eos, left, right, w), w),
        RiemannChoice::Acoustic => state_flux(&acoustic_state(eos, left, right), w),
        RiemannChoice::LowDissipation => state_flux(&low_dissipation_state(eos, left, right), w),
        RiemannChoice::Hll => hll_flux(eos, left, right, w),
        RiemannChoice::Rusanov => rusanov_flux(eos, left, right, w),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [RiemannChoice; 5] = [
        RiemannChoice::Exact,
        RiemannChoice::Acoustic,
        RiemannChoice::LowDissipation,
        RiemannChoice::Hll,
        RiemannChoice::Rusanov,
    ];

    fn eoses() -> [EquationOfState; 2] {
        [
            EquationOfState::tait(1000.0, 20.0, 0.0),
            EquationOfState::linear(1000.0, 20.0, 0.0),
        ]
    }

    fn side(rho: f64, u: f64) -> Side {
        Side { rho, u }
    }

    #[test]
    fn equal_sides_give_the_physical_flux() {
        for eos in eoses() {
            let s = side(1003.0, 0.7);
            for choice in ALL {
                let f = flux(choice, &eos, s, s, 0.2);
                let (m, q) = (s.rho * 0.5, s.rho * 0.7 * 0.5 + eos.pressure(s.rho));
                assert!((f.mass - m).abs() < 1e-9 * m.abs(), "{choice}: {f:?}");
                assert!((f.momentum - q).abs() < 1e-9 * q.abs(), "{choice}: {f:?}");
                assert!(f.upwind_left);
            }
        }
    }

    #[test]
    fn the_exact_solver_satisfies_rankine_hugoniot_and_the_riemann_invariants() {
        for eos in eoses() {
            // Two shocks: the sides collide.
            let (l, r) = (side(1000.0, 2.0), side(1001.0, -1.5));
            let (rho, u) = exact_star(&eos, l, r);
            assert!(rho > r.rho && rho > l.rho);
            for (k, sign) in [(l, 1.0), (r, -1.0)] {
                let s = (rho * u - k.rho * k.u) / (rho - k.rho);
                let jump = rho * u * (u - s) + eos.pressure(rho)
                    - (k.rho * k.u * (k.u - s) + eos.pressure(k.rho));
                let scale = eos.pressure(rho) - eos.pressure(k.rho);
                assert!(
                    jump.abs() < 1e-9 * scale.abs(),
                    "momentum jump {jump} (side {sign})"
                );
            }
            // Two rarefactions: the sides separate; u + I and u - I are carried across.
            let (l, r) = (side(1000.0, -1.0), side(1000.0, 1.2));
            let (rho, u) = exact_star(&eos, l, r);
            assert!(rho < 1000.0);
            let inv = |rho: f64| eos.riemann_invariant(rho);
            assert!((u + inv(rho) - (l.u + inv(l.rho))).abs() < 1e-11);
            assert!((u - inv(rho) - (r.u - inv(r.rho))).abs() < 1e-11);
            // Inside the left fan u - c = xi.
            let xi = 0.5 * (l.u - eos.sound_speed(l.rho) + u - eos.sound_speed(rho));
            let st = exact_state(&eos, l, r, xi);
            assert!((st.u - eos.sound_speed(st.rho) - xi).abs() < 1e-9, "{st:?}");
            assert!((st.u + inv(st.rho) - (l.u + inv(l.rho))).abs() < 1e-11);
        }
    }

    #[test]
    fn a_symmetric_collision_with_the_linear_eos_has_its_closed_form_solution() {
        // Linear EOS, rho_L = rho_R = rho0, u_L = -u_R = U: the two shocks give
        // 2 c (rho* - rho0) / sqrt(rho* rho0) = 2 U, i.e. sqrt(rho*/rho0) = s with
        // s^2 - (U/c) s - 1 = 0; u* = 0 exactly.
        let (rho0, c, big_u) = (1000.0, 20.0, 3.0);
        let eos = EquationOfState::linear(rho0, c, 0.0);
        let (rho, u) = exact_star(&eos, side(rho0, big_u), side(rho0, -big_u));
        let m = big_u / c;
        let s = 0.5 * (m + (m * m + 4.0).sqrt());
        assert!((rho - rho0 * s * s).abs() < 1e-10 * rho0, "{rho}");
        assert_eq!(u, 0.0);
    }

    #[test]
    fn the_acoustic_solver_is_the_small_amplitude_limit_of_the_exact_one() {
        let eos = EquationOfState::tait(1000.0, 20.0, 0.0);
        let mut prev = f64::INFINITY;
        for eps in [1e-2, 1e-3] {
            let (l, r) = (
                side(1000.0 * (1.0 + eps), 20.0 * eps),
                side(1000.0, -10.0 * eps),
            );
            let ex = exact_state(&eos, l, r, 0.0);
            let ac = acoustic_state(&eos, l, r);
            // Relative to the pressure scale of the problem, rho0 c0^2 eps: the linearisation
            // error is second order in the amplitude, so this ratio falls like eps.
            let err = (ex.p - ac.p).abs() / (1000.0 * 400.0 * eps);
            assert!(err < prev * 0.15, "eps {eps}: {err} (previous {prev})");
            prev = err;
        }
        // Measured: 6.2e-3 at eps = 1e-2, 6.2e-4 at 1e-3.
        assert!(prev < 1e-3, "{prev}");
    }

    #[test]
    fn exact_and_acoustic_fluxes_are_antisymmetric_to_the_last_bit() {
        for eos in eoses() {
            for (l, r, w) in [
                (side(1000.3, 0.9), side(999.1, -0.4), 0.25),
                (side(1000.0, -1.0), side(1002.0, 1.5), -0.3),
                (side(1001.0, 30.0), side(1000.0, -35.0), 0.0),
            ] {
                for choice in [
                    RiemannChoice::Exact,
                    RiemannChoice::Acoustic,
                    RiemannChoice::LowDissipation,
                ] {
                    let a = flux(choice, &eos, l, r, w);
                    let b = flux(choice, &eos, r.mirrored(), l.mirrored(), -w);
                    assert_eq!(
                        a.mass.to_bits(),
                        (-b.mass).to_bits(),
                        "{choice} {l:?} {r:?}"
                    );
                    assert_eq!(a.momentum.to_bits(), b.momentum.to_bits(), "{choice}");
                }
                for choice in [RiemannChoice::Hll, RiemannChoice::Rusanov] {
                    let a = flux(choice, &eos, l, r, w);
                    let b = flux(choice, &eos, r.mirrored(), l.mirrored(), -w);
                    let scale = a.momentum.abs();
                    assert!((a.mass + b.mass).abs() < 1e-12 * scale, "{choice}");
                    assert!((a.momentum - b.momentum).abs() < 1e-12 * scale, "{choice}");
                }
            }
        }
    }

    #[test]
    fn the_star_pressure_of_a_mirrored_wall_problem() {
        // The fluid moving into a wall at u: the acoustic star pressure rises by rho c u;
        // moving along it (no normal velocity) there is no rise.
        let eos = EquationOfState::linear(1000.0, 20.0, 0.0);
        let p = star_pressure(
            RiemannChoice::Acoustic,
            &eos,
            side(1000.0, 0.1),
            side(1000.0, -0.1),
        );
        assert!((p - 1000.0 * 20.0 * 0.1).abs() < 1e-9, "{p}");
        for choice in ALL {
            let p = star_pressure(choice, &eos, side(1000.2, 0.0), side(1000.2, 0.0));
            assert!((p - eos.pressure(1000.2)).abs() < 1e-9, "{choice}: {p}");
        }
        let ex = star_pressure(
            RiemannChoice::Exact,
            &eos,
            side(1000.0, 0.1),
            side(1000.0, -0.1),
        );
        assert!((ex - p).abs() < 0.01 * p.abs().max(2000.0), "{ex} {p}");
    }

    #[test]
    fn the_low_dissipation_solver_dissipates_only_under_compression() {
        let eos = EquationOfState::tait(1000.0, 20.0, 0.0);
        let (pl, pr) = (eos.pressure(1000.4), eos.pressure(1000.1));
        // Expansion (u_L < u_R): the density-weighted mean pressure, no dissipation.
        let (l, r) = (side(1000.4, -0.2), side(1000.1, 0.3));
        let st = low_dissipation_state(&eos, l, r);
        let mean = (l.rho * pr + r.rho * pl) / (l.rho + r.rho);
        assert!((st.p - mean).abs() < 1e-9 * mean.abs(), "{st:?}");
        // Compression: p* above the mean by beta rho (u_L - u_R) / 2, with beta = 3 du
        // while that stays below c, so less than the acoustic solver's rho c du / 2.
        let (l, r) = (side(1000.4, 0.2), side(1000.1, -0.1));
        let st = low_dissipation_state(&eos, l, r);
        let ac = acoustic_state(&eos, l, r);
        let mean = (l.rho * pr + r.rho * pl) / (l.rho + r.rho);
        let expect = mean + 3.0 * 0.3 * l.rho * r.rho * 0.3 / (l.rho + r.rho);
        assert!(
            (st.p - expect).abs() < 1e-6 * expect,
            "{} vs {expect}",
            st.p
        );
        assert!(st.p < ac.p);
        // The interface velocity: the density-weighted mean plus the acoustic pressure term
        // (it differs from the acoustic solver's arithmetic mean by
        // (rho_L - rho_R)(u_L - u_R) / (2 (rho_L + rho_R)) = 2.2e-5 here).
        let c = 0.5 * (eos.sound_speed(l.rho) + eos.sound_speed(r.rho));
        let u = (l.rho * l.u + r.rho * r.u) / (l.rho + r.rho) + (pl - pr) / (c * (l.rho + r.rho));
        assert!((st.u - u).abs() < 1e-12, "{} {u}", st.u);
        assert!((st.u - ac.u).abs() < 3e-5, "{} {}", st.u, ac.u);
    }

    #[test]
    fn approximate_solvers_are_close_to_the_exact_flux_at_low_mach() {
        let eos = EquationOfState::tait(1000.0, 20.0, 0.0);
        let (l, r) = (side(1000.5, 0.3), side(1000.0, -0.1));
        let ex = flux(RiemannChoice::Exact, &eos, l, r, 0.0);
        // The scale: the pressure rise at the interface over the right state (4.1e3 Pa here).
        let scale = ex.momentum - eos.pressure(r.rho);
        for choice in [RiemannChoice::Acoustic, RiemannChoice::Hll] {
            let f = flux(choice, &eos, l, r, 0.0);
            assert!(
                (f.momentum - ex.momentum).abs() < 0.05 * scale,
                "{choice}: {f:?} vs {ex:?}"
            );
        }
        // Rusanov is the most dissipative: its momentum flux is the largest.
        let ru = flux(RiemannChoice::Rusanov, &eos, l, r, 0.0);
        assert!(ru.momentum >= ex.momentum - 1e-9 * scale);
        assert_eq!("hll".parse::<RiemannChoice>().unwrap(), RiemannChoice::Hll);
    }
}
