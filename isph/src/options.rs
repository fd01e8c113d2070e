//! ISPH options (`--opt key=value`): their declarations ([`OPTIONS`]) and the values in
//! effect for a run ([`IsphOptions`]).

use crate::linear::SolverChoice;
use sph_core::options::Choice;
use sph_core::terms::viscosity::ViscousForm;
use sph_core::{KernelChoice, OptionMap, OptionSpec, Scene, SolverError};

/// The source term of the pressure Poisson equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SourceChoice {
    /// Velocity divergence of the predicted field, `rho0 div u* / dt` (divergence-free ISPH,
    /// Cummins & Rudman 1999).
    Div,
    /// Density invariance (Shao & Lo 2003): `(rho0 - rho*) / dt^2`, with the predicted density
    /// `rho*` from the kernel-sum density and the continuity equation.
    Density,
    /// Divergence plus a relaxed density-error term (`density_relax`).
    Blend,
}

impl Choice for SourceChoice {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "div",
            SourceChoice::Div,
            "velocity divergence of the predicted field (Cummins & Rudman 1999)",
        ),
        (
            "density",
            SourceChoice::Density,
            "density invariance (Shao & Lo 2003)",
        ),
        (
            "blend",
            SourceChoice::Blend,
            "divergence plus a relaxed density-error term (density_relax)",
        ),
    ];
}
sph_core::choice_str!(SourceChoice);

/// Where the first-order term of the SPH Laplacian is corrected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaplacianCorrection {
    /// At every particle: the PPE operator is then exact for linear pressures on any
    /// arrangement, and a hydrostatic field stays the solution as the particles move.
    All,
    /// Only where the free surface cuts the support.
    Surface,
    /// Nowhere (the plain Morris Laplacian).
    Off,
}

impl Choice for LaplacianCorrection {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "all",
            LaplacianCorrection::All,
            "at every particle (exact for linear pressures on any arrangement)",
        ),
        (
            "surface",
            LaplacianCorrection::Surface,
            "only where the free surface cuts the support",
        ),
        ("off", LaplacianCorrection::Off, "plain Morris Laplacian"),
    ];
}
sph_core::choice_str!(LaplacianCorrection);

/// How the particles are moved over a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Advection {
    /// Drift-kick-drift (Stoermer-Verlet): half a step with the old velocity, the projection
    /// at that midpoint, half a step with the new velocity. Symplectic and second order.
    Leapfrog,
    /// The projection at the step's start, then the mean of the old and new velocities
    /// (Lind et al. 2012).
    Trapezoid,
}

impl Choice for Advection {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "leapfrog",
            Advection::Leapfrog,
            "drift-kick-drift: the projection at the half-step positions (symplectic)",
        ),
        (
            "trapezoid",
            Advection::Trapezoid,
            "projection at the start, move with the mean velocity (Lind et al. 2012)",
        ),
    ];
}
sph_core::choice_str!(Advection);

/// How the free-surface particles are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceDetection {
    /// The threshold, and where the position divergence shows a cut support but not below the
    /// threshold, no fluid in the scan region outside the particle along its normal (Marrone
    /// et al. 2010): catches a corner whose walls fill part of its support.
    Scan,
    /// A threshold on the position divergence alone (`surface_threshold`, Lee et al. 2008).
    Divergence,
}

impl Choice for SurfaceDetection {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "scan",
            SurfaceDetection::Scan,
            "below surface_threshold, or a cut support with no fluid in the scan region (Marrone et al. 2010)",
        ),
        (
            "divergence",
            SurfaceDetection::Divergence,
            "div r below surface_threshold (Lee et al. 2008)",
        ),
    ];
}
sph_core::choice_str!(SurfaceDetection);

/// The declaration of every ISPH option, one place each: name, type and range, default,
/// help. `bench-suite list --variant isph` prints them; [`IsphOptions::from_map`] takes them.
pub mod decl {
    use super::{Advection, LaplacianCorrection, SourceChoice, SurfaceDetection};
    use crate::linear::SolverChoice;
    use sph_core::options::{OptionSpec, Range};

