//! WCSPH options (`--opt key=value`), with their defaults. The equation of state is not an
//! option: the scene declares it (`Physics::eos`).

use sph_core::time::Integrator;
use sph_core::{KernelChoice, OptionMap, Scene, SolverError};

/// Which diffusive term in the continuity equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeltaForm {
    /// Antuono et al. (2010): with the renormalised density gradients, consistent where the
    /// density has a gradient at rest (gravity) and at free surfaces.
    Antuono,
    /// Molteni & Colagrossi (2009): the plain difference term, no gradient pass; for flows
    /// without gravity or free surface.
    Molteni,
}

impl std::str::FromStr for DeltaForm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "antuono" => Ok(Self::Antuono),
            "molteni" => Ok(Self::Molteni),
            _ => Err(format!(
                "unknown delta_form '{s}' (known: antuono, molteni)"
            )),
        }
    }
}

impl std::fmt::Display for DeltaForm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Antuono => "antuono",
            Self::Molteni => "molteni",
        })
    }
}

/// Every WCSPH option in effect for a run.
#[derive(Clone, Debug, PartialEq)]
pub struct WcsphOptions {
    /// Kernel shape (`kernel`).
    pub kernel: KernelChoice,
    /// Smoothing length over particle spacing (`hdx`).
    pub hdx: f64,
    /// delta-SPH diffusion coefficient, 0 to switch off (`delta`).
    pub delta: f64,
    /// Form of the diffusive term (`delta_form`; default Antuono where the scene has gravity
    /// or a free surface, Molteni otherwise).
    pub delta_form: DeltaForm,
    /// Monaghan artificial viscosity alpha, 0 to switch off (`alpha`).
    pub alpha: f64,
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
    /// Takes the WCSPH keys from `opts` (defaults depend on the scene: no artificial
    /// viscosity when the scene is viscous), rejecting unknown keys.
    pub fn from_map<const D: usize>(
        opts: &mut OptionMap,
        scene: &Scene<D>,
    ) -> Result<Self, SolverError> {
        let viscous = scene.physics.viscosity.is_some_and(|nu| nu > 0.0);
        let o = Self {
            kernel: opts.take("kernel", KernelChoice::WendlandC2)?,
            hdx: opts.take("hdx", 1.5)?,
            delta: opts.take("delta", 0.1)?,
            delta_form: opts.take(
                "delta_form",
                if scene.physics.gravity.is_some() || scene.physics.free_surface {
                    DeltaForm::Antuono
                } else {
                    DeltaForm::Molteni
                },
            )?,
            alpha: opts.take("alpha", if viscous { 0.0 } else { 0.02 })?,
            shifting: opts.take("shifting", false)?,
            shift_coeff: opts.take("shift_coeff", 4.0)?,
            shift_correct: opts.take("shift_correct", false)?,
            div_correction: opts.take("div_correction", false)?,
            tvf: opts.take("tvf", false)?,
            tvf_pb: opts.take("tvf_pb", scene.rho0 * scene.c0 * scene.c0)?,
            cleaning: opts.take("cleaning", false)?,
            cleaning_sigma: opts.take("cleaning_sigma", 1.0)?,
            integrator: opts.take("integrator", Integrator::Pec)?,
            cfl: opts.take("cfl", 0.25)?,
            skin: opts.take("skin", 0.0)?,
            max_density_deviation: opts.take("max_density_deviation", 0.3)?,
            max_speed_ratio: opts.take("max_speed_ratio", 50.0)?,
        };
        opts.finish()?;
        let bad = |m: String| Err(SolverError::Option(m));
        if !(o.hdx > 0.5 && o.hdx < 4.0) {
            return bad(format!("hdx={} outside (0.5, 4)", o.hdx));
        }
        if !(o.delta >= 0.0) || !(o.alpha >= 0.0) || !(o.shift_coeff >= 0.0) {
            return bad("delta, alpha and shift_coeff must be >= 0".into());
        }
        if !(o.cfl > 0.0 && o.cfl <= 1.0) {
            return bad(format!("cfl={} outside (0, 1]", o.cfl));
        }
        if !(o.skin >= 0.0 && o.skin < 1.0) {
            return bad(format!("skin={} outside [0, 1)", o.skin));
        }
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
