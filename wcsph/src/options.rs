//! WCSPH options (`--opt key=value`): their declarations ([`OPTIONS`]) and the values in
//! effect for a run ([`WcsphOptions`]). The equation of state is not an option: the scene
//! declares it (`Physics::eos`).

use sph_core::options::Choice;
use sph_core::terms::viscosity::ViscousForm;
use sph_core::time::Integrator;
use sph_core::{KernelChoice, OptionMap, OptionSpec, Scene, SolverError};

/// Which diffusive term in the continuity equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeltaForm {
    /// Antuono et al. (2010): with the renormalised density gradients, consistent where the
    /// density has a gradient at rest (gravity) and at free surfaces.
    Antuono,
    /// Molteni & Colagrossi (2009): the plain difference term, no gradient pass; for flows
    /// without gravity or free surface.
    Molteni,
    /// Fourtakas, Dominguez, Vacondio & Rogers (2019): the plain difference term of the
    /// dynamic density, the hydrostatic difference `(rho / c^2) g . (x_j - x_i)` taken out
    /// ([`crate::continuity`]), so that it vanishes at rest under gravity without a
    /// gradient pass.
    Fourtakas,
}

impl Choice for DeltaForm {
    const VALUES: &'static [(&'static str, Self, &'static str)] = &[
        (
            "antuono",
            DeltaForm::Antuono,
            "Antuono et al. 2010, with renormalised density gradients (gravity, free surface)",
        ),
        (
            "molteni",
            DeltaForm::Molteni,
            "Molteni & Colagrossi 2009, the plain difference term",
        ),
        (
            "fourtakas",
            DeltaForm::Fourtakas,
            "Fourtakas et al. 2019, the difference term less its hydrostatic part (gravity)",
        ),
    ];
}
sph_core::choice_str!(DeltaForm);

/// The declaration of every WCSPH option, one place each: name, type and range, default,
/// help. `bench-suite list --variant wcsph` prints them; [`WcsphOptions::from_map`] takes
/// them.
pub mod decl {
    use super::DeltaForm;
    use sph_core::options::{OptionSpec, Range};
    use sph_core::time::Integrator;

    /// `kernel`.
    pub const KERNEL: OptionSpec = sph_core::frame::KERNEL;
    /// `hdx`.
    pub const HDX: OptionSpec = sph_core::frame::HDX;
    /// `delta`.
    pub const DELTA: OptionSpec = OptionSpec::real(
        "delta",
        Range::at_least(0.0),
        0.1,
        "delta-SPH diffusion coefficient, 0 to switch off",
    );
    /// `delta_form`.
    pub const DELTA_FORM: OptionSpec = OptionSpec::choice_from_scene::<DeltaForm>(
        "delta_form",
        "fourtakas with gravity, else antuono with a free surface, else molteni",
        "form of the diffusive term",
    );
    /// `alpha`.
    pub const ALPHA: OptionSpec = OptionSpec::real_from_scene(
        "alpha",
        Range::at_least(0.0),
        "0 when the scene is viscous, else 0.02",
        "Monaghan artificial viscosity alpha, 0 to switch off",
    );
    /// `shifting`.
    pub const SHIFTING: OptionSpec = OptionSpec::flag("shifting", false, "particle shifting");
    /// `shift_coeff`.
    pub const SHIFT_COEFF: OptionSpec = OptionSpec::real(
        "shift_coeff",
        Range::at_least(0.0),
        4.0,
        "shifting strength: displacement coeff h U dt |grad C| per step (Sun et al. 2017: 4)",
    );
    /// `shift_correct`.
    pub const SHIFT_CORRECT: OptionSpec = OptionSpec::flag(
        "shift_correct",
        false,
        "correct velocity and density for the shift by a Taylor step",
    );
    /// `div_correction`.
    pub const DIV_CORRECTION: OptionSpec = OptionSpec::flag(
        "div_correction",
        false,
        "renormalised velocity divergence in the continuity equation",
    );
    /// `tvf`.
    pub const TVF: OptionSpec = OptionSpec::flag(
        "tvf",
        false,
        "transport-velocity formulation (Adami et al. 2013), for internal flows",
    );
    /// `tvf_pb`.
    pub const TVF_PB: OptionSpec = OptionSpec::real_from_scene(
        "tvf_pb",
        Range::ANY,
        "rho0 c0^2",
        "background pressure of the transport velocity",
    );
    /// `cleaning`.
    pub const CLEANING: OptionSpec = OptionSpec::flag(
        "cleaning",
        false,
        "velocity-divergence cleaning (Tricco & Price 2012)",
    );
    /// `cleaning_sigma`.
    pub const CLEANING_SIGMA: OptionSpec =
        OptionSpec::real("cleaning_sigma", Range::ANY, 1.0, "cleaning damping sigma");
    /// `integrator`.
    pub const INTEGRATOR: OptionSpec =
        OptionSpec::choice::<Integrator>("integrator", "pec", "time integrator");
    /// `cfl`.
    pub const CFL: OptionSpec = OptionSpec::real(
        "cfl",
        Range::open_closed(0.0, 1.0),
        0.25,
        "acoustic CFL number",
    );
    /// `skin`.
    pub const SKIN: OptionSpec = OptionSpec::real(
        "skin",
        Range::closed_open(0.0, 1.0),
        0.1,
        "Verlet skin in units of the kernel support, 0 to rebuild every evaluation",
    );
    /// `max_density_deviation`.
    pub const MAX_DENSITY_DEVIATION: OptionSpec = sph_core::frame::MAX_DENSITY_DEVIATION;
    /// `max_speed_ratio`.
    pub const MAX_SPEED_RATIO: OptionSpec = sph_core::frame::MAX_SPEED_RATIO;
    /// `viscous_form`.
    pub const VISCOUS_FORM: OptionSpec = sph_core::terms::viscosity::VISCOUS_FORM;
}

