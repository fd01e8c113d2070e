//! Exact FVPM geometry of top-hat supports in 2D (the exact computation of Quinlan, Lobovsky &
//! Nestor 2014; the formulas below are derived here).
//!
//! With `W_i = 1` on the disc `D_i` of radius `R_i` and 0 outside, `sigma` counts the discs
//! that contain a point and `psi_i = 1 / sigma` on `D_i`: piecewise constant on the
//! arrangement of circles. `grad W_j = -n_j delta(dD_j)` (n_j the outward normal of circle j)
//! lies on circle j, where `sigma` jumps by one, so `Gamma_ij = int psi_i grad W_j / sigma`
//! is taken as the limit of a smoothed step: across the circle `W_j` rises from 0 to 1 while
//! `sigma = s + W_j`, s the number of other discs containing the point, and
//! `int_0^1 dw / (s + w)^2 = 1 / (s (s + 1))`. Hence, for `j != i`,
//!
//! `Gamma_ij = - sum over the arcs of circle j inside D_i and Omega of  N_arc / (s (s + 1))`,
//!
//! with s counted on each arc (it includes i) and, for the arc from angle t1 to t2,
//! `N_arc = int n ds = R_j (sin t2 - sin t1, cos t1 - cos t2)`. The breakpoints on circle j
//! are its intersection angles with every neighbour circle and with the walls; s is the
//! number of neighbour intervals that contain the arc, and the arc's midpoint is tested
//! against the walls.
//!
//! - Wall vectors `beta_i^b = int_{dOmega} psi_i n dS`: the wall segments inside `D_i` are
//!   cut at every neighbour's chord and each piece adds `n length / (discs containing it)`.
//! - Free-surface vectors: an arc of circle i inside `Omega` that no other disc covers
//!   (s = 0) bounds the covered region, where `psi_i` drops from 1 to 0; it adds `N_arc` to
//!   `beta_i^f` (zero for a covered domain).
//! - Volumes by the divergence theorem, `V_i = (1/2) int_Omega psi_i div(x - x_i)
//!   = (1/2) [int_{dOmega} psi_i (x - x_i) . n dS - int_Omega (x - x_i) . grad psi_i dx]`, where
//!   `grad psi_i` is `+n_j / (s (s + 1))` on the arcs of circle `j != i` inside `D_i` and
//!   `-n_i / (s + 1)` on the arcs of circle i; on an arc of circle k,
//!   `int (x - x_i) . n_k ds = (x_k - x_i) . N_arc + R_k^2 (t2 - t1)`.
//!
//! Each arc integral is computed once, on the circle it lies on: the row of i holds, per
//! neighbour j, the contribution of the arcs of circle i covered by j, which is `Gamma_ji`;
//! `Gamma_ij` is the mirror entry's value. `beta_ij = -beta_ji` is therefore exact, and the
//! conservation law `sum_j beta_ij + beta_i^b + beta_i^f = 0` holds to round-off (it is the
//! divergence theorem on each face of the arrangement). Different radii are allowed.
//! On each circle the interval ends are sorted once; the coverage count per arc comes from
//! a difference array and each neighbour's share from prefix sums over the arcs, so a
//! particle with k neighbours costs O(k log k) (walls: O(k) per wall piece). The crossings
//! are kept as unit vectors (cosine and sine from the triangle of the two centres, no
//! trigonometric call), sorted by a pseudo-angle; one `atan2` per arc gives the swept angle
//! that the volume needs.

use crate::domain::Domain;
use crate::interface::{GeometryError, InterfaceGeometry, InterfaceVectors, PairList, Supports};
use crate::rows::{leaf_count, par_rows, PerEntry, PerRow};
use sph_core::Vector;
use std::f64::consts::{FRAC_PI_2, TAU};

/// Relative distance below which two supports of equal radius count as coincident.
const COINCIDENT_TOLERANCE: f64 = 1e-12;

type V2 = Vector<2>;

/// Exact geometry of top-hat supports in 2D (see the module doc).
#[derive(Clone, Debug, Default)]
pub struct TopHat {
    /// Whether the volumes are computed (on by default; they cost an `atan2` per arc).
    skip_volumes: bool,
    /// Per entry (i, j): the arcs of circle i covered by j, i.e. `Gamma_ji`.
    arc_vector: Vec<V2>,
    /// Per entry (i, j): `int (x - x_j) . n_i / (s (s + 1))` over those arcs.
    arc_moment: Vec<f64>,
    sums: Vec<RowSums>,
    scratch: Vec<Scratch>,
}

