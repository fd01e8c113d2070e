//! dam-break-3d: SPHERIC benchmark test 2 (Kleefsman, Fekken, Veldman, Iwanowski & Buchner
//! 2005, the MARIN experiment). A water column 0.55 m deep at the far end of a 3.22 x 1 x 1 m
//! open tank collapses onto a box standing on the floor; wall pressure sensors on the box
//! (`sph_core::sensors`, read as a transducer on the face) and height gauges along the tank
//! are compared with the measurements (`data/kleefsman2005_spheric2.csv`).
//!
//! The geometry is laid on the fluid's lattice of spacing dx = 0.55 / N: the tank and the box
//! round to whole cells (at N = 20 the tank is 3.2175 x 0.99 m, the box's front face at
//! x = 0.825 m), the sensors sit on the rounded faces at the stated heights and the gauges at
//! the stated x, all at y = 0.5 m.

use super::user_scene::{export_case, ExportBlock, SceneLayout};
use super::{
    gravity_tank_scene, json_values, wall_layers, Case, CaseInfo, Curve, Observer, Outcome, Setup,
};
use crate::metrics::{first_rise, moving_average, rms_against};
use crate::params::{ParamSpec, Params};
use crate::reference::{Table, KLEEFSMAN};
use anyhow::Result;
use sph_core::boundary::WallSlip;
use sph_core::geometry::{add_box_obstacle, lattice_box, OpenTank};
use sph_core::scene::fluid_from_positions;
use sph_core::sensors::height_gauge;
use sph_core::{Solver, Vector};
use std::collections::BTreeMap;

/// Density of water.
pub const RHO0: f64 = 1000.0;
/// Gravity.
pub const G: f64 = 9.81;
/// Depth of the water column (m); the pressure scale is `rho0 g DEPTH`.
pub const DEPTH: f64 = 0.55;
/// The tank, length x width x height (m).
pub const TANK: [f64; 3] = [3.22, 1.0, 1.0];
/// Where the column starts; it reaches the far wall, over the whole width.
pub const COLUMN_START: f64 = 1.992;
/// The box on the floor, lower and upper corners (m).
pub const OBSTACLE: ([f64; 3], [f64; 3]) = ([0.6635, 0.2985, 0.0], [0.8245, 0.7015, 0.161]);
/// The plane of the sensors and gauges (m).
pub const SENSOR_Y: f64 = 0.5;
/// Heights of P1-P4 on the box's front face (m).
pub const FRONT_SENSORS_Z: [f64; 4] = [0.021, 0.061, 0.101, 0.141];
/// Positions of P5-P8 along the box's top face (m).
pub const TOP_SENSORS_X: [f64; 4] = [0.8035, 0.7635, 0.7235, 0.6835];
/// The height gauges (m).
pub const GAUGES_X: [f64; 4] = [0.496, 0.992, 1.488, 2.638];
/// The sensors' names (the columns of `pressure.csv`).
pub const SENSOR_NAMES: [&str; 8] = ["P1", "P2", "P3", "P4", "P5", "P6", "P7", "P8"];
/// The gauges' names (the columns of `heights.csv`).
pub const GAUGE_NAMES: [&str; 4] = ["h_x0496", "h_x0992", "h_x1488", "h_x2638"];
/// End time (s).
pub const T_END: f64 = 6.0;
/// The front has reached P1 when its pressure first exceeds this share of `rho0 g DEPTH`.
pub const IMPACT_LEVEL: f64 = 0.1;
/// Width of the moving average of the pressures before `p1_rms`, `p3_rms` (s).
pub const AVERAGE_WIDTH: f64 = 0.005;
/// Samples over the run (every 2 ms).
pub const SAMPLES: usize = 3000;
/// The walls rise this many tank heights, as in dam-break-impact: the run-up jet on the far
/// wall (x = 0) rises far past the 1 m rim in WCSPH (at N = 20 with walls of twice the tank's
/// height, particles reached their top, 1.98 m, at t = 1.17 s, fell into the wall block from
/// above and one left the domain through it); below the rim the flow is the same.
pub const HEADROOM: f64 = 3.0;

