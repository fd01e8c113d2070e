//! The reference speed `u_ref` of a scene file that gives none, and where it came from.
//!
//! The sound speed of a weakly compressible method is `c0_factor u_ref` (CASES.md: c0 >= 10
//! U_max), so `u_ref` must bound the speeds the flow reaches. A fluid particle at height `h`
//! above the lowest point the fluid can reach, moving at `|v|`, reaches at most
//! `sqrt(|v|^2 + 2 |g| h)` there (its kinetic and potential energy, none lost), so the default is
//! the energy bound `max_i sqrt(|v_i|^2 + 2 |g| h_i)`. It covers both a thrown drop (its
//! initial speed) and a falling one (its fall to the floor), and the collapse of a column (the
//! front of a dam break runs at about `sqrt(2 g H)`, Ritter's `2 sqrt(g H)` at most).
//!
//! A block moves as one at the start, so the bound is taken per block, from its highest
//! point (the top of its bounding box along `-g`, half a spacing above its top particle row)
//! to the floor: the lowest point of the domain box along `g` (a wall or an open side; an
//! obstacle only stands on it). A column at rest on the floor gets `sqrt(2 |g| H)`, H its
//! height, the value of the rule before this one (the tallest block's height), to the bit.
//! Without gravity the bound is the largest initial speed; a moving lid's speed counts too.

use super::region::{corners, Region};
use sph_core::Vector;
use std::fmt;

/// Where a scene's `u_ref` came from.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedSource {
    /// The file's `u_ref`.
    Given,
    /// The energy bound of a fluid block under gravity.
    Fall {
        /// The block (1-based, as in messages).
        block: usize,
        /// Its initial speed.
        speed: f64,
        /// Its highest point, along `-g`.
        top: f64,
        /// The floor, along `-g`.
        floor: f64,
        /// The axis `-g` points along, if it is one (its name in the message).
        axis: Option<usize>,
    },
    /// The largest initial speed (no gravity), of a block.
    InitialSpeed {
        /// The block (1-based).
        block: usize,
    },
    /// The speed of the moving lid.
    Lid,
    /// Nothing moves and nothing falls: the scene has no speed scale.
    None,
}

/// A scene's reference speed and its source.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSpeed {
    /// The speed (m/s).
    pub value: f64,
    /// Where it came from.
    pub source: SpeedSource,
}

/// What the default reads of a fluid block.
pub(super) struct BlockMotion<'a, const D: usize> {
    /// Its region.
    pub region: &'a Region<D>,
    /// Its initial velocity.
    pub velocity: Vector<D>,
    /// Whether it holds fluid particles (an empty block moves nothing).
    pub filled: bool,
}

