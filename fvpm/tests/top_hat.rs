//! Tests of the exact top-hat geometry: closed form on a square lattice, conservation,
//! antisymmetry, volumes, different radii, free surfaces, the volume rate.

mod common;

use common::*;
use fvpm::{GeometryError, InterfaceGeometry, InterfaceVectors, Supports, TopHat};
use std::f64::consts::FRAC_PI_4;

/// Square lattice of spacing 1 with R = 0.8: each circle meets its 4 axis and 4 diagonal
/// neighbours (next ones are 2 > 2R away). With a = acos(1 / 2R), b = acos(1 / (sqrt 2 R))
/// (45 deg < a, a - 45 deg < b), a circle is covered, going from the direction of an axis
/// neighbour towards a diagonal one, by 1 other disc up to 45 deg - b, 2 up to 90 deg - a
/// and 3 up to 45 deg. Integrating n / (s (s + 1)) over the arcs inside the neighbour's disc:
/// `beta_ij = 2 A (x_j - x_i) / |x_j - x_i|` with
/// `A_axis = 2R [sin(45-b)/2 + (cos a - sin(45-b))/6 + (sin a - cos a)/12]` and
/// `A_diag = 2R [sin(a-45)/12 + (sin b - sin(a-45))/6]`; V_i = 1.
#[test]
fn square_lattice_matches_the_closed_form() {
    let r: f64 = 0.8;
    let a = (1.0 / (2.0 * r)).acos();
    let b = (1.0 / (2f64.sqrt() * r)).acos();
    assert!(a > FRAC_PI_4 && b > a - FRAC_PI_4);
    let s1 = (FRAC_PI_4 - b).sin();
    let a_axis = 2.0 * r * (s1 / 2.0 + (a.cos() - s1) / 6.0 + (a.sin() - a.cos()) / 12.0);
    let s2 = (a - FRAC_PI_4).sin();
    let a_diag = 2.0 * r * (s2 / 12.0 + (b.sin() - s2) / 6.0);

    let n = 8;
    let domain = square(n, n, 1.0, true);
    let x = lattice(n, n, 1.0, 0.0, 1);
    let g = top_hat(&domain, &x, &vec![r; x.len()]);
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        assert_eq!(g.pairs.row(i).len(), 8, "particle {i}");
        assert!((g.volume[i] - 1.0).abs() < 1e-13, "V_{i} = {}", g.volume[i]);
        for e in g.pairs.row(i) {
            let to_j = -g.pairs.r_ij[e];
            let dist = to_j.norm();
            let amp = if (dist - 1.0).abs() < 1e-12 {
                a_axis
            } else {
                a_diag
            };
            let want = to_j * (2.0 * amp / dist);
            worst = worst.max((g.beta[e] - want).norm());
        }
    }
    println!("A_axis {a_axis:.15}, A_diag {a_diag:.15}, worst |beta - closed form| {worst:.2e}");
    assert!(worst < 1e-13);
}

#[test]
fn conservation_holds_to_round_off_on_regular_and_jittered_lattices() {
    let n = 12;
    for periodic in [true, false] {
        for jitter in [0.0, 0.1, 0.2] {
            let domain = square(n, n, 1.0, periodic);
            let x = lattice(n, n, 1.0, jitter, 7);
            let g = top_hat(&domain, &x, &vec![1.5; x.len()]);
            let rel = max_residual(&g) / max_beta(&g);
            let area: f64 = g.volume.iter().sum();
            println!(
                "periodic {periodic} jitter {jitter}: max residual / max |beta| {rel:.2e}, \
                 sum V - area {:.2e}, max |beta_free| {:.1e}",
                area - domain.measure(),
                g.beta_free.iter().map(|b| b.norm()).fold(0.0, f64::max)
            );
            assert!(rel < 1e-12, "residual {rel}");
            assert!((area - domain.measure()).abs() < 1e-12 * domain.measure());
            assert!(
                g.beta_free.iter().all(|b| b.norm() < 1e-12),
                "covered domain"
            );
            if !periodic {
                assert!(g.beta_wall.iter().any(|b| b.norm() > 0.1));
            }
            assert_antisymmetric(&g);
        }
    }
}

/// Radii drawn in [1, 2) dx, and a checkerboard of radii 0.7 and 2.2 dx where many small
/// discs lie entirely inside large ones (circles that cover a whole circle or none of it).
#[test]
fn different_radii_keep_conservation_and_volume() {
    let n = 14;
    let x = lattice(n, n, 1.0, 0.15, 3);
    let mut rng = Lcg::new(99);
    let drawn: Vec<f64> = x.iter().map(|_| 1.0 + rng.uniform()).collect();
    let checker: Vec<f64> = (0..x.len())
        .map(|k| if (k % n + k / n) % 2 == 0 { 0.7 } else { 2.2 })
        .collect();
    for (label, radius) in [("radii in [1, 2)", &drawn), ("radii 0.7 / 2.2", &checker)] {
        for periodic in [true, false] {
            let domain = square(n, n, 1.0, periodic);
            let g = top_hat(&domain, &x, radius);
            let rel = max_residual(&g) / max_beta(&g);
            let area: f64 = g.volume.iter().sum();
            println!(
                "{label}, periodic {periodic}: residual {rel:.2e}, sum V - area {:.2e}",
                area - domain.measure()
            );
            assert!(rel < 1e-12);
            assert!((area - domain.measure()).abs() < 1e-12 * domain.measure());
            assert!(g.volume.iter().all(|&v| v > 0.0));
            assert_antisymmetric(&g);
        }
    }
    // The checkerboard does nest discs: some small disc lies inside a large neighbour.
    let nested =
        (0..x.len()).any(|i| (0..x.len()).any(|j| (x[i] - x[j]).norm() + checker[i] <= checker[j]));
    assert!(nested);
}

