//! Continuity: `d rho_i / dt = -rho_i div v_i + delta h c0 sum_j V_j psi_ij . grad W_ij`.
//!
//! - The velocity divergence `div v_i = -sum_j V_j (v_i - v_j) . grad W_ij` (the pair
//!   factor `v_ij . grad W_ij` is the same for both particles), plain, or
//!   renormalised (`L_i : G_i` with the raw gradient `G_i`, exact for linear fields also where
//!   the support is cut by a free surface; `sph_core::terms::gradient`).
//! - The diffusive term of delta-SPH: `psi_ij = 2 (rho_j - rho_i) (x_j - x_i) / r^2`
//!   (Molteni & Colagrossi 2009) minus `(grad rho_i^L + grad rho_j^L)` with the renormalised
//!   density gradients (Antuono, Colagrossi, Marrone & Molteni 2010), which makes it vanish
//!   for a hydrostatic density profile; or, without gradients, with the hydrostatic part of
//!   the difference taken out (Fourtakas, Dominguez, Vacondio & Rogers 2019,
//!   DualSPHysics's `DensityDT=2`): `rho_j - rho_i - k_ij g . (x_j - x_i)`, `k_ij` the
//!   pair's mean of `rho / c^2`. At rest `grad p = rho g` and `dp = c^2 drho`, so this is the
//!   EOS's hydrostatic density difference, linearised in the pair. Fourtakas et al. take the
//!   Tait inverse about `rho0`, whose linearisation is `rho0 g . dx / c0^2`: at the bottom
//!   of a tank that is off by the 1 % of `rho / rho0` and the 6 % of `c^2 / c0^2`
//!   (hydrostatic N = 40, measured with that linearisation: pressure_linf 0.0093 against
//!   0.0053 with the local `k_ij`).

use sph_core::Vector;

/// `psi_ij . grad W_ij` of the delta-SPH sum, with
/// `psi_ij = -2 drho x_ij / (r^2 + eta^2) - (grad rho_i + grad rho_j)`
/// (`x_ij = x_i - x_j`, `drho` the density difference `rho_j - rho_i`, less its
/// hydrostatic part in Fourtakas's form; the renormalised density gradients only in
/// Antuono's form, `None` otherwise). `psi_ij` is symmetric in the pair, so particle `j`'s
/// term is `-V_i` times this where `i`'s is `V_j`.
#[inline(always)]
pub(crate) fn delta_flux<const D: usize>(
    d: &Vector<D>,
    drho: f64,
    inv_r2_eta2: f64,
    grad_rho: Option<(&Vector<D>, &Vector<D>)>,
    grad_w: &Vector<D>,
) -> f64 {
    let plain = -d * (2.0 * drho * inv_r2_eta2);
    match grad_rho {
        Some((gi, gj)) => (plain - (gi + gj)).dot(grad_w),
        None => plain.dot(grad_w),
    }
}