    /// `kernel`.
    pub const KERNEL: OptionSpec = sph_core::frame::KERNEL;
    /// `hdx`.
    pub const HDX: OptionSpec = sph_core::frame::HDX;
    /// `solver`.
    pub const SOLVER: OptionSpec = OptionSpec::choice::<SolverChoice>(
        "solver",
        "amg-cg",
        "linear solver of the pressure Poisson equation",
    );
    /// `tol`.
    pub const TOL: OptionSpec = OptionSpec::real(
        "tol",
        Range::open(0.0, 1.0),
        1e-8,
        "relative residual of the Krylov solver",
    );
    /// `max_iter`.
    pub const MAX_ITER: OptionSpec =
        OptionSpec::int("max_iter", 1, u32::MAX as i64, 2000, "Krylov iteration cap");
    /// `source`.
    pub const SOURCE: OptionSpec =
        OptionSpec::choice::<SourceChoice>("source", "div", "PPE source term");
    /// `density_relax`.
    pub const DENSITY_RELAX: OptionSpec = OptionSpec::real(
        "density_relax",
        Range::at_least(0.0),
        0.05,
        "weight of the density-error term with source=blend (1 is Shao & Lo)",
    );
    /// `shifting`.
    pub const SHIFTING: OptionSpec =
        OptionSpec::flag("shifting", true, "particle shifting (Lind et al. 2012)");
    /// `shift_coeff`.
    pub const SHIFT_COEFF: OptionSpec = OptionSpec::real(
        "shift_coeff",
        Range::at_least(0.0),
        2.0,
        "shifting coefficient A in dr = -A h U dt grad C",
    );
    /// `shift_correct`.
    pub const SHIFT_CORRECT: OptionSpec = OptionSpec::flag(
        "shift_correct",
        false,
        "correct the velocity for the shift by a Taylor step, u += (grad u) dr (Lind et al. 2012)",
    );
    /// `cfl`.
    pub const CFL: OptionSpec = OptionSpec::real(
        "cfl",
        Range::open_closed(0.0, 2.0),
        0.25,
        "advective CFL number: dt = cfl h / U",
    );
    /// `grad_correction`.
    pub const GRAD_CORRECTION: OptionSpec = OptionSpec::flag(
        "grad_correction",
        true,
        "renormalised pressure gradient in the velocity correction",
    );
    /// `surface_detection`.
    pub const SURFACE_DETECTION: OptionSpec = OptionSpec::choice::<SurfaceDetection>(
        "surface_detection",
        "scan",
        "how the free-surface particles are found",
    );
    /// `surface_threshold`.
    pub const SURFACE_THRESHOLD: OptionSpec = OptionSpec::real(
        "surface_threshold",
        Range::open(0.0, 1.0),
        0.75,
        "free-surface threshold on div r, as a fraction of the dimension (Lee et al. 2008)",
    );
    /// `surface_offset`.
    pub const SURFACE_OFFSET: OptionSpec = OptionSpec::real(
        "surface_offset",
        Range::at_least(0.0),
        0.5,
        "distance of the free surface outside its particles, in spacings",
    );
    /// `laplacian_correction`.
    pub const LAPLACIAN_CORRECTION: OptionSpec = OptionSpec::choice_from_scene::<LaplacianCorrection>(
        "laplacian_correction",
        "all with gravity, else surface",
        "where the first-order Laplacian term is corrected (previous pressure gradient)",
    );
    /// `wall_flux`.
    pub const WALL_FLUX: OptionSpec = OptionSpec::flag(
        "wall_flux",
        true,
        "the normal-velocity part of the wall pressure condition",
    );
    /// `wall_separation`.
    pub const WALL_SEPARATION: OptionSpec = OptionSpec::flag(
        "wall_separation",
        false,
        "with a free surface, the wall flux only for fluid moving towards a wall",
    );
    /// `pin_floating`.
    pub const PIN_FLOATING: OptionSpec = OptionSpec::flag(
        "pin_floating",
        true,
        "give the highest particle of a block of the pressure system that no Dirichlet value \
         holds the ambient pressure (crate::floating)",
    );
    /// `wall_contact`.
    pub const WALL_CONTACT: OptionSpec = OptionSpec::flag(
        "wall_contact",
        true,
        "a free-surface particle touching a wall loses its velocity into it (the pressure \
         cannot hold it back: Isph::keep_off_the_walls)",
    );
    /// `advection`.
    pub const ADVECTION: OptionSpec =
        OptionSpec::choice::<Advection>("advection", "leapfrog", "particle motion over a step");
    /// `max_speed_ratio`.
    pub const MAX_SPEED_RATIO: OptionSpec = sph_core::frame::MAX_SPEED_RATIO;
    /// `max_tension`.
    pub const MAX_TENSION: OptionSpec = OptionSpec::real(
        "max_tension",
        Range::at_least(0.0),
        f64::INFINITY,
        "with a free surface, the largest tension (Pa below the ambient pressure) the liquid \
         holds before it cavitates: lower pressures are cut to it (inf: no limit)",
    );
    /// `viscous_form`.
    pub const VISCOUS_FORM: OptionSpec = sph_core::terms::viscosity::VISCOUS_FORM;
    /// `viscous_correction`: on by default since the plain viscous sum's first-order error
    /// on the sheared particle set grows as the resolution is refined (taylor-green
    /// velocity_l1 at N = 50, 100, 200: 0.0020, 0.0026, 0.0102 without; see
    /// `crate::predict` and docs/isph.md).
    pub const VISCOUS_CORRECTION: OptionSpec = OptionSpec::flag(
        "viscous_correction",
        true,
        "remove the first-order term of the viscous Laplacian with the renormalised velocity \
         gradient where the support is full (Fatehi & Manzari 2011)",
    );
    /// `projection_theta`: see `crate::sources`.
    pub const PROJECTION_THETA: OptionSpec = OptionSpec::real(
        "projection_theta",
        Range::closed(0.5, 1.0),
        1.0,
        "the projection makes theta u(n+1) + (1 - theta) u(n) divergence-free at the \
         step's positions (1: the new velocity; 0.5: the step's mean, energy-conserving)",
    );
    /// `viscous_moment`: see `crate::predict`.
    pub const VISCOUS_MOMENT: OptionSpec = OptionSpec::flag(
        "viscous_moment",
        false,
        "with viscous_correction, divide the viscous sum by the kernel's second moment where \
         the support is full (the sum's lattice deficit, 0.26 % at h/dx 1.5 with Wendland C2)",
    );
}