/// Per-particle sums of the arc and wall pass.
#[derive(Clone, Copy, Debug, Default)]
struct RowSums {
    /// `int (x - x_i) . n_i / (s + 1)` over the arcs of circle i inside Omega.
    own_moment: f64,
    free: V2,
    wall: V2,
    /// `int psi_i (x - x_i) . n dS` over the walls.
    wall_moment: f64,
    /// A neighbour whose support coincides with this one.
    coincident: Option<u32>,
}

#[derive(Clone, Debug, Default)]
struct Scratch {
    /// `x_j - x_i` per neighbour.
    d: Vec<V2>,
    r2: Vec<f64>,
    /// How each neighbour covers circle i.
    cover: Vec<Cover>,
    /// The events on circle i.
    events: Vec<Event>,
    /// Coverage count changes per arc.
    diff: Vec<i32>,
    /// Prefix sums over the arcs of `(N_arc, R^2 dt) / (s (s + 1))`.
    prefix: Vec<(V2, f64)>,
    /// Breakpoints along a wall.
    breaks: Vec<f64>,
}

/// How a neighbour's disc covers the circle of particle i.
#[derive(Clone, Copy, Debug)]
enum Cover {
    /// Not at all (inside disc i, or tangent).
    None,
    /// Entirely.
    Full,
    /// The arcs between two event positions (cyclically).
    Arc { start: u32, end: u32 },
}

/// A point on the circle of particle i where the coverage or the wall side may change.
#[derive(Clone, Copy, Debug)]
struct Event {
    /// Sort key: the pseudo-angle of `u`.
    key: f64,
    /// `2 k` (start of neighbour k's interval), `2 k + 1` (its end) or [`NO_NEIGHBOUR`].
    tag: u32,
    /// Unit vector from the centre to the point.
    u: V2,
}

impl Event {
    fn new(u: V2, key: f64, tag: u32) -> Self {
        Self { key, tag, u }
    }
    fn at(u: V2, tag: u32) -> Self {
        Self::new(u, pseudo_angle(u), tag)
    }
}

/// Event tag of a sentinel or wall crossing.
const NO_NEIGHBOUR: u32 = u32::MAX;

impl TopHat {
    /// A top-hat geometry with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }
}

impl InterfaceGeometry<2> for TopHat {
    fn name(&self) -> &'static str {
        "top-hat-exact"
    }

    fn set_volumes(&mut self, on: bool) {
        self.skip_volumes = !on;
    }

    fn compute(
        &mut self,
        domain: &Domain<2>,
        s: Supports<'_, 2>,
        out: &mut InterfaceVectors<2>,
    ) -> Result<(), GeometryError> {
        if !domain.obstacles().is_empty() {
            return Err(GeometryError::NoObstacles { method: "top-hat" });
        }
        out.pairs.build(domain, s)?;
        out.resize_to_pairs();
        let n = s.len();
        let m = out.pairs.entries();
        self.arc_vector.resize(m, V2::zeros());
        self.arc_moment.resize(m, 0.0);
        self.sums.resize(n, RowSums::default());
        self.scratch.resize_with(leaf_count(n), Scratch::default);
        let pairs: &PairList<2> = &out.pairs;
        let skip_volumes = self.skip_volumes;
        par_rows(
            &pairs.offsets,
            (
                (
                    PerEntry(&mut self.arc_vector),
                    PerEntry(&mut self.arc_moment),
                ),
                PerRow(&mut self.sums),
            ),
            &mut self.scratch,
            &|i, ((PerEntry(vec), PerEntry(mom)), PerRow(sums)), sc| {
                sums[0] = circle_row(domain, s, pairs, i, vec, mom, sc, !skip_volumes);
            },
        );
        if let Some((i, j)) = self
            .sums
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.coincident.map(|j| (i, j as usize)))
        {
            return Err(GeometryError::Coincident {
                first: i,
                second: j,
            });
        }
        let (arc_vector, arc_moment, sums) = (&self.arc_vector, &self.arc_moment, &self.sums);
        let mut none = vec![(); leaf_count(n)];
        par_rows(
            &pairs.offsets,
            (
                (PerEntry(&mut out.gamma), PerEntry(&mut out.gamma_rev)),
                (
                    PerEntry(&mut out.beta),
                    (
                        PerRow(&mut out.volume),
                        (PerRow(&mut out.beta_wall), PerRow(&mut out.beta_free)),
                    ),
                ),
            ),
            &mut none,
            &|i,
              (
                (PerEntry(g), PerEntry(gr)),
                (PerEntry(b), (PerRow(v), (PerRow(bw), PerRow(bf)))),
            ),
              _: &mut ()| {
                let mut moment = 0.0;
                for (k, e) in pairs.row(i).enumerate() {
                    let mi = pairs.mirror[e] as usize;
                    g[k] = arc_vector[mi];
                    gr[k] = arc_vector[e];
                    b[k] = arc_vector[mi] - arc_vector[e];
                    moment += arc_moment[mi];
                }
                let r = &sums[i];
                v[0] = if skip_volumes {
                    f64::NAN
                } else {
                    0.5 * (r.wall_moment + r.own_moment - moment)
                };
                bw[0] = r.wall;
                bf[0] = r.free;
            },
        );
        Ok(())
    }
}

