// Development driver (not a deliverable): Taylor-Green at N with options from argv.
use sph_core::geometry::lattice_box;
use sph_core::scene::fluid_from_positions;
use sph_core::*;
use std::f64::consts::PI;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args[1].parse().unwrap();
    let pb: f64 = args[2].parse().unwrap();
    let t_end: f64 = args[3].parse().unwrap();
    let opts: Vec<String> = args[4..].to_vec();
    let dx = 1.0 / n as f64;
    let re = 100.0;
    let c0 = 10.0;
    let pts = lattice_box(Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0), dx);
    let fluid = fluid_from_positions(
        &pts,
        dx,
        1.0,
        |x| {
            Vector::<2>::new(
                -(2.0 * PI * x[0]).cos() * (2.0 * PI * x[1]).sin(),
                (2.0 * PI * x[0]).sin() * (2.0 * PI * x[1]).cos(),
            )
        },
        |x| pb - 0.25 * ((4.0 * PI * x[0]).cos() + (4.0 * PI * x[1]).cos()),
    );
    let scene = Scene {
        name: "tg".into(),
        domain_min: Vector::<2>::zeros(),
        domain_max: Vector::<2>::new(1.0, 1.0),
        dx,
        rho0: 1.0,
        c0,
        background_pressure: pb,
        u_ref: 1.0,
        physics: Physics {
            viscosity: Some(1.0 / re),
            periodic: [true, true],
            ..Default::default()
        },
        fluid,
        walls: ParticleSet::new(),
        t_end,
    };
    let mut om = OptionMap::parse(&opts).unwrap();
    let mut s = wcsph::new_solver(&scene, &mut om).unwrap();
    s.set_end_time(t_end);
    let t0 = std::time::Instant::now();
    let mut next = 0.25;
    while s.time() < t_end - 1e-12 {
        if let Err(e) = s.step() {
            println!("ERR {e}");
            break;
        }
        if s.time() >= next {
            next += 0.25;
            let f = s.fields().fluid;
            let t = s.time();
            let b = -8.0 * PI * PI / re;
            let (mut num, mut den, mut rmax, mut vm) = (0.0, 0.0, 0.0f64, 0.0f64);
            for i in 0..f.len() {
                let x = f.x[i];
                let ue = Vector::<2>::new(
                    -(2.0 * PI * x[0]).cos() * (2.0 * PI * x[1]).sin(),
                    (2.0 * PI * x[0]).sin() * (2.0 * PI * x[1]).cos(),
                ) * (b * t).exp();
                num += (f.v[i].norm() - ue.norm()).abs();
                den += ue.norm();
                rmax = rmax.max((f.rho[i] - 1.0).abs());
                vm = vm.max(f.v[i].norm());
            }
            eprintln!(
                "  t={t:.3} L1={:.4} maxdrho={rmax:.4} vmax/exact-1={:.4}",
                num / den,
                vm / (b * t).exp() - 1.0
            );
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let t = s.time();
    let b = -8.0 * PI * PI / re;
    let f = s.fields().fluid;
    let (mut num, mut den, mut vmax) = (0.0, 0.0, 0.0f64);
    for i in 0..f.len() {
        let x = f.x[i];
        let ue = Vector::<2>::new(
            -(2.0 * PI * x[0]).cos() * (2.0 * PI * x[1]).sin(),
            (2.0 * PI * x[0]).sin() * (2.0 * PI * x[1]).cos(),
        ) * (b * t).exp();
        num += (f.v[i].norm() - ue.norm()).abs();
        den += ue.norm();
        vmax = vmax.max(f.v[i].norm());
    }
    println!(
        "N={n} t={t:.4} steps={} wall={wall:.2}s L1={:.5} decay_err={:.5} ups={:.3e} opts={:?}",
        s.steps(),
        num / den,
        (vmax - (b * t).exp()).abs() / (b * t).exp(),
        f.len() as f64 * s.steps() as f64 / wall,
        om.used()
    );
    for (k, v) in s.timings().entries() {
        print!("{k}={v:.2} ");
    }
    println!();
}