/// Every ISPH option, in `list` order.
pub const OPTIONS: &[OptionSpec] = &[
    decl::KERNEL,
    decl::HDX,
    decl::SOLVER,
    decl::TOL,
    decl::MAX_ITER,
    decl::SOURCE,
    decl::DENSITY_RELAX,
    decl::SHIFTING,
    decl::SHIFT_COEFF,
    decl::SHIFT_CORRECT,
    decl::CFL,
    decl::GRAD_CORRECTION,
    decl::SURFACE_DETECTION,
    decl::SURFACE_THRESHOLD,
    decl::SURFACE_OFFSET,
    decl::LAPLACIAN_CORRECTION,
    decl::WALL_FLUX,
    decl::WALL_SEPARATION,
    decl::PIN_FLOATING,
    decl::WALL_CONTACT,
    decl::ADVECTION,
    decl::VISCOUS_FORM,
    decl::VISCOUS_CORRECTION,
    decl::VISCOUS_MOMENT,
    decl::PROJECTION_THETA,
    decl::MAX_SPEED_RATIO,
    decl::MAX_TENSION,
];

/// Every ISPH option in effect for a run.
#[derive(Clone, Debug, PartialEq)]
pub struct IsphOptions {
    /// Form of the laminar viscous term between fluid particles (`viscous_form`).
    pub viscous_form: ViscousForm,
    /// First-order correction of the viscous Laplacian (`viscous_correction`, `crate::predict`).
    pub viscous_correction: bool,
    /// Second-moment normalisation of the corrected viscous sum (`viscous_moment`).
    pub viscous_moment: bool,
    /// Weight of the new velocity in the projection's constraint (`projection_theta`).
    pub projection_theta: f64,
    /// Kernel shape (`kernel`).
    pub kernel: KernelChoice,
    /// Smoothing length over particle spacing (`hdx`).
    pub hdx: f64,
    /// Linear solver (`solver`: `amg-cg` (default), `cg`, `bicgstab`, `cholesky` or `lu`).
    pub solver: SolverChoice,
    /// Relative residual of the Krylov solver (`tol`).
    pub tol: f64,
    /// Krylov iteration cap (`max_iter`).
    pub max_iter: u32,
    /// PPE source term (`source`).
    pub source: SourceChoice,
    /// Weight of the density-error term with `source=blend` (`density_relax`; 1 is Shao & Lo).
    pub density_relax: f64,
    /// Particle shifting (`shifting`, Lind et al. 2012).
    pub shifting: bool,
    /// Shifting coefficient A in `dr = -A h U dt grad C` (`shift_coeff`).
    pub shift_coeff: f64,
    /// Correct the velocity for the shift by a Taylor step (`shift_correct`).
    pub shift_correct: bool,
    /// Advective CFL number (`cfl`): `dt = cfl h / U`.
    pub cfl: f64,
    /// Renormalised pressure gradient in the velocity correction (`grad_correction`).
    pub grad_correction: bool,
    /// How the free-surface particles are found (`surface_detection`).
    pub surface_detection: SurfaceDetection,
    /// Free-surface threshold on the position divergence, as a fraction of the dimension
    /// (`surface_threshold`, Lee et al. 2008 use 1.5 / 2 in 2D).
    pub surface_threshold: f64,
    /// Distance of the free surface outside its particles, in spacings (`surface_offset`):
    /// the surface particles hold the hydrostatic pressure of that depth.
    pub surface_offset: f64,
    /// Where the first-order term of the Laplacian is corrected, with the previous pressure
    /// gradient (`laplacian_correction`).
    pub laplacian_correction: LaplacianCorrection,
    /// The normal-velocity part of the wall pressure condition (`wall_flux`, see
    /// `ppe::WallFlux`).
    pub wall_flux: bool,
    /// With a free surface, the wall flux only for fluid moving towards a wall, so that the
    /// fluid may leave it (`wall_separation`).
    pub wall_separation: bool,
    /// Pin each block of the pressure system that no Dirichlet value holds at its highest
    /// particle (`pin_floating`, `crate::floating`).
    pub pin_floating: bool,
    /// A free-surface particle touching a wall loses its velocity into it (`wall_contact`,
    /// `Isph::keep_off_the_walls`).
    pub wall_contact: bool,
    /// How the particles move over a step (`advection`).
    pub advection: Advection,
    /// Largest allowed speed over the scene's reference speed before the run is declared
    /// diverged (`max_speed_ratio`).
    pub max_speed_ratio: f64,
    /// The largest tension the liquid holds, Pa below the ambient pressure of the free
    /// surface (`max_tension`; infinite: no limit). Water at atmospheric pressure cavitates
    /// when its pressure falls to its vapour pressure, `p_atm - p_v` below the ambient.
    pub max_tension: f64,
}

