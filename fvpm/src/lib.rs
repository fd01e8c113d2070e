//! fvpm: the finite volume particle method (Hietel, Steiner & Struckmeier 2000; Keck; Quinlan,
//! Nestor & Lobovsky). Not implemented yet: the bench-suite lists the variant as such and a
//! run with it is a clear error.