/// Every WCSPH option, in `list` order.
pub const OPTIONS: &[OptionSpec] = &[
    decl::KERNEL,
    decl::HDX,
    decl::DELTA,
    decl::DELTA_FORM,
    decl::ALPHA,
    decl::VISCOUS_FORM,
    decl::SHIFTING,
    decl::SHIFT_COEFF,
    decl::SHIFT_CORRECT,
    decl::DIV_CORRECTION,
    decl::TVF,
    decl::TVF_PB,
    decl::CLEANING,
    decl::CLEANING_SIGMA,
    decl::INTEGRATOR,
    decl::CFL,
    decl::SKIN,
    decl::MAX_DENSITY_DEVIATION,
    decl::MAX_SPEED_RATIO,
];

/// Every WCSPH option in effect for a run.
#[derive(Clone, Debug, PartialEq)]
pub struct WcsphOptions {
    /// Kernel shape (`kernel`).
    pub kernel: KernelChoice,
    /// Smoothing length over particle spacing (`hdx`).
    pub hdx: f64,
    /// delta-SPH diffusion coefficient, 0 to switch off (`delta`).
    pub delta: f64,
    /// Form of the diffusive term (`delta_form`; default Fourtakas where the scene has
    /// gravity, else Antuono where it has a free surface, Molteni otherwise).
    pub delta_form: DeltaForm,
    /// Monaghan artificial viscosity alpha, 0 to switch off (`alpha`).
    pub alpha: f64,
    /// Form of the laminar viscous term between fluid particles (`viscous_form`).
    pub viscous_form: ViscousForm,
    /// Particle shifting (`shifting`).
    pub shifting: bool,
    /// Shifting strength: the displacement per step is `coeff h U dt |grad C|` (`shift_coeff`;
    /// Sun et al. 2017 use 4).
    pub shift_coeff: f64,
    /// Correct velocity and density for the shift by a Taylor step (`shift_correct`).
    pub shift_correct: bool,
    /// Renormalised velocity divergence in the continuity equation (`div_correction`): exact
    /// for linear fields where the kernel support is cut by a free surface.
    pub div_correction: bool,
    /// Transport-velocity formulation (`tvf`, Adami et al. 2013): summation density, the
    /// particles advected with `v + dt a_b` from a background pressure, for internal flows.
    pub tvf: bool,
    /// Background pressure of the transport velocity (`tvf_pb`; default rho0 c0^2).
    pub tvf_pb: f64,
    /// Velocity-divergence cleaning (`cleaning`, Tricco & Price 2012).
    pub cleaning: bool,
    /// Cleaning damping sigma (`cleaning_sigma`).
    pub cleaning_sigma: f64,
    /// Time integrator (`integrator`).
    pub integrator: Integrator,
    /// Acoustic CFL number (`cfl`).
    pub cfl: f64,
    /// Verlet skin in units of the kernel support, 0 to rebuild every evaluation (`skin`).
    pub skin: f64,
    /// Largest allowed |rho - rho0| / rho0 before the run is declared blown up (`max_density_deviation`).
    pub max_density_deviation: f64,
    /// Largest allowed speed over the scene's reference speed before the run is declared
    /// diverged (`max_speed_ratio`).
    pub max_speed_ratio: f64,
}

