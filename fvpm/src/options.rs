//! FVPM options (`--opt key=value`): their declarations ([`OPTIONS`]) and the values in effect
//! for a run ([`FvpmOptions`]). The equation of state is the scene's.

use sph_core::options::Choice;
use sph_core::reconstruction::Limiter;
use sph_core::riemann::RiemannChoice;
use sph_core::time::Integrator;
use sph_core::{KernelChoice, OptionMap, Scene, SolverError};

/// How the particles (the centres of the supports) move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// With the flow, `x' = v` (Lagrangian FVPM).
    Lagrangian,
    /// Fixed, `x' = 0`: the geometry is computed once (a meshless finite volume scheme).
    Eulerian,
    /// With the flow plus a correction velocity that keeps the distribution regular (the
    /// purpose of the correction of Nestor, Basa, Lastiwka & Quinlan 2009, whose formula was
    /// not available here; the form used is the anti-clustering concentration gradient of
    /// Sun et al. 2017, `sph_core::terms::shifting`); the fluxes carry what it moves.
    Corrected,
}

impl Choice for Motion {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "lagrangian",
            Motion::Lagrangian,
            "particles move with the flow, x' = v",
        ),
        (
            "eulerian",
            Motion::Eulerian,
            "fixed particles, geometry computed once (no free surface)",
        ),
        (
            "corrected",
            Motion::Corrected,
            "x' = v + a correction that keeps the particles regular (shifting form of Sun et al. 2017)",
        ),
    ];
}
sph_core::choice_str!(Motion);

/// How the interface vectors are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeometryChoice {
    /// Top-hat supports, exact, in 2D without obstacles; quadrature of the kernel support
    /// otherwise.
    Auto,
    /// Top-hat supports, exact (2D only; Quinlan, Lobovsky & Nestor 2014).
    TopHat,
    /// The kernel as support function, by numerical quadrature (any dimension).
    Quadrature,
}

impl Choice for GeometryChoice {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "auto",
            GeometryChoice::Auto,
            "top-hat in 2D without obstacles, quadrature otherwise",
        ),
        (
            "top-hat",
            GeometryChoice::TopHat,
            "top-hat supports, exact arcs of circles (2D)",
        ),
        (
            "quadrature",
            GeometryChoice::Quadrature,
            "the kernel as support function, lattice quadrature (any dimension)",
        ),
    ];
}
sph_core::choice_str!(GeometryChoice);

/// The declaration of every FVPM option, one place each.
pub mod decl {
    use sph_core::options::{OptionSpec, Range};
    use sph_core::riemann::RiemannChoice;

    /// `kernel`.
    pub const KERNEL: OptionSpec = OptionSpec::choice::<sph_core::KernelChoice>(
        "kernel",
        "wendland-c2",
        "support function of the quadrature geometry and kernel of the correction velocity",
    );
    /// `geometry`.
    pub const GEOMETRY: OptionSpec = OptionSpec::choice::<super::GeometryChoice>(
        "geometry",
        "auto",
        "how the volumes and interface vectors are computed",
    );
    /// `radius`.
    pub const RADIUS: OptionSpec = OptionSpec::real_from_scene(
        "radius",
        Range::open(0.5, 3.0),
        "1.0 for fixed particles, 1.2 for moving ones",
        "support radius over particle spacing",
    );
    /// `quadrature_points`.
    pub const QUADRATURE_POINTS: OptionSpec = OptionSpec::int(
        "quadrature_points",
        2,
        64,
        6,
        "quadrature points per support radius (geometry=quadrature)",
    );
    /// `motion`.
    pub const MOTION: OptionSpec = OptionSpec::choice_from_scene::<super::Motion>(
        "motion",
        "corrected with a free surface, else eulerian",
        "how the particles move",
    );
    /// `correction_coeff`.
    pub const CORRECTION_COEFF: OptionSpec = OptionSpec::real(
        "correction_coeff",
        Range::at_least(0.0),
        4.0,
        "correction velocity -coeff h U grad C of motion=corrected, U the largest speed",
    );
    /// `riemann`.
    pub const RIEMANN: OptionSpec = OptionSpec::choice_from_scene::<RiemannChoice>(
        "riemann",
        "acoustic with gravity, else low-dissipation",
        "Riemann solver of the interface fluxes",
    );
    /// `limiter`.
    pub const LIMITER: OptionSpec = sph_core::conservative::LIMITER;
    /// `integrator`.
    pub const INTEGRATOR: OptionSpec = sph_core::conservative::INTEGRATOR;
    /// `cfl`.
    pub const CFL: OptionSpec = OptionSpec::real(
        "cfl",
        Range::open_closed(0.0, 1.5),
        1.2,
        "acoustic CFL number, dt = cfl L / (c + |v|), L = 2 V / sum |beta| the smallest cell width",
    );
    /// `max_density_deviation`.
    pub const MAX_DENSITY_DEVIATION: OptionSpec = sph_core::frame::MAX_DENSITY_DEVIATION;
    /// `max_speed_ratio`.
    pub const MAX_SPEED_RATIO: OptionSpec = sph_core::frame::MAX_SPEED_RATIO;
}