const PARAMS: &[ParamSpec] = &[];

static INFO: CaseInfo = CaseInfo {
    name: "dam-break-3d",
    summary: "SPHERIC test 2: 3D dam break on a box, pressures and heights against MARIN",
    resolution: "particles across the water depth 0.55 m",
    default_resolution: 20,
    params: PARAMS,
    metrics: &[
        "p1_rms",
        "p3_rms",
        "p1_impact_time_error",
        "h_x0992_rms",
        "h_x2638_rms",
    ],
};

/// The dam-break-3d case.
pub struct DamBreak3d;

/// The measurements, over `[0, T_END]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Times (s).
    pub t: Vec<f64>,
    /// P1 (Pa).
    pub p1: Vec<f64>,
    /// P3 (Pa).
    pub p3: Vec<f64>,
    /// Height at x = 0.992 m (m).
    pub h_x0992: Vec<f64>,
    /// Height at x = 2.638 m (m).
    pub h_x2638: Vec<f64>,
}

/// The MARIN measurements of [`KLEEFSMAN`] up to [`T_END`].
pub fn measured() -> Measured {
    let table = Table::parse(KLEEFSMAN).expect("data/kleefsman2005_spheric2.csv parses");
    let rows: Vec<&Vec<f64>> = table.rows.iter().filter(|r| r[0] <= T_END).collect();
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    Measured {
        t: col(0),
        p1: col(1),
        p3: col(2),
        h_x0992: col(3),
        h_x2638: col(4),
    }
}

/// The time P1 first exceeds [`IMPACT_LEVEL`] `rho0 g DEPTH`, if it does.
pub fn impact_time(t: &[f64], p1: &[f64]) -> Option<f64> {
    first_rise(t, p1, IMPACT_LEVEL * RHO0 * G * DEPTH)
}

/// The CASES.md metrics of a simulated series (t in s, pressures in Pa, heights in m).
pub fn spheric_metrics(
    t: &[f64],
    p1: &[f64],
    p3: &[f64],
    h_x0992: &[f64],
    h_x2638: &[f64],
) -> BTreeMap<String, f64> {
    let m = measured();
    let scale = RHO0 * G * DEPTH;
    let pair = |a: &[f64], b: &[f64]| a.iter().copied().zip(b.iter().copied()).collect::<Vec<_>>();
    let pressure_rms = |p: &[f64], reference: &[f64]| {
        rms_against(
            t,
            &moving_average(t, p, AVERAGE_WIDTH),
            pair(&m.t, reference),
        )
        .0 / scale
    };
    let height_rms =
        |h: &[f64], reference: &[f64]| rms_against(t, h, pair(&m.t, reference)).0 / DEPTH;
    let mut out = BTreeMap::from([
        ("p1_rms".to_string(), pressure_rms(p1, &m.p1)),
        ("p3_rms".to_string(), pressure_rms(p3, &m.p3)),
        ("h_x0992_rms".to_string(), height_rms(h_x0992, &m.h_x0992)),
        ("h_x2638_rms".to_string(), height_rms(h_x2638, &m.h_x2638)),
    ]);
    if let (Some(run), Some(exp)) = (impact_time(t, p1), impact_time(&m.t, &m.p1)) {
        out.insert(
            "p1_impact_time_error".into(),
            (run - exp).abs() / (DEPTH / G).sqrt(),
        );
    }
    out
}

/// The case's geometry at one resolution, laid on the fluid's lattice (the module doc).
struct Geometry {
    /// The spacing.
    dx: f64,
    /// The tank, rounded to whole cells.
    size: Vector<3>,
    /// The box the walls enclose: the tank, its walls [`HEADROOM`] times as high.
    walled: Vector<3>,
    /// The water column, lower and upper corners.
    column: (Vector<3>, Vector<3>),
    /// The box obstacle, lower and upper corners.
    obstacle: (Vector<3>, Vector<3>),
    /// The wall pressure sensors P1 ... P8 on the rounded box.
    sensors: Vec<Vector<3>>,
}