impl WcsphOptions {
    /// Takes the WCSPH keys from `opts` by their declarations ([`OPTIONS`]; defaults that
    /// depend on the scene are computed here), rejecting unknown keys and values outside
    /// the declared ranges; then the checks across options.
    pub fn from_map<const D: usize>(
        opts: &mut OptionMap,
        scene: &Scene<D>,
    ) -> Result<Self, SolverError> {
        use decl::*;
        let viscous = scene.physics.viscosity.is_some_and(|nu| nu > 0.0);
        let delta_form = if scene.physics.gravity.is_some() {
            DeltaForm::Fourtakas
        } else if scene.physics.free_surface {
            DeltaForm::Antuono
        } else {
            DeltaForm::Molteni
        };
        let o = Self {
            kernel: opts.choice(&KERNEL)?,
            hdx: opts.real(&HDX)?,
            delta: opts.real(&DELTA)?,
            delta_form: opts.choice_or(&DELTA_FORM, delta_form)?,
            alpha: opts.real_or(&ALPHA, if viscous { 0.0 } else { 0.02 })?,
            viscous_form: opts.choice(&VISCOUS_FORM)?,
            shifting: opts.flag(&SHIFTING)?,
            shift_coeff: opts.real(&SHIFT_COEFF)?,
            shift_correct: opts.flag(&SHIFT_CORRECT)?,
            div_correction: opts.flag(&DIV_CORRECTION)?,
            tvf: opts.flag(&TVF)?,
            tvf_pb: opts.real_or(&TVF_PB, scene.rho0 * scene.c0 * scene.c0)?,
            cleaning: opts.flag(&CLEANING)?,
            cleaning_sigma: opts.real(&CLEANING_SIGMA)?,
            integrator: opts.choice(&INTEGRATOR)?,
            cfl: opts.real(&CFL)?,
            skin: opts.real(&SKIN)?,
            max_density_deviation: opts.real(&MAX_DENSITY_DEVIATION)?,
            max_speed_ratio: opts.real(&MAX_SPEED_RATIO)?,
        };
        opts.finish()?;
        let bad = |m: String| Err(SolverError::Option(m));
        if o.tvf && scene.physics.free_surface {
            return Err(SolverError::Unsupported(
                "tvf (transport velocity) is for flows without a free surface; use shifting=on"
                    .into(),
            ));
        }
        if o.tvf && (o.shifting || o.div_correction || o.cleaning) {
            return bad(
                "tvf replaces shifting and the continuity equation: use it without shifting, div_correction or cleaning".into(),
            );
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
        WcsphOptions::from_map(&mut om, &scene).unwrap();
        check_all_taken(OPTIONS, &om).unwrap();
    }

    #[test]
    fn bad_values_name_the_option_and_the_allowed_values() {
        let scene = sph_core::samples::taylor_green(8, 100.0);
        for (item, allowed) in [
            ("hdx=5", "real in (0.5, 4)"),
            ("cfl=0", "real in (0, 1]"),
            ("skin=1", "real in [0, 1)"),
            ("alpha=-0.1", "real >= 0"),
            (
                "kernel=gauss",
                "cubic-spline|quintic-spline|wendland-c2|wendland-c4",
            ),
            ("delta_form=x", "antuono|molteni|fourtakas"),
            ("viscous_form=x", "morris|monaghan-cleary"),
            ("integrator=euler", "pec|predictor-corrector|pc|rk2|heun"),
            ("shifting=maybe", "on|off"),
            ("eos=linear", "unknown option"),
        ] {
            let mut om = OptionMap::parse(&[item.to_string()]).unwrap();
            let e = WcsphOptions::from_map(&mut om, &scene)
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