/// Every FVPM option, in `list` order.
pub const OPTIONS: &[sph_core::OptionSpec] = &[
    decl::KERNEL,
    decl::GEOMETRY,
    decl::RADIUS,
    decl::QUADRATURE_POINTS,
    decl::MOTION,
    decl::CORRECTION_COEFF,
    decl::RIEMANN,
    decl::LIMITER,
    decl::INTEGRATOR,
    decl::CFL,
    decl::MAX_DENSITY_DEVIATION,
    decl::MAX_SPEED_RATIO,
];

/// Every FVPM option in effect for a run.
#[derive(Clone, Debug, PartialEq)]
pub struct FvpmOptions {
    /// Kernel shape (`kernel`).
    pub kernel: KernelChoice,
    /// Geometry method (`geometry`), resolved: never `Auto`.
    pub geometry: GeometryChoice,
    /// Support radius over particle spacing (`radius`).
    pub radius: f64,
    /// Quadrature points per support radius (`quadrature_points`).
    pub quadrature_points: usize,
    /// Particle motion (`motion`).
    pub motion: Motion,
    /// Correction velocity strength (`correction_coeff`).
    pub correction_coeff: f64,
    /// Riemann solver (`riemann`).
    pub riemann: RiemannChoice,
    /// MUSCL limiter (`limiter`).
    pub limiter: Limiter,
    /// Time integrator (`integrator`).
    pub integrator: Integrator,
    /// Acoustic CFL number (`cfl`).
    pub cfl: f64,
    /// Largest allowed `|rho - rho0| / rho0` (`max_density_deviation`).
    pub max_density_deviation: f64,
    /// Largest allowed speed over the reference speed (`max_speed_ratio`).
    pub max_speed_ratio: f64,
}