impl Geometry {
    fn at(resolution: usize) -> Result<Self> {
        anyhow::ensure!(
            resolution >= 4,
            "dam-break-3d needs a resolution of at least 4 (the box one cell thick), got {resolution}"
        );
        let dx = DEPTH / resolution as f64;
        let on_lattice = |v: f64| (v / dx).round() * dx;
        let v3 = |a: [f64; 3]| Vector::<3>::from_fn(|k, _| on_lattice(a[k]));
        let size = v3(TANK);
        let mut walled = size;
        walled[2] = HEADROOM * size[2];
        let (lo, hi) = (v3(OBSTACLE.0), v3(OBSTACLE.1));
        let column_lo = Vector::<3>::new(size[0] - on_lattice(TANK[0] - COLUMN_START), 0.0, 0.0);
        let column_hi = Vector::<3>::new(size[0], size[1], DEPTH);
        let mut sensors = Vec::with_capacity(8);
        sensors.extend(FRONT_SENSORS_Z.map(|z| Vector::<3>::new(hi[0], SENSOR_Y, z)));
        sensors.extend(TOP_SENSORS_X.map(|x| Vector::<3>::new(x, SENSOR_Y, hi[2])));
        Ok(Self {
            dx,
            size,
            walled,
            column: (column_lo, column_hi),
            obstacle: (lo, hi),
            sensors,
        })
    }

    /// The base of each height gauge's line, on the floor.
    fn gauge_bases() -> [Vector<3>; 4] {
        GAUGES_X.map(|x| Vector::<3>::new(x, SENSOR_Y, 0.0))
    }
}

impl Case<3> for DamBreak3d {
    fn info(&self) -> &'static CaseInfo {
        &INFO
    }

    /// The tank with its walls, the column (filled from its own lattice, as here), the box,
    /// P1 ... P8 and the four gauges, sampled as here.
    fn scene_file(&self, params: &Params, resolution: usize) -> Option<Result<String>> {
        export_case(self, params, resolution, |_| {
            let g = Geometry::at(resolution)?;
            Ok(SceneLayout {
                min: Vector::zeros(),
                max: g.walled,
                sides: vec!["left", "right", "front", "back", "bottom"],
                lid: None,
                fluid: vec![ExportBlock {
                    own_lattice: true,
                    ..ExportBlock::hydrostatic(g.column.0, g.column.1)
                }],
                obstacles: vec![g.obstacle],
                sensors: SENSOR_NAMES
                    .iter()
                    .zip(&g.sensors)
                    .map(|(n, x)| (n.to_string(), *x))
                    .collect(),
                gauges: GAUGE_NAMES
                    .iter()
                    .zip(Geometry::gauge_bases())
                    .map(|(n, x)| (n.to_string(), x, g.size[2]))
                    .collect(),
                samples: Some(SAMPLES),
            })
        })
    }

    fn setup(&self, _params: &Params, resolution: usize) -> Result<Setup<3>> {
        let geometry = Geometry::at(resolution)?;
        let Geometry {
            dx,
            size,
            walled,
            column: (column_lo, column_hi),
            obstacle: (lo, hi),
            ..
        } = geometry;
        let fluid = fluid_from_positions(
            &lattice_box(column_lo, column_hi, dx),
            dx,
            RHO0,
            |_| Vector::zeros(),
            |x| RHO0 * G * (DEPTH - x[2]),
        );
        let layers = wall_layers(dx);
        let mut tank = OpenTank::with_size(walled, dx, RHO0, layers);
        // The box stands on the floor: every face but its bottom touches the water.
        let mut exposed = [[true, true]; 3];
        exposed[2][0] = false;
        add_box_obstacle(&mut tank.walls, &lo, &hi, dx, RHO0, layers, exposed);
        let u_ref = (2.0 * G * DEPTH).sqrt();
        let c0 = 10.0 * u_ref;
        let scene = gravity_tank_scene(
            INFO.name,
            tank,
            fluid,
            dx,
            RHO0,
            G,
            u_ref,
            WallSlip::FreeSlip,
            T_END,
        );
        let derived = json_values([
            ("c0", c0),
            ("g", G),
            ("rho0", RHO0),
            ("dx", dx),
            ("tank_length", size[0]),
            ("tank_width", size[1]),
            ("obstacle_front_x", hi[0]),
            ("obstacle_top_z", hi[2]),
            ("u_ref", u_ref),
        ]);
        Ok(Setup {
            scene,
            derived,
            observer: Box::new(SphericObserver {
                sensors: geometry.sensors,
                gauge_top: size[2],
                dx,
                rows: Vec::new(),
            }),
        })
    }
}