impl IsphOptions {
    /// Takes the ISPH keys from `opts` by their declarations ([`OPTIONS`]), rejecting unknown
    /// keys and values outside the declared ranges.
    pub fn from_map<const D: usize>(
        opts: &mut OptionMap,
        scene: &Scene<D>,
    ) -> Result<Self, SolverError> {
        use decl::*;
        let o = Self {
            viscous_form: opts.choice(&VISCOUS_FORM)?,
            viscous_correction: opts.flag(&VISCOUS_CORRECTION)?,
            viscous_moment: opts.flag(&VISCOUS_MOMENT)?,
            projection_theta: opts.real(&PROJECTION_THETA)?,
            kernel: opts.choice(&KERNEL)?,
            hdx: opts.real(&HDX)?,
            solver: opts.choice(&SOLVER)?,
            tol: opts.real(&TOL)?,
            max_iter: u32::try_from(opts.int(&MAX_ITER)?).expect("declared range fits u32"),
            source: opts.choice(&SOURCE)?,
            density_relax: opts.real(&DENSITY_RELAX)?,
            shifting: opts.flag(&SHIFTING)?,
            shift_coeff: opts.real(&SHIFT_COEFF)?,
            shift_correct: opts.flag(&SHIFT_CORRECT)?,
            cfl: opts.real(&CFL)?,
            grad_correction: opts.flag(&GRAD_CORRECTION)?,
            surface_detection: opts.choice(&SURFACE_DETECTION)?,
            surface_threshold: opts.real(&SURFACE_THRESHOLD)?,
            surface_offset: opts.real(&SURFACE_OFFSET)?,
            // With gravity the pressure has a large linear part, which the plain Laplacian
            // gets wrong on a disordered arrangement (see `sources`); without, the lagged
            // gradient adds nothing measurable (taylor-green N = 50: velocity_l1 0.0020 all,
            // 0.0022 surface) and costs a gradient sweep a step.
            laplacian_correction: opts.choice_or(
                &LAPLACIAN_CORRECTION,
                if scene.physics.gravity.is_some() {
                    LaplacianCorrection::All
                } else {
                    LaplacianCorrection::Surface
                },
            )?,
            wall_flux: opts.flag(&WALL_FLUX)?,
            wall_separation: opts.flag(&WALL_SEPARATION)?,
            pin_floating: opts.flag(&PIN_FLOATING)?,
            wall_contact: opts.flag(&WALL_CONTACT)?,
            advection: opts.choice(&ADVECTION)?,
            max_speed_ratio: opts.real(&MAX_SPEED_RATIO)?,
            max_tension: opts.real(&MAX_TENSION)?,
        };
        opts.finish()?;
        if o.max_tension.is_finite() && !scene.physics.free_surface {
            return Err(SolverError::Option(format!(
                "max_tension={}: needs a free surface (without one the pressure level is \
                 arbitrary, so a tension has no meaning)",
                o.max_tension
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
        IsphOptions::from_map(&mut om, &scene).unwrap();
        check_all_taken(OPTIONS, &om).unwrap();
        assert_eq!(om.used().get("max_iter").unwrap(), "2000");
        assert_eq!(om.used().get("tol").unwrap(), "0.00000001");
    }

    #[test]
    fn bad_values_name_the_option_and_the_allowed_values() {
        let scene = sph_core::samples::taylor_green(8, 100.0);
        for (item, allowed) in [
            ("tol=0", "real in (0, 1)"),
            ("max_iter=0", "integer in [1, 4294967295]"),
            ("surface_threshold=1", "real in (0, 1)"),
            ("solver=gmres", "lu|cholesky|bicgstab|cg|amg-cg"),
            ("source=x", "div|density|blend"),
            ("wall_flux=2", "on|off"),
        ] {
            let mut om = OptionMap::parse(&[item.to_string()]).unwrap();
            let e = IsphOptions::from_map(&mut om, &scene)
                .unwrap_err()
                .to_string();
            let (key, value) = item.split_once('=').unwrap();
            assert!(
                e.contains(key) && e.contains(value) && e.contains(allowed),
                "{item}: {e}"
            );
        }
    }
}