impl FvpmOptions {
    /// Takes the FVPM keys from `opts` by their declarations, rejecting unknown keys and
    /// values outside the declared ranges; then the checks across options and the scene.
    pub fn from_map<const D: usize>(
        opts: &mut OptionMap,
        scene: &Scene<D>,
    ) -> Result<Self, SolverError> {
        use decl::*;
        let mut o = Self {
            kernel: opts.choice(&KERNEL)?,
            geometry: opts.choice(&GEOMETRY)?,
            radius: 0.0,
            quadrature_points: opts.int(&QUADRATURE_POINTS)? as usize,
            // A free surface must move with the fluid; a confined or periodic flow needs no
            // particle motion, and fixed particles keep their geometry.
            motion: opts.choice_or(
                &MOTION,
                if scene.physics.free_surface {
                    Motion::Corrected
                } else {
                    Motion::Eulerian
                },
            )?,
            correction_coeff: opts.real(&CORRECTION_COEFF)?,
            // Under gravity the start is not the discrete (compressible) equilibrium, and the
            // acoustic waves it sends must die out: the low-dissipation solver does not damp
            // expansions (hydrostatic N = 15: max_velocity 0.0075, acoustic 2e-5). Without
            // gravity the acoustic solver's rho c du is too strong for vortices (taylor-green
            // N = 50: velocity_l1 0.104, low-dissipation 0.0104).
            riemann: opts.choice_or(
                &RIEMANN,
                if scene.physics.gravity.is_some() {
                    RiemannChoice::Acoustic
                } else {
                    RiemannChoice::LowDissipation
                },
            )?,
            limiter: opts.choice(&LIMITER)?,
            integrator: opts.choice(&INTEGRATOR)?,
            cfl: opts.real(&CFL)?,
            max_density_deviation: opts.real(&MAX_DENSITY_DEVIATION)?,
            max_speed_ratio: opts.real(&MAX_SPEED_RATIO)?,
        };
        // Fixed particles keep their cover, and the smallest radius that covers a lattice
        // (8 neighbours) is the most accurate and the cheapest (taylor-green N = 50
        // velocity_l1 0.0081 at 1.0, 0.0104 at 1.2; poiseuille N = 40 0.00063 and 0.0016);
        // moving particles need the overlap of 1.2 (at 1.0 a distorted cloud opened holes).
        o.radius = opts.real_or(
            &RADIUS,
            if o.motion == Motion::Eulerian {
                1.0
            } else {
                1.2
            },
        )?;
        opts.finish()?;
        o.geometry = match (o.geometry, D) {
            // The exact arcs are those of circles cut by the box faces only.
            (GeometryChoice::Auto, 2) if crate::walls::has_obstacles(scene) => {
                GeometryChoice::Quadrature
            }
            (GeometryChoice::Auto, 2) => GeometryChoice::TopHat,
            (GeometryChoice::Auto, _) => GeometryChoice::Quadrature,
            (GeometryChoice::TopHat, d) if d != 2 => {
                return Err(SolverError::Unsupported(format!(
                    "geometry=top-hat is the exact geometry of circles, 2D only, but scene \
                     '{}' is {d}D; use geometry=quadrature",
                    scene.name
                )))
            }
            (g, _) => g,
        };
        sph_core::conservative::check_runge_kutta("fvpm", o.integrator)?;
        if o.motion == Motion::Eulerian && scene.physics.free_surface {
            return Err(SolverError::Unsupported(format!(
                "motion=eulerian keeps the particles fixed, but scene '{}' has a free \
                 surface that must move; use motion=lagrangian or corrected",
                scene.name
            )));
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::options::{check_all_taken, check_declarations};

    #[test]
    fn declarations_are_consistent_and_all_taken() {
        check_declarations(OPTIONS).unwrap();
        let scene = sph_core::samples::taylor_green(8, 100.0);
        let mut om = OptionMap::default();
        let o = FvpmOptions::from_map(&mut om, &scene).unwrap();
        check_all_taken(OPTIONS, &om).unwrap();
        assert_eq!(o.geometry, GeometryChoice::TopHat);
        assert_eq!(o.motion, Motion::Eulerian);
        assert_eq!(o.riemann, RiemannChoice::LowDissipation);
        let tank = sph_core::samples::hydrostatic_tank(8, 0.5, 0.5);
        let o = FvpmOptions::from_map(&mut OptionMap::default(), &tank).unwrap();
        assert_eq!(o.motion, Motion::Corrected, "the tank has a free surface");
        assert_eq!(o.riemann, RiemannChoice::Acoustic, "the tank has gravity");
    }

    #[test]
    fn bad_values_and_combinations_are_refused_with_the_reason() {
        let scene = sph_core::samples::taylor_green(8, 100.0);
        for (item, expect) in [
            ("riemann=roe", "exact|acoustic|low-dissipation|hll|rusanov"),
            ("motion=x", "lagrangian|eulerian|corrected"),
            ("geometry=voronoi", "auto|top-hat|quadrature"),
            ("radius=4", "real in (0.5, 3)"),
            ("integrator=pec", "not a Runge-Kutta method"),
        ] {
            let mut om = OptionMap::parse(&[item.to_string()]).unwrap();
            let e = FvpmOptions::from_map(&mut om, &scene)
                .unwrap_err()
                .to_string();
            assert!(e.contains(expect), "{item}: {e}");
        }
        let mut tank = sph_core::samples::hydrostatic_tank(8, 0.5, 0.5);
        tank.physics.free_surface = true;
        let mut om = OptionMap::parse(&["motion=eulerian".to_string()]).unwrap();
        let e = FvpmOptions::from_map(&mut om, &tank)
            .unwrap_err()
            .to_string();
        assert!(e.contains("motion=lagrangian"), "{e}");
    }
}