/// A blob that does not fill the box: the uncovered arcs give free-surface vectors and the
/// law still closes; the volumes add up to the area of the union of discs, which for two
/// discs is known.
#[test]
fn free_surface_closes_the_law_and_two_discs_have_the_union_area() {
    let domain = square(20, 20, 1.0, false);
    let x: Vec<V2> = lattice(6, 6, 1.0, 0.15, 5)
        .into_iter()
        .map(|p| p + V2::new(7.0, 7.0))
        .collect();
    let g = top_hat(&domain, &x, &vec![1.3; x.len()]);
    assert!(max_residual(&g) < 1e-12 * max_beta(&g));
    assert!(g.beta_free.iter().any(|b| b.norm() > 0.1));

    let (r, d) = (1.0, 1.2);
    let x = vec![V2::new(5.0, 5.0), V2::new(5.0 + d, 5.0)];
    let g = top_hat(&domain, &x, &[r, r]);
    let half = (d / (2.0 * r)).acos();
    let lens = 2.0 * r * r * half - 0.5 * d * (4.0 * r * r - d * d).sqrt();
    let want = std::f64::consts::PI * r * r - 0.5 * lens;
    assert!((g.volume[0] - want).abs() < 1e-14 && (g.volume[1] - want).abs() < 1e-14);
    assert!(max_residual(&g) < 1e-14);
}

/// dV_i/dt from the interface vectors against a central difference of V_i along a random
/// velocity field, with walls, jitter and different radii.
#[test]
fn volume_rate_matches_a_finite_difference() {
    let n = 10;
    let domain = square(n, n, 1.0, false);
    let x = lattice(n, n, 1.0, 0.15, 11);
    let mut rng = Lcg::new(5);
    let radius: Vec<f64> = x.iter().map(|_| 1.2 + 0.5 * rng.uniform()).collect();
    let v: Vec<V2> = x
        .iter()
        .map(|_| V2::new(rng.symmetric(), rng.symmetric()))
        .collect();
    let g = top_hat(&domain, &x, &radius);
    let mut rate = vec![0.0; x.len()];
    g.volume_rate(&v, &mut rate);
    let eps = 1e-6;
    let shifted = |sign: f64| -> Vec<f64> {
        let y: Vec<V2> = x
            .iter()
            .zip(&v)
            .map(|(p, u)| p + u * (sign * eps))
            .collect();
        top_hat(&domain, &y, &radius).volume
    };
    let (plus, minus) = (shifted(1.0), shifted(-1.0));
    let mut worst: f64 = 0.0;
    for i in 0..x.len() {
        worst = worst.max(((plus[i] - minus[i]) / (2.0 * eps) - rate[i]).abs());
    }
    let scale = rate.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    println!("dV/dt: max |finite difference - formula| {worst:.2e}, max |dV/dt| {scale:.2e}");
    assert!(scale > 0.1);
    assert!(worst < 1e-6 * scale);
}

#[test]
fn coincident_supports_are_an_error() {
    let domain = square(6, 6, 1.0, false);
    let x = vec![V2::new(2.0, 2.0), V2::new(3.0, 2.0), V2::new(2.0, 2.0)];
    let mut g = InterfaceVectors::new();
    let err = TopHat::new()
        .compute(
            &domain,
            Supports {
                x: &x,
                radius: &[1.0; 3],
            },
            &mut g,
        )
        .unwrap_err();
    assert!(matches!(err, GeometryError::Coincident { .. }), "{err}");
}

/// Without volumes (a solver that integrates them), the interface and boundary vectors are
/// the same to the last bit, and the volumes are NaN.
#[test]
fn vectors_without_volumes_are_identical() {
    let n = 10;
    for periodic in [true, false] {
        let domain = square(n, n, 1.0, periodic);
        let x = lattice(n, n, 1.0, 0.2, 3);
        let radius = vec![1.2; x.len()];
        let with = top_hat(&domain, &x, &radius);
        let mut without = InterfaceVectors::new();
        let mut method = TopHat::new();
        method.set_volumes(false);
        method
            .compute(
                &domain,
                Supports {
                    x: &x,
                    radius: &radius,
                },
                &mut without,
            )
            .unwrap();
        assert_eq!(with.beta, without.beta);
        assert_eq!(with.gamma, without.gamma);
        assert_eq!(with.beta_wall, without.beta_wall);
        assert_eq!(with.beta_free, without.beta_free);
        assert!(without.volume.iter().all(|v| v.is_nan()));
    }
}
