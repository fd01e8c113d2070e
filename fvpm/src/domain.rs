//! The fluid domain of the FVPM geometry: an axis-aligned box whose axes are each periodic
//! or closed by two plane walls (the tanks and cavities of the bench cases); a face of a
//! closed axis may be open instead (the scene's outflow side, the top of a tank), where it
//! neither cuts the supports nor holds the fluid, which leaves there.
//!
//! On a periodic axis the box length is the period and displacements take the minimum image
//! ([`GridSpec::minimum_image`]); on a closed axis the two faces `x_a = min_a` and
//! `x_a = max_a` are walls that cut the particle supports. The boundary vectors of the FVPM
//! are integrals over these faces.

use crate::interface::GeometryError;
use sph_core::neighbours::GridError;
use sph_core::{GridSpec, Vector};

/// An axis-aligned box domain with periodic or walled axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain<const D: usize> {
    min: Vector<D>,
    max: Vector<D>,
    periodic: [bool; D],
    open: [[bool; 2]; D],
}

/// One wall face of a [`Domain`]: the plane `x_axis = min_axis` (lower) or `max_axis` (upper).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Wall {
    /// The axis the face is normal to.
    pub axis: usize,
    /// True for the face at `max`, false for the face at `min`.
    pub upper: bool,
}

impl Wall {
    /// The outward unit normal (pointing out of the fluid).
    pub fn normal<const D: usize>(&self) -> Vector<D> {
        let mut n = Vector::<D>::zeros();
        n[self.axis] = if self.upper { 1.0 } else { -1.0 };
        n
    }
    /// The sign of the outward normal along its axis (+1 upper, -1 lower).
    pub fn sign(&self) -> f64 {
        if self.upper {
            1.0
        } else {
            -1.0
        }
    }
}

impl<const D: usize> Domain<D> {
    /// The box `[min, max]` with the given periodic axes.
    pub fn new(min: Vector<D>, max: Vector<D>, periodic: [bool; D]) -> Result<Self, GeometryError> {
        for a in 0..D {
            let l = max[a] - min[a];
            if !(l > 0.0) || !l.is_finite() {
                return Err(GeometryError::Grid(GridError::BadBox {
                    axis: a,
                    min: min[a],
                    max: max[a],
                }));
            }
        }
        Ok(Self {
            min,
            max,
            periodic,
            open: [[false; 2]; D],
        })
    }
    /// The box with the faces `open[a][k]` (`k` 0 lower, 1 upper) open: no wall there.
    pub fn with_open(mut self, open: [[bool; 2]; D]) -> Self {
        self.open = open;
        self
    }
    /// Whether a face is open.
    #[inline(always)]
    pub fn is_open(&self, a: usize, upper: bool) -> bool {
        self.open[a][usize::from(upper)]
    }
    /// Lower corner.
    pub fn min(&self) -> Vector<D> {
        self.min
    }
    /// Upper corner.
    pub fn max(&self) -> Vector<D> {
        self.max
    }
    /// Periodic axes.
    pub fn periodic(&self) -> [bool; D] {
        self.periodic
    }
    /// Box lengths (the periods on periodic axes).
    pub fn length(&self) -> Vector<D> {
        self.max - self.min
    }
    /// The D-volume of the box (the area in 2D).
    pub fn measure(&self) -> f64 {
        self.length().iter().product()
    }
    /// The wall faces: two per closed axis but the open ones, lower before upper, by axis.
    pub fn walls(&self) -> impl Iterator<Item = Wall> + '_ {
        (0..D)
            .filter(|&a| !self.periodic[a])
            .flat_map(|axis| [false, true].map(|upper| Wall { axis, upper }))
            .filter(|w| !self.is_open(w.axis, w.upper))
    }
    /// The coordinate of a wall face along its axis.
    pub fn wall_position(&self, wall: Wall) -> f64 {
        if wall.upper {
            self.max[wall.axis]
        } else {
            self.min[wall.axis]
        }
    }
    /// Whether `x` is inside the box at every wall face (periodic axes and open faces impose
    /// nothing).
    #[inline(always)]
    pub fn contains(&self, x: &Vector<D>) -> bool {
        (0..D).all(|a| self.periodic[a] || self.within(a, x[a]))
    }
    /// Whether `x` is inside the box on every axis, periodic ones included, open faces
    /// excepted (a centre the pair search can place).
    #[inline(always)]
    pub fn contains_wrapped(&self, x: &Vector<D>) -> bool {
        (0..D).all(|a| self.within(a, x[a]))
    }
    #[inline(always)]
    fn within(&self, a: usize, x: f64) -> bool {
        (x >= self.min[a] || self.is_open(a, false)) && (x <= self.max[a] || self.is_open(a, true))
    }
    /// A cell grid over the box that answers neighbour queries of `radius`.
    pub fn grid_spec(&self, radius: f64) -> Result<GridSpec<D>, GeometryError> {
        Ok(GridSpec::new(self.min, self.max, radius, self.periodic)?)
    }
}