/// A monotone stand-in for the polar angle of a unit vector, in `[0, 4)` (the "diamond
/// angle": each quadrant maps linearly in tan to one unit, so nearby angles stay apart to
/// round-off everywhere, and a half turn adds exactly 2).
#[inline(always)]
fn pseudo_angle(u: V2) -> f64 {
    let (x, y) = (u[0], u[1]);
    if y >= 0.0 {
        if x > 0.0 {
            y / (x + y)
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// The angle swept from `u1` to `u2` counter-clockwise, in `[0, 2 pi]`, given the
/// difference of their pseudo-angles (which says whether it exceeds a half turn).
#[inline(always)]
fn swept_angle(u1: V2, u2: V2, pseudo_gap: f64) -> f64 {
    let t = (u1[0] * u2[1] - u1[1] * u2[0]).atan2(u1.dot(&u2));
    if pseudo_gap <= 2.0 {
        // At most a half turn: a result near -pi is +pi, a tiny negative one is 0.
        if t < -FRAC_PI_2 {
            t + TAU
        } else {
            t.max(0.0)
        }
    } else if t > FRAC_PI_2 {
        t // just over a half turn, rounded below pi
    } else {
        t + TAU
    }
}

/// The unit vector halfway along the counter-clockwise arc from `u1` to `u2`, given the
/// difference of their pseudo-angles (the bisector, reversed beyond a half turn).
#[inline(always)]
fn arc_midpoint(u1: V2, u2: V2, pseudo_gap: f64) -> V2 {
    let m = u1 + u2;
    let len = m.norm();
    if len < 1e-12 {
        return V2::new(-u1[1], u1[0]); // a half turn
    }
    if pseudo_gap <= 2.0 {
        m / len
    } else {
        -m / len
    }
}

/// The arcs of circle i and the wall pieces inside disc i: writes the per-entry arc vectors
/// and (with `volumes`) moments of row i and returns its sums.
#[allow(clippy::too_many_arguments)]
fn circle_row(
    domain: &Domain<2>,
    s: Supports<'_, 2>,
    pairs: &PairList<2>,
    i: usize,
    vec: &mut [V2],
    mom: &mut [f64],
    sc: &mut Scratch,
    volumes: bool,
) -> RowSums {
    let (xi, ri) = (s.x[i], s.radius[i]);
    let row = pairs.row(i);
    let mut sums = RowSums::default();
    sc.d.clear();
    sc.r2.clear();
    for e in row.clone() {
        let rj = s.radius[pairs.neighbour[e] as usize];
        sc.d.push(-pairs.r_ij[e]);
        sc.r2.push(rj * rj);
    }
    vec.fill(V2::zeros());
    mom.fill(0.0);

    // Events on circle i: the ends of each neighbour's covered interval, the wall
    // crossings, and the sentinels at angle 0 and 2 pi, as unit vectors from x_i.
    let east = V2::new(1.0, 0.0);
    sc.events.clear();
    sc.events.push(Event::new(east, 0.0, NO_NEIGHBOUR));
    sc.events.push(Event::new(east, 4.0, NO_NEIGHBOUR));
    sc.cover.clear();
    for (k, e) in row.clone().enumerate() {
        let d = sc.d[k];
        let dist = d.norm();
        let rj = sc.r2[k].sqrt();
        let scale = ri + rj;
        if dist <= COINCIDENT_TOLERANCE * scale && (ri - rj).abs() <= COINCIDENT_TOLERANCE * scale {
            sums.coincident = Some(pairs.neighbour[e]);
            return sums;
        }
        if dist + ri <= rj {
            sc.cover.push(Cover::Full);
            continue;
        }
        if dist + rj <= ri {
            sc.cover.push(Cover::None); // disc j inside disc i: the circles do not cross
            continue;
        }
        // The crossings are at the direction of x_j rotated by -+ alpha.
        let cos_half = ((ri * ri + dist * dist - rj * rj) / (2.0 * ri * dist)).clamp(-1.0, 1.0);
        let sin_half = (1.0 - cos_half * cos_half).sqrt();
        if sin_half == 0.0 {
            sc.cover.push(Cover::None); // tangent: no arc
            continue;
        }
        let (c, sn) = (d[0] / dist, d[1] / dist);
        let start = V2::new(c * cos_half + sn * sin_half, sn * cos_half - c * sin_half);
        let end = V2::new(c * cos_half - sn * sin_half, sn * cos_half + c * sin_half);
        sc.cover.push(Cover::Arc { start: 0, end: 0 });
        sc.events.push(Event::at(start, 2 * k as u32));
        sc.events.push(Event::at(end, 2 * k as u32 + 1));
    }
    let mut walls_cut = false;
    for w in domain.walls() {
        let t = (domain.wall_position(w) - xi[w.axis]) / ri;
        if t.abs() < 1.0 {
            walls_cut = true;
            let h = (1.0 - t * t).sqrt();
            let (u1, u2) = if w.axis == 0 {
                (V2::new(t, h), V2::new(t, -h))
            } else {
                (V2::new(h, t), V2::new(-h, t))
            };
            sc.events.push(Event::at(u1, NO_NEIGHBOUR));
            sc.events.push(Event::at(u2, NO_NEIGHBOUR));
        }
    }
    sc.events.sort_unstable_by(|a, b| a.key.total_cmp(&b.key));
    let events = sc.events.len();

    // Positions of the interval ends; the coverage count per arc as a difference array
    // (arc a runs from event a to event a + 1; an interval from position p to q covers
    // arcs p..q, cyclically).
    sc.diff.clear();
    sc.diff.resize(events, 0);
    for (pos, ev) in sc.events.iter().enumerate() {
        if ev.tag != NO_NEIGHBOUR {
            if let Cover::Arc { start, end } = &mut sc.cover[(ev.tag / 2) as usize] {
                if ev.tag % 2 == 0 {
                    *start = pos as u32;
                } else {
                    *end = pos as u32;
                }
            }
        }
    }
    let mut full = 0i32;
    for c in &sc.cover {
        match *c {
            Cover::Full => full += 1,
            Cover::None => {}
            Cover::Arc { start, end } => {
                let (p, q) = (start as usize, end as usize);
                sc.diff[p] += 1;
                sc.diff[q] -= 1;
                if p > q {
                    // Wraps through angle 0: also covers arcs 0..q and stops at the end.
                    sc.diff[0] += 1;
                    sc.diff[events - 1] -= 1;
                }
            }
        }
    }

    // Sweep the arcs: per-particle sums and prefix sums of the arc weights.
    let r2i = ri * ri;
    sc.prefix.clear();
    sc.prefix.push((V2::zeros(), 0.0));
    let mut count = full;
    for arc in 0..events - 1 {
        count += sc.diff[arc];
        let (e1, e2) = (sc.events[arc], sc.events[arc + 1]);
        let mut weight = (V2::zeros(), 0.0);
        let gap = e2.key - e1.key;
        if gap > 0.0 {
            let inside = !walls_cut || domain.contains(&(xi + arc_midpoint(e1.u, e2.u, gap) * ri));
            if inside {
                // int n ds = R (sin t2 - sin t1, cos t1 - cos t2).
                let arc_n = V2::new(e2.u[1] - e1.u[1], e1.u[0] - e2.u[0]) * ri;
                let sweep = if volumes {
                    r2i * swept_angle(e1.u, e2.u, gap)
                } else {
                    0.0
                };
                let cover = count as usize;
                sums.own_moment += sweep / (cover + 1) as f64;
                if cover == 0 {
                    sums.free += arc_n;
                } else {
                    let c = 1.0 / (cover * (cover + 1)) as f64;
                    weight = (arc_n * c, sweep * c);
                }
            }
        }
        let last = sc.prefix[arc];
        sc.prefix.push((last.0 + weight.0, last.1 + weight.1));
    }

    // Each neighbour's share: the weights of the arcs it covers.
    let total = sc.prefix[events - 1];
    let between = |p: usize, q: usize| {
        let (a, b) = (sc.prefix[p], sc.prefix[q]);
        (b.0 - a.0, b.1 - a.1)
    };
    for k in 0..sc.cover.len() {
        let (vector, sweep) = match sc.cover[k] {
            Cover::None => continue,
            Cover::Full => total,
            Cover::Arc { start, end } => {
                let (p, q) = (start as usize, end as usize);
                if p < q {
                    between(p, q)
                } else {
                    let (a, b) = (between(p, events - 1), between(0, q));
                    (a.0 + b.0, a.1 + b.1)
                }
            }
        };
        vec[k] = -vector;
        // (x - x_j) = (x_i - x_j) + R_i n on circle i.
        mom[k] = (-sc.d[k]).dot(&vector) + sweep;
    }

    // Wall pieces inside disc i.
    for w in domain.walls() {
        let (a, b) = (w.axis, 1 - w.axis);
        let delta = domain.wall_position(w) - xi[a];
        if delta.abs() >= ri {
            continue;
        }
        let half = (r2i - delta * delta).sqrt();
        let (mut lo, mut hi) = (-half, half);
        if !domain.periodic()[b] {
            lo = lo.max(domain.min()[b] - xi[b]);
            hi = hi.min(domain.max()[b] - xi[b]);
        }
        if !(hi > lo) {
            continue;
        }
        sc.breaks.clear();
        sc.breaks.push(lo);
        sc.breaks.push(hi);
        for k in 0..sc.d.len() {
            let dk = delta - sc.d[k][a];
            let h2 = sc.r2[k] - dk * dk;
            if h2 > 0.0 {
                let h = h2.sqrt();
                for t in [sc.d[k][b] - h, sc.d[k][b] + h] {
                    if t > lo && t < hi {
                        sc.breaks.push(t);
                    }
                }
            }
        }
        sc.breaks.sort_unstable_by(f64::total_cmp);
        let normal = w.normal::<2>();
        for piece in 0..sc.breaks.len() - 1 {
            let (t1, t2) = (sc.breaks[piece], sc.breaks[piece + 1]);
            if !(t2 > t1) {
                continue;
            }
            let tm = 0.5 * (t1 + t2);
            let mut count = 1usize;
            for k in 0..sc.d.len() {
                let dk = delta - sc.d[k][a];
                let dt = tm - sc.d[k][b];
                if dk * dk + dt * dt < sc.r2[k] {
                    count += 1;
                }
            }
            let share = (t2 - t1) / count as f64;
            sums.wall += normal * share;
            sums.wall_moment += delta * w.sign() * share;
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(t: f64) -> V2 {
        V2::new(t.cos(), t.sin())
    }

    #[test]
    fn pseudo_angle_is_monotone_and_a_half_turn_adds_two() {
        let n = 10_000;
        let mut last = -1.0;
        for k in 0..n {
            let t = TAU * k as f64 / n as f64;
            let p = pseudo_angle(unit(t));
            assert!(
                p > last && (0.0..4.0).contains(&p),
                "t {t}: {p} after {last}"
            );
            last = p;
            if t < std::f64::consts::PI {
                let q = pseudo_angle(unit(t + std::f64::consts::PI));
                assert!((q - p - 2.0).abs() < 1e-12, "t {t}");
            }
        }
    }

    #[test]
    fn swept_angle_covers_zero_to_a_full_turn() {
        for &(t1, dt) in &[
            (0.3, 0.0),
            (0.3, 1e-9),
            (1.0, 1.0),
            (2.0, std::f64::consts::PI - 1e-9),
            (2.0, std::f64::consts::PI + 1e-9),
            (5.0, 4.0),
            (0.0, TAU - 1e-9),
        ] {
            let (u1, u2) = (unit(t1), unit(t1 + dt));
            let mut gap = pseudo_angle(u2) - pseudo_angle(u1);
            if gap < 0.0 || (gap == 0.0 && dt > 1.0) {
                gap += 4.0;
            }
            let got = swept_angle(u1, u2, gap);
            assert!((got - dt).abs() < 1e-12, "t1 {t1} dt {dt}: {got}");
        }
        // The full circle between the two sentinels.
        let east = V2::new(1.0, 0.0);
        assert_eq!(swept_angle(east, east, 4.0), TAU);
    }
}
