//! Momentum: `dv_i/dt = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W_ij + Pi_ij + nu lap v + g`.
//!
//! - The symmetric pressure gradient (Monaghan 1992), [`pressure_coefficient`].
//!
//! The pair factors are per unit mass of the neighbour, `m_j` applied by the caller, so that
//! one evaluation serves both particles of a pair (`m_j` for `i`, `m_i` for `j`).
//! - Monaghan's (1992) artificial viscosity `Pi_ij = -m_j alpha c_bar mu_ij / rho_bar grad W`,
//!   `mu_ij = h v_ij . x_ij / (r^2 + 0.01 h^2)` for approaching pairs, [`monaghan_term`].
//! - The laminar viscosity of Morris, Fox & Zhu (1997): `sph_core::terms::viscosity`.

/// `-(p_i / rho_i^2 + p_j / rho_j^2)`: the factor of `m_j grad W_ij` in the pressure force
/// (`po = p / rho^2`).
#[inline(always)]
pub(crate) fn pressure_coefficient(po_i: f64, po_j: f64) -> f64 {
    -(po_i + po_j)
}

/// `eta^2 / h^2` of Monaghan's artificial viscosity (its customary 0.01).
pub(crate) const MONAGHAN_ETA2_OVER_H2: f64 = 0.01;

/// `alpha c mu_ij / rho_bar` with `mu_ij = h (v_ij . x_ij) / (r^2 + eta^2)`, for an
/// approaching pair (`vr = v_ij . x_ij < 0`): the factor of `m_j grad W_ij` that the
/// artificial viscosity adds to the pressure force.
#[inline(always)]
pub(crate) fn monaghan_term(alpha: f64, c: f64, h: f64, vr: f64, r2: f64, eta2_av: f64) -> f64 {
    let mu = h * vr / (r2 + eta2_av);
    alpha * c * mu
}
