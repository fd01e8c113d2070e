//! Velocity-divergence cleaning (Tricco & Price 2012, adapted to the velocity field): a scalar
//! `psi` with `d psi_i / dt = -c^2 rho_i div v_i - sigma c psi_i / h` (here summed as
//! `c^2 sum_j m_j v_ij . grad W_ij`) whose gradient `-sum_j m_j (psi_i/rho_i^2 + psi_j/rho_j^2)
//! grad W_ij` enters the momentum equation and carries divergence errors away as waves.

/// The pair's cleaning factor, `-(psi_i / rho_i^2 + psi_j / rho_j^2)`: the force is it
/// times `m_j grad W_ij` (with the pressure's, [`crate::momentum::pressure_coefficient`]).
/// The psi rate's pair term `c^2 m_j v_ij . grad W_ij` is that of the velocity divergence.
#[inline(always)]
pub(crate) fn cleaning_coefficient(psi_i: f64, inv_rho_i: f64, psi_j: f64, inv_rho_j: f64) -> f64 {
    -(psi_i * inv_rho_i * inv_rho_i + psi_j * inv_rho_j * inv_rho_j)
}

/// The damping of psi, `-sigma c psi / h`.
#[inline(always)]
pub(crate) fn cleaning_damping(sigma: f64, c: f64, psi: f64, h: f64) -> f64 {
    -(sigma * c * psi / h)
}