/// The default `u_ref` (module doc) of `blocks` in the domain box `[lo, hi]` under `gravity`
/// (`None` or zero: none), with a lid moving at `lid_speed`; `given`: the file's value (a
/// faster lid still wins).
pub(super) fn reference_speed<const D: usize>(
    given: Option<f64>,
    blocks: &[BlockMotion<'_, D>],
    lo: &Vector<D>,
    hi: &Vector<D>,
    gravity: Option<Vector<D>>,
    lid_speed: f64,
) -> ReferenceSpeed {
    if let Some(value) = given {
        return if lid_speed > value {
            ReferenceSpeed {
                value: lid_speed,
                source: SpeedSource::Lid,
            }
        } else {
            ReferenceSpeed {
                value,
                source: SpeedSource::Given,
            }
        };
    }
    let gravity = gravity.filter(|g| g.norm() > 0.0);
    let floor = gravity.map(|g| {
        let up = -g / g.norm();
        let floor = corners(lo, hi)
            .iter()
            .map(|c| up.dot(c))
            .fold(f64::INFINITY, f64::min);
        (up, floor)
    });
    // The largest |v|^2 + 2 |g| h over the blocks, and which.
    let mut best: Option<(f64, usize, f64)> = None;
    for (k, b) in blocks.iter().enumerate().filter(|(_, b)| b.filled) {
        let v2 = b.velocity.norm_squared();
        let (energy, top) = match (gravity, floor) {
            (Some(g), Some((up, floor))) => {
                let top = b.region.top(&up);
                (v2 + 2.0 * g.norm() * (top - floor), top)
            }
            _ => (v2, f64::NAN),
        };
        if best.is_none_or(|(e, _, _)| energy > e) {
            best = Some((energy, k, top));
        }
    }
    let (value, mut source) = match best {
        None => (0.0, SpeedSource::None),
        Some((energy, k, top)) => {
            let source = match floor {
                Some((up, floor)) => SpeedSource::Fall {
                    block: k + 1,
                    speed: blocks[k].velocity.norm(),
                    top,
                    floor,
                    axis: (0..D).find(|&a| up[a] == 1.0),
                },
                None => SpeedSource::InitialSpeed { block: k + 1 },
            };
            (energy.sqrt(), source)
        }
    };
    if value <= 0.0 && !matches!(source, SpeedSource::Fall { .. }) {
        source = SpeedSource::None;
    }
    if lid_speed > value {
        return ReferenceSpeed {
            value: lid_speed,
            source: SpeedSource::Lid,
        };
    }
    ReferenceSpeed { value, source }
}

/// A length for a message: six decimals at most, trailing zeros cut (0.7999999999999999 is
/// 0.8, 0 is 0).
fn short(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

impl fmt::Display for ReferenceSpeed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "u_ref = {:.4} m/s: ", self.value)?;
        match &self.source {
            SpeedSource::Given => write!(f, "given in the file"),
            SpeedSource::Fall {
                block,
                speed,
                top,
                floor,
                axis,
            } => {
                let (top, floor) = (short(*top), short(*floor));
                let (name, unit) = match axis {
                    Some(a) => (["x", "y", "z"].get(*a).copied().unwrap_or("height"), " m"),
                    None => ("the height along -g", " m"),
                };
                if *speed > 0.0 {
                    write!(
                        f,
                        "fluid block {block} moving at {speed:.4} m/s and falling from {name} = {top}{unit} to the floor at {name} = {floor}{unit} (sqrt(|v|^2 + 2 |g| h))"
                    )
                } else {
                    write!(
                        f,
                        "free fall of fluid block {block} from {name} = {top}{unit} to the floor at {name} = {floor}{unit}"
                    )
                }
            }
            SpeedSource::InitialSpeed { block } => {
                write!(f, "the largest initial speed, fluid block {block}")
            }
            SpeedSource::Lid => write!(f, "the speed of the lid"),
            SpeedSource::None => write!(f, "nothing moves or falls"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block<const D: usize>(region: &Region<D>, v: Vector<D>) -> BlockMotion<'_, D> {
        BlockMotion {
            region,
            velocity: v,
            filled: true,
        }
    }

    #[test]
    fn a_column_at_rest_on_the_floor_keeps_sqrt_2_g_h_to_the_bit() {
        let (lo, hi) = (Vector::<2>::zeros(), Vector::<2>::new(0.6, 0.4));
        let column = Region::Box(Vector::<2>::zeros(), Vector::<2>::new(0.15, 0.3));
        let g = Vector::<2>::new(0.0, -9.81);
        let u = reference_speed(
            None,
            &[block(&column, Vector::zeros())],
            &lo,
            &hi,
            Some(g),
            0.0,
        );
        assert_eq!(u.value.to_bits(), (2.0 * 9.81 * 0.3f64).sqrt().to_bits());
        assert_eq!(
            u.to_string(),
            "u_ref = 2.4261 m/s: free fall of fluid block 1 from y = 0.3 m to the floor at y = 0 m"
        );
    }

    #[test]
    fn a_thrown_or_falling_drop_sets_u_ref_by_its_energy() {
        let (lo, hi) = (Vector::<3>::zeros(), Vector::<3>::new(1.0, 1.0, 1.0));
        let g = Vector::<3>::new(0.0, 0.0, -9.81);
        let pool = Region::Box(Vector::<3>::zeros(), Vector::<3>::new(1.0, 1.0, 0.1));
        let drop = Region::Sphere(Vector::<3>::new(0.5, 0.5, 0.7), 0.1);
        // At rest, 0.8 m above the floor: its free fall, not the pool's 0.1 m.
        let blocks = [block(&pool, Vector::zeros()), block(&drop, Vector::zeros())];
        let u = reference_speed(None, &blocks, &lo, &hi, Some(g), 0.0);
        assert!(
            (u.value - (2.0 * 9.81 * 0.8f64).sqrt()).abs() < 1e-12,
            "{u}"
        );
        assert!(u.to_string().contains("block 2 from z = 0.8 m"), "{u}");
        // Thrown sideways at 5 m/s: sqrt(25 + 2 g 0.8).
        let thrown = [
            block(&pool, Vector::zeros()),
            block(&drop, Vector::<3>::new(5.0, 0.0, 0.0)),
        ];
        let u = reference_speed(None, &thrown, &lo, &hi, Some(g), 0.0);
        assert!((u.value - (25.0 + 2.0 * 9.81 * 0.8f64).sqrt()).abs() < 1e-12);
        assert!(u.to_string().contains("moving at 5.0000 m/s"), "{u}");
        // An empty block counts for nothing; the file's value wins; a faster lid wins.
        let empty = [
            block(&pool, Vector::zeros()),
            BlockMotion {
                filled: false,
                ..block(&drop, Vector::<3>::new(50.0, 0.0, 0.0))
            },
        ];
        let u = reference_speed(None, &empty, &lo, &hi, Some(g), 0.0);
        assert!((u.value - (2.0 * 9.81 * 0.1f64).sqrt()).abs() < 1e-12);
        let u = reference_speed(Some(3.0), &thrown, &lo, &hi, Some(g), 0.0);
        assert_eq!((u.value, u.source), (3.0, SpeedSource::Given));
        let u = reference_speed(None, &blocks, &lo, &hi, Some(g), 10.0);
        assert_eq!((u.value, u.source), (10.0, SpeedSource::Lid));
        // Without gravity: the largest initial speed; nothing moving: none.
        let u = reference_speed(None, &thrown, &lo, &hi, None, 0.0);
        assert_eq!(u.value, 5.0);
        assert_eq!(u.source, SpeedSource::InitialSpeed { block: 2 });
        let u = reference_speed(None, &blocks, &lo, &hi, None, 0.0);
        assert_eq!((u.value, u.source), (0.0, SpeedSource::None));
    }
}
