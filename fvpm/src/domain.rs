//! The fluid domain of the FVPM geometry: an axis-aligned box whose axes are each periodic
//! or closed by two plane walls (the tanks and cavities of the bench cases); a face of a
//! closed axis may be open instead (the scene's outflow side, the top of a tank), where it
//! neither cuts the supports nor holds the fluid, which leaves there.
//!
//! On a periodic axis the box length is the period and displacements take the minimum image
//! ([`GridSpec::minimum_image`]); on a closed axis the two faces `x_a = min_a` and
//! `x_a = max_a` are walls that cut the particle supports. The boundary vectors of the FVPM
//! are integrals over these faces.
//!
//! Inside the box, solid obstacles may stand: axis-aligned boxes ([`Obstacle`]) that hold no
//! fluid, whose faces in the fluid ([`ObstacleFace`]: those not lying on a wall of the box)
//! are walls too. A box domain with obstacles has no periodic axis.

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
    obstacles: Vec<Obstacle<D>>,
    faces: Vec<ObstacleFace>,
}

/// A solid box `[min, max]` standing in the domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle<const D: usize> {
    /// Lower corner.
    pub min: Vector<D>,
    /// Upper corner.
    pub max: Vector<D>,
}

impl<const D: usize> Obstacle<D> {
    /// Whether `x` lies strictly inside the box, by more than `eps` on every axis.
    #[inline(always)]
    pub fn holds(&self, x: &Vector<D>, eps: f64) -> bool {
        (0..D).all(|a| x[a] > self.min[a] + eps && x[a] < self.max[a] - eps)
    }
    /// For `x` outside the box or on it: the unit normal from the box towards `x` and the
    /// distance (on a face, the normal of the face `x` lies on: of the first such axis).
    #[inline(always)]
    pub fn away(&self, x: &Vector<D>) -> (Vector<D>, f64) {
        let d = x - self.nearest_point(x);
        let gap = d.norm();
        if gap > 0.0 {
            return (d / gap, gap);
        }
        let mut n = Vector::<D>::zeros();
        if let Some(a) = (0..D).find(|&a| x[a] <= self.min[a] || x[a] >= self.max[a]) {
            n[a] = if x[a] <= self.min[a] { -1.0 } else { 1.0 };
        }
        (n, 0.0)
    }
    /// The point of the closed box nearest to `x` (`x` itself inside).
    #[inline(always)]
    pub fn nearest_point(&self, x: &Vector<D>) -> Vector<D> {
        Vector::<D>::from_fn(|a, _| x[a].clamp(self.min[a], self.max[a]))
    }
}

/// A face of an obstacle that the fluid touches: the plane `x_axis = position` over the
/// obstacle's extent on the other axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleFace {
    /// Index of the obstacle in [`Domain::obstacles`].
    pub obstacle: usize,
    /// The axis the face is normal to.
    pub axis: usize,
    /// True for the obstacle's upper face (`x_axis = max_axis`), where the fluid lies above
    /// and the normal out of the fluid is `-e_axis`.
    pub upper: bool,
    /// The face's coordinate on its axis.
    pub position: f64,
}

impl ObstacleFace {
    /// The sign of the normal out of the fluid (into the obstacle) along the face's axis.
    #[inline(always)]
    pub fn sign(&self) -> f64 {
        if self.upper {
            -1.0
        } else {
            1.0
        }
    }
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
            obstacles: Vec::new(),
            faces: Vec::new(),
        })
    }
    /// The domain with solid boxes standing in it; an obstacle must lie in the box, and the
    /// box may have no periodic axis (the lattice of the quadrature is cut at the obstacles'
    /// faces on its walled axes).
    pub fn with_obstacles(mut self, obstacles: Vec<Obstacle<D>>) -> Result<Self, String> {
        if obstacles.is_empty() {
            return Ok(self);
        }
        if let Some(a) = (0..D).find(|&a| self.periodic[a]) {
            return Err(format!(
                "an obstacle in a domain periodic on axis {a} (obstacles need walled axes)"
            ));
        }
        let eps = self.tie();
        for (k, o) in obstacles.iter().enumerate() {
            if (0..D).any(|a| {
                !(o.max[a] - o.min[a] > eps)
                    || o.min[a] < self.min[a] - eps
                    || o.max[a] > self.max[a] + eps
            }) {
                return Err(format!(
                    "obstacle {k} [{:?}, {:?}] is empty or leaves the box [{:?}, {:?}]",
                    o.min.as_slice(),
                    o.max.as_slice(),
                    self.min.as_slice(),
                    self.max.as_slice()
                ));
            }
        }
        self.faces.clear();
        for (k, o) in obstacles.iter().enumerate() {
            for axis in 0..D {
                for (upper, position) in [(false, o.min[axis]), (true, o.max[axis])] {
                    let on_wall = (position - self.min[axis]).abs() <= eps
                        || (position - self.max[axis]).abs() <= eps;
                    if !on_wall {
                        self.faces.push(ObstacleFace {
                            obstacle: k,
                            axis,
                            upper,
                            position,
                        });
                    }
                }
            }
        }
        self.obstacles = obstacles;
        Ok(self)
    }
    /// The solid boxes standing in the domain.
    pub fn obstacles(&self) -> &[Obstacle<D>] {
        &self.obstacles
    }
    /// The faces of the obstacles that the fluid touches.
    pub fn obstacle_faces(&self) -> &[ObstacleFace] {
        &self.faces
    }
    /// The extent of an obstacle face on an axis other than its own: `[min, max]` of its
    /// obstacle there.
    #[inline(always)]
    pub fn face_extent(&self, face: &ObstacleFace, axis: usize) -> (f64, f64) {
        let o = &self.obstacles[face.obstacle];
        (o.min[axis], o.max[axis])
    }
    /// The round-off tolerance of positions in this box.
    #[inline(always)]
    pub fn tie(&self) -> f64 {
        1e-9 * self.length().max()
    }
    /// The obstacle that holds `x` strictly inside, if any.
    #[inline(always)]
    pub fn obstacle_holding(&self, x: &Vector<D>) -> Option<usize> {
        let eps = self.tie();
        self.obstacles.iter().position(|o| o.holds(x, eps))
    }
    /// `x` moved out of any obstacle that holds it, onto that obstacle's nearest face
    /// in the fluid.
    pub fn out_of_obstacles(&self, x: &Vector<D>) -> Vector<D> {
        let Some(k) = self.obstacle_holding(x) else {
            return *x;
        };
        let mut best: Option<(f64, ObstacleFace)> = None;
        for f in self.faces.iter().filter(|f| f.obstacle == k) {
            let d = (f.position - x[f.axis]).abs();
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, *f));
            }
        }
        let mut y = *x;
        if let Some((_, f)) = best {
            y[f.axis] = f.position;
        }
        y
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
    /// nothing) and inside no obstacle.
    #[inline(always)]
    pub fn contains(&self, x: &Vector<D>) -> bool {
        (0..D).all(|a| self.periodic[a] || self.within(a, x[a]))
            && (self.obstacles.is_empty() || self.obstacle_holding(x).is_none())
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
