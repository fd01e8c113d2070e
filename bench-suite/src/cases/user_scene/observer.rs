//! What a run of a scene file records: its probes (`probes.csv`: pressure and velocity,
//! Shepard-normalised, inside the fluid), wall pressure sensors (`wall_pressure.csv`: the
//! pressure at a point of a wall face, as a transducer reads it; dry: the ambient 0) and
//! height gauges (`heights.csv`: the water height on a vertical line), each sampled
//! [`Observer::samples`] times over the run ([`sph_core::sensors`]).

use crate::cases::{Curve, Observer, Outcome};
use sph_core::sensors::height_gauge;
use sph_core::{Solver, Vector};
use std::collections::BTreeMap;

/// A height gauge: the line from `base` up the last axis (y in 2D, z in 3D), `height` long.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Gauge<const D: usize> {
    /// Its name (the column of `heights.csv`).
    pub name: String,
    /// The lowest point of the line.
    pub base: Vector<D>,
    /// The length of the line.
    pub height: f64,
}

/// The named points and lines a scene file places.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Instruments<const D: usize> {
    /// Probes inside the fluid.
    pub probes: Vec<(String, Vector<D>)>,
    /// Wall pressure sensors.
    pub sensors: Vec<(String, Vector<D>)>,
    /// Height gauges.
    pub gauges: Vec<Gauge<D>>,
}

impl<const D: usize> Instruments<D> {
    /// Whether there is nothing to record.
    pub fn is_empty(&self) -> bool {
        self.probes.is_empty() && self.sensors.is_empty() && self.gauges.is_empty()
    }
}

/// Records the instruments; a row is t, then per probe p and the velocity components, per
/// sensor p, per gauge h.
pub(super) struct SceneObserver<const D: usize> {
    /// What it reads.
    pub instruments: Instruments<D>,
    /// The spacing: a gauge scans its line in steps of half of it.
    pub dx: f64,
    /// Records over the run.
    pub samples: usize,
    /// The rows so far.
    pub rows: Vec<Vec<f64>>,
}

/// Column names as the `'static` header a [`Curve`] takes (a few short strings, once a run).
fn leak_header(names: Vec<String>) -> &'static [&'static str] {
    Box::leak(
        names
            .into_iter()
            .map(|h| &*Box::leak(h.into_boxed_str()))
            .collect::<Vec<&'static str>>()
            .into_boxed_slice(),
    )
}

/// The velocity components' names.
const COMPONENTS: [&str; 3] = ["u", "v", "w"];

impl<const D: usize> Observer<D> for SceneObserver<D> {
    crate::cases::table_state!(rows);

    fn record(&mut self, solver: &dyn Solver<D>) {
        let m = &self.instruments;
        if m.is_empty() {
            return;
        }
        let mut row = vec![solver.time()];
        for (_, x) in &m.probes {
            match solver.probe(x) {
                Some(p) => {
                    row.push(p.p);
                    row.extend(p.v.iter());
                }
                None => row.extend([f64::NAN; 4].iter().take(1 + D)),
            }
        }
        row.extend(
            m.sensors
                .iter()
                .map(|(_, x)| solver.wall_pressure(x).unwrap_or(0.0)),
        );
        let kernel_sum = |x: &Vector<D>| solver.probe(x).map_or(0.0, |p| p.shepard);
        row.extend(
            m.gauges
                .iter()
                .map(|g| height_gauge(kernel_sum, g.base, D - 1, g.height, 0.5 * self.dx)),
        );
        self.rows.push(row);
    }

    fn samples(&self) -> usize {
        self.samples
    }

    fn finish(&mut self, _solver: Option<&dyn Solver<D>>) -> Outcome {
        let m = &self.instruments;
        let rows = std::mem::take(&mut self.rows);
        let (probe_width, sensor_width) = (m.probes.len() * (1 + D), m.sensors.len());
        // Columns [from, to) of every row, after t.
        let columns = |from: usize, to: usize| -> Vec<Vec<f64>> {
            rows.iter()
                .map(|r| {
                    std::iter::once(r[0])
                        .chain(r[1 + from..1 + to].iter().copied())
                        .collect()
                })
                .collect()
        };
        let mut curves = Vec::new();
        if !m.probes.is_empty() {
            let mut header = vec!["t".to_string()];
            for (n, _) in &m.probes {
                header.push(format!("{n}_p"));
                header.extend(COMPONENTS[..D].iter().map(|c| format!("{n}_{c}")));
            }
            curves.push(Curve {
                file: "probes.csv",
                header: leak_header(header),
                rows: columns(0, probe_width),
            });
        }
        if !m.sensors.is_empty() {
            let header = std::iter::once("t".to_string())
                .chain(m.sensors.iter().map(|(n, _)| n.clone()))
                .collect();
            curves.push(Curve {
                file: "wall_pressure.csv",
                header: leak_header(header),
                rows: columns(probe_width, probe_width + sensor_width),
            });
        }
        if !m.gauges.is_empty() {
            let header = std::iter::once("t".to_string())
                .chain(m.gauges.iter().map(|g| g.name.clone()))
                .collect();
            let from = probe_width + sensor_width;
            curves.push(Curve {
                file: "heights.csv",
                header: leak_header(header),
                rows: columns(from, from + m.gauges.len()),
            });
        }
        Outcome {
            metrics: BTreeMap::new(),
            curves,
        }
    }
}
