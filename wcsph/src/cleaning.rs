//! Velocity-divergence cleaning (Tricco & Price 2012, adapted to the velocity field): a scalar
//! `psi` with `d psi_i / dt = -c^2 rho_i div v_i - sigma c psi_i / h` (here summed as
//! `c^2 sum_j m_j v_ij . grad W_ij`) whose gradient `-sum_j m_j (psi_i/rho_i^2 + psi_j/rho_j^2)
//! grad W_ij` enters the momentum equation and carries divergence errors away as waves.

use sph_core::Vector;

/// The pair's cleaning force, `-m_j (psi_i / rho_i^2 + psi_j / rho_j^2) grad W_ij`, with
/// `psi_i / rho_i^2` given.
#[inline(always)]
pub(crate) fn cleaning_force<const D: usize>(
    grad_w: &Vector<D>,
    m_j: f64,
    psi_over_rho2_i: f64,
    psi_j: f64,
    inv_rho_j: f64,
) -> Vector<D> {
    -(grad_w * (m_j * (psi_over_rho2_i + psi_j * inv_rho_j * inv_rho_j)))
}

/// The pair's part of the psi rate, `c^2 m_j v_ij . grad W_ij`.
#[inline(always)]
pub(crate) fn cleaning_rate<const D: usize>(
    c2: f64,
    m_j: f64,
    v_ij: &Vector<D>,
    grad_w: &Vector<D>,
) -> f64 {
    c2 * m_j * v_ij.dot(grad_w)
}

/// The damping of psi, `-sigma c psi / h`.
#[inline(always)]
pub(crate) fn cleaning_damping(sigma: f64, c: f64, psi: f64, h: f64) -> f64 {
    -(sigma * c * psi / h)
}
