//! sph-ale: Riemann-based SPH in arbitrary Lagrangian-Eulerian form (Vila 1999; Marongiu
//! et al.), with MUSCL reconstruction. Not implemented yet: the bench-suite lists the variant
//! as such and a run with it is a clear error.