/// Records `pressure.csv` (P1-P8, dry: the ambient 0) and `heights.csv` (the four gauges).
struct SphericObserver {
    sensors: Vec<Vector<3>>,
    gauge_top: f64,
    dx: f64,
    /// t, P1 ... P8, then the four heights.
    rows: Vec<Vec<f64>>,
}

impl Observer<3> for SphericObserver {
    super::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<3>) {
        let mut row = Vec::with_capacity(13);
        row.push(solver.time());
        row.extend(
            self.sensors
                .iter()
                .map(|x| solver.wall_pressure(x).unwrap_or(0.0)),
        );
        let kernel_sum = |x: &Vector<3>| solver.probe(x).map_or(0.0, |p| p.shepard);
        row.extend(
            Geometry::gauge_bases()
                .map(|base| height_gauge(kernel_sum, base, 2, self.gauge_top, 0.5 * self.dx)),
        );
        self.rows.push(row);
    }

    fn samples(&self) -> usize {
        SAMPLES
    }

    fn finish(&mut self, solver: Option<&dyn Solver<3>>) -> Outcome {
        let col = |k: usize| self.rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
        let metrics = match solver {
            Some(_) => spheric_metrics(&col(0), &col(1), &col(3), &col(10), &col(12)),
            None => BTreeMap::new(),
        };
        let rows = std::mem::take(&mut self.rows);
        let pressure = rows.iter().map(|r| r[..9].to_vec()).collect();
        let heights = rows
            .iter()
            .map(|r| {
                std::iter::once(r[0])
                    .chain(r[9..].iter().copied())
                    .collect()
            })
            .collect();
        let curves = vec![
            Curve {
                file: "pressure.csv",
                header: &[
                    "t",
                    SENSOR_NAMES[0],
                    SENSOR_NAMES[1],
                    SENSOR_NAMES[2],
                    SENSOR_NAMES[3],
                    SENSOR_NAMES[4],
                    SENSOR_NAMES[5],
                    SENSOR_NAMES[6],
                    SENSOR_NAMES[7],
                ],
                rows: pressure,
            },
            Curve {
                file: "heights.csv",
                header: &[
                    "t",
                    GAUGE_NAMES[0],
                    GAUGE_NAMES[1],
                    GAUGE_NAMES[2],
                    GAUGE_NAMES[3],
                ],
                rows: heights,
            },
        ];
        Outcome { metrics, curves }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_measurements_load_and_the_metrics_read_known_signals() {
        let m = measured();
        // About 1 kHz over [0, 6] s; the column stands 0.55 m deep at x = 2.638 at first,
        // the gauge at x = 0.992 is dry until the front passes.
        assert!(m.t.len() > 5900 && m.t.len() < 6100, "{}", m.t.len());
        assert!(*m.t.last().unwrap() <= T_END);
        assert!((m.h_x2638[0] - DEPTH).abs() < 0.01);
        assert!(m.h_x0992[0].abs() < 0.005);
        // CASES.md: P1 first passes 0.1 rho0 g 0.55 at 0.393 s.
        let impact = impact_time(&m.t, &m.p1).unwrap();
        assert!((impact - 0.393).abs() < 0.002, "{impact}");
        // The measurements against themselves: every error zero (the pressures after the
        // moving average, which spreads the impact peak, are not).
        let e = spheric_metrics(&m.t, &m.p1, &m.p3, &m.h_x0992, &m.h_x2638);
        assert_eq!(e["p1_impact_time_error"], 0.0);
        assert!(e["h_x0992_rms"] < 1e-12 && e["h_x2638_rms"] < 1e-12);
        assert!(e["p1_rms"] > 0.0 && e["p1_rms"] < 0.05, "{}", e["p1_rms"]);
        // A tank that stays as it starts (a column at rest, dry elsewhere, no pressure at
        // the box): no impact, and height errors of the size of the flow's motion.
        let still = spheric_metrics(
            &m.t,
            &vec![0.0; m.t.len()],
            &vec![0.0; m.t.len()],
            &vec![0.0; m.t.len()],
            &vec![DEPTH; m.t.len()],
        );
        assert!(!still.contains_key("p1_impact_time_error"));
        assert!(still["h_x2638_rms"] > 0.2, "{}", still["h_x2638_rms"]);
        assert!(still["p1_rms"] > 0.1, "{}", still["p1_rms"]);
        // The same impact 0.1 s late: an error of 0.1 / sqrt(0.55 / g).
        let late: Vec<f64> = m.t.iter().map(|t| t + 0.1).collect();
        let e = spheric_metrics(&late, &m.p1, &m.p3, &m.h_x0992, &m.h_x2638);
        assert!((e["p1_impact_time_error"] - 0.1 / (DEPTH / G).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn the_tank_column_box_and_sensors_sit_on_the_lattice() {
        let p = Params::new("dam-break-3d", PARAMS, &[]).unwrap();
        let s = DamBreak3d.setup(&p, 10).unwrap();
        let sc = &s.scene;
        sc.validate().unwrap();
        let dx = 0.055;
        assert!((sc.dx - dx).abs() < 1e-15);
        // The tank rounds to 59 x 18 cells (3.245 x 0.99 m), the column to 22 cells long
        // (1.228 m is 22.3 dx), 10 deep.
        assert_eq!(sc.fluid.len(), 22 * 18 * 10);
        for (x, p) in sc.fluid.x.iter().zip(&sc.fluid.p) {
            assert!(x[0] > 3.245 - 22.0 * dx && x[0] < 3.245);
            assert!((p - RHO0 * G * (DEPTH - x[2])).abs() < 1e-9);
        }
        // The box [0.66, 0.825] x [0.275, 0.715] x [0, 0.165] is wall particles, with
        // normals out of its faces, and no fluid; the floor under it is the tank's.
        let normals = sc.walls.vector(sph_core::geometry::WALL_NORMAL).unwrap();
        let in_box = |x: &Vector<3>| {
            x[0] > 0.66
                && x[0] < 0.825
                && x[1] > 0.275
                && x[1] < 0.715
                && x[2] > 0.0
                && x[2] < 0.165
        };
        let boxed: Vec<usize> = (0..sc.walls.len())
            .filter(|&k| in_box(&sc.walls.x[k]))
            .collect();
        assert_eq!(
            boxed.len(),
            3 * 8 * 3,
            "the box is 3 x 8 x 3 cells, all within the wall layers"
        );
        for &k in &boxed {
            assert!(normals[k][2] >= 0.0, "{:?} {:?}", sc.walls.x[k], normals[k]);
        }
        let front = boxed
            .iter()
            .find(|&&k| (sc.walls.x[k] - Vector::<3>::new(0.7975, 0.4675, 0.0825)).norm() < 1e-9)
            .unwrap();
        assert!((normals[*front] - Vector::<3>::x()).norm() < 1e-12);
        assert!((s.derived["obstacle_front_x"].as_f64().unwrap() - 0.825).abs() < 1e-12);
        assert!((s.derived["obstacle_top_z"].as_f64().unwrap() - 0.165).abs() < 1e-12);
        // The walls rise three times the tank's height (the domain's top).
        assert!((sc.domain_max[2] - 2.97).abs() < 1e-12);
        assert!(sc.walls.x.iter().all(|w| w[2] < 2.97));
        assert!(sc.walls.x.iter().any(|w| w[2] > 2.9));
    }
}
