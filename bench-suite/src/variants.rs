//! The methods a run can use (`--variant`): their names, one line each, and their constructors.

use anyhow::{bail, Result};
use sph_core::{OptionMap, OptionSpec, Scene, Solver, SolverError};

/// One method of the comparison.
#[derive(Clone, Copy, Debug)]
pub struct VariantInfo {
    /// The `--variant` name.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// Whether its crate provides a solver yet.
    pub implemented: bool,
    /// Its `--opt` options, as the method crate declares them.
    pub options: &'static [OptionSpec],
    /// Whether its pressure follows the density through the scene's sound speed (a weakly
    /// compressible method), so that a flow faster than `u_ref` passes the Mach number the
    /// sound speed was chosen for (`crate::watch`); a projection method has no sound speed.
    pub sound_speed: bool,
}

/// Every variant, in `list` order.
pub const VARIANTS: &[VariantInfo] = &[
    VariantInfo {
        name: "wcsph",
        summary: "weakly compressible SPH (Monaghan 1994), delta-SPH, the scene's EOS, explicit time stepping",
        implemented: true,
        options: wcsph::OPTIONS,
        sound_speed: true,
    },
    VariantInfo {
        name: "isph",
        summary: "incompressible SPH, pressure Poisson equation (Cummins & Rudman 1999)",
        implemented: true,
        options: isph::OPTIONS,
        sound_speed: false,
    },
    VariantInfo {
        name: "sph-ale",
        summary: "SPH-ALE (Vila 1999): Riemann fluxes between particles, MUSCL, ALE transport, SSP-RK3",
        implemented: true,
        options: sph_ale::OPTIONS,
        sound_speed: true,
    },
    VariantInfo {
        name: "fvpm",
        summary: "finite volume particle method (Hietel, Steiner & Struckmeier 2000): Riemann fluxes through interface vectors (exact top-hat in 2D, quadrature in 3D or with obstacles), MUSCL, SSP-RK3",
        implemented: true,
        options: fvpm::OPTIONS,
        sound_speed: true,
    },
];

/// The variant of that name; the error names the known ones.
pub fn find(name: &str) -> Result<&'static VariantInfo> {
    VARIANTS.iter().find(|v| v.name == name).ok_or_else(|| {
        let known: Vec<_> = VARIANTS.iter().map(|v| v.name).collect();
        anyhow::anyhow!("unknown variant '{name}' (known: {})", known.join(", "))
    })
}

/// The option table of a variant (`bench-suite list --variant v`): name, type and range,
/// default and help of each `--opt`, from the method's declarations.
pub fn options_text(name: &str) -> Result<String> {
    let v = find(name)?;
    let mut s = format!("options of {} (--opt key=value):\n", v.name);
    if v.options.is_empty() {
        s.push_str(&format!("  none ({} is not implemented yet)\n", v.name));
    } else {
        s.push_str(&sph_core::options::options_table(v.options));
    }
    Ok(s)
}

/// Checks that a variant exists and has a solver, before any work is done.
pub fn require_implemented(name: &str) -> Result<&'static VariantInfo> {
    let v = find(name)?;
    if !v.implemented {
        let ready: Vec<_> = VARIANTS
            .iter()
            .filter(|v| v.implemented)
            .map(|v| v.name)
            .collect();
        bail!(
            "variant '{name}' is not implemented yet (implemented: {})",
            ready.join(", ")
        );
    }
    Ok(v)
}

/// Why `variant` cannot run `case`, if it cannot: the variant is not implemented yet, or
/// the case names a reason. `list`, studies and reports show it.
pub fn cannot_run(case: &crate::cases::AnyCase, variant: &str) -> Option<String> {
    match find(variant) {
        Err(e) => Some(e.to_string()),
        Ok(v) if !v.implemented => Some(format!("{} is not implemented yet", v.name)),
        Ok(v) => case.unsupported(v.name).map(str::to_string),
    }
}

/// Builds the solver of `variant` for a scene; the method takes the options it knows.
pub fn new_solver<const D: usize>(
    variant: &str,
    scene: &Scene<D>,
    options: &mut OptionMap,
) -> Result<Box<dyn Solver<D> + Send>> {
    new_solver_explained(variant, scene, options, &|_| None)
}

/// [`new_solver`], where `explain` may say a construction error in the words of the
/// scene's source (a scene file's obstacles and lines) instead of the solver's.
pub fn new_solver_explained<const D: usize>(
    variant: &str,
    scene: &Scene<D>,
    options: &mut OptionMap,
    explain: &dyn Fn(&SolverError) -> Option<String>,
) -> Result<Box<dyn Solver<D> + Send>> {
    let v = require_implemented(variant)?;
    let solver = match v.name {
        "wcsph" => wcsph::new_solver::<D>(scene, options),
        "isph" => isph::new_solver::<D>(scene, options),
        "sph-ale" => sph_ale::new_solver::<D>(scene, options),
        "fvpm" => fvpm::new_solver::<D>(scene, options),
        other => unreachable!("variant '{other}' is marked implemented but has no constructor"),
    };
    solver.map_err(|e| {
        let what = explain(&e).unwrap_or_else(|| e.to_string());
        anyhow::anyhow!("{variant} on '{}': {what}", scene.name)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_and_unimplemented_variants_are_clear_errors() {
        // Every method of the comparison has its solver now.
        for v in VARIANTS {
            assert!(require_implemented(v.name).is_ok(), "{}", v.name);
        }
        let e = find("sph").unwrap_err().to_string();
        assert!(e.contains("known: wcsph, isph, sph-ale, fvpm"), "{e}");
    }

    #[test]
    fn the_option_table_shows_every_declared_option() {
        for v in VARIANTS {
            sph_core::options::check_declarations(v.options).unwrap();
            let t = options_text(v.name).unwrap();
            for o in v.options {
                let row = t
                    .lines()
                    .find(|l| l.split_whitespace().next() == Some(o.name))
                    .unwrap_or_else(|| panic!("{}: no row for {}:\n{t}", v.name, o.name));
                assert!(
                    row.contains(&o.kind.allowed())
                        && row.contains(&o.default.to_string())
                        && row.contains(o.help),
                    "{row}"
                );
            }
        }
        let t = options_text("wcsph").unwrap();
        assert_eq!(t.lines().count(), 2 + wcsph::OPTIONS.len(), "{t}");
        assert!(t.contains("0 when the scene is viscous, else 0.02"), "{t}");
        assert!(!t.contains("eos"), "{t}");
    }
}
