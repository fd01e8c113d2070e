//! Charts for the report (plotters, bitmap backend): line and point charts with linear or
//! log axes, and particle scatter plots coloured by a field. The font is the DejaVu Sans in
//! `assets/`, registered once.

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

/// The font family name the charts use.
pub const FONT: &str = "sans-serif";
/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans.LICENSE`).
const FONT_DATA: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// Chart size in pixels.
pub const SIZE: (u32, u32) = (900, 600);

static REGISTER: Once = Once::new();

/// Registers the font (once per process).
pub fn register() {
    REGISTER.call_once(|| {
        if register_font(FONT, FontStyle::Normal, FONT_DATA).is_err() {
            eprintln!(
                "bench-suite: the bundled font could not be registered; charts will have no text"
            );
        }
    });
}

/// The colour of series `k`.
pub fn colour(k: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    P[k % P.len()]
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A line.
    Line,
    /// Points.
    Points,
    /// A line with points.
    LinePoints,
    /// A dashed black line (exact solutions).
    Exact,
}

/// One series of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Text next to each point (e.g. `N=20`), if any.
    pub point_labels: Vec<String>,
}

impl Series {
    /// A series without point labels.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            point_labels: Vec::new(),
        }
    }
}

/// A chart: title, axis labels (with units), log axes, series.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Log x axis.
    pub log_x: bool,
    /// Log y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
}

fn range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi || lo.is_nan() {
        return None;
    }
    Some(if log {
        // Whole decades, so that the axis has labelled ticks however narrow the data.
        (
            10f64.powf((lo / 1.05).log10().floor()),
            10f64.powf((hi * 1.05).log10().ceil()),
        )
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            lo.abs().max(1e-12) * 0.1
        };
        (lo - pad, hi + pad)
    })
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing a chart: {e}")
}

impl Chart {
    /// Draws the chart into a PNG at `path`. A chart without a drawable point draws a note.
    pub fn draw(&self, path: &Path) -> Result<()> {
        register();
        let keep = |s: &Series| -> Vec<(usize, (f64, f64))> {
            s.points
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, (x, y))| {
                    x.is_finite()
                        && y.is_finite()
                        && (!self.log_x || *x > 0.0)
                        && (!self.log_y || *y > 0.0)
                })
                .collect()
        };
        let all: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| keep(s).into_iter().map(|p| p.1))
            .collect();
        let root = BitMapBackend::new(path, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (Some(xr), Some(yr)) = (
            range(all.iter().map(|p| p.0), self.log_x),
            range(all.iter().map(|p| p.1), self.log_y),
        ) else {
            root.draw(&Text::new(
                format!("{}: no data to plot", self.title),
                (40, 280),
                (FONT, 22).into_font(),
            ))
            .map_err(err)?;
            root.present().map_err(err)?;
            return Ok(());
        };
        let mut b = ChartBuilder::on(&root);
        b.caption(&self.title, (FONT, 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90);
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(&self.x_label)
                    .y_desc(&self.y_label)
                    .label_style((FONT, 15))
                    .axis_desc_style((FONT, 18))
                    .draw()
                    .map_err(err)?;
                for (k, s) in self.series.iter().enumerate() {
                    let pts: Vec<(usize, (f64, f64))> = keep(s);
                    if pts.is_empty() {
                        continue;
                    }
                    let c = if s.style == Style::Exact {
                        BLACK
                    } else {
                        colour(k)
                    };
                    let xy: Vec<(f64, f64)> = pts.iter().map(|p| p.1).collect();
                    let legend_line = move |(x, y): (i32, i32)| {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(3))
                    };
                    match s.style {
                        Style::Line | Style::LinePoints => {
                            chart
                                .draw_series(LineSeries::new(xy.clone(), c.stroke_width(2)))
                                .map_err(err)?
                                .label(&s.label)
                                .legend(legend_line);
                        }
                        Style::Exact => {
                            chart
                                .draw_series(DashedLineSeries::new(
                                    xy.clone(),
                                    8,
                                    5,
                                    BLACK.stroke_width(2),
                                ))
                                .map_err(err)?
                                .label(&s.label)
                                .legend(legend_line);
                        }
                        Style::Points => {
                            chart
                                .draw_series(xy.iter().map(|&p| Circle::new(p, 3, c.filled())))
                                .map_err(err)?
                                .label(&s.label)
                                .legend(move |(x, y)| Circle::new((x + 12, y), 4, c.filled()));
                        }
                    }
                    if s.style == Style::LinePoints {
                        chart
                            .draw_series(xy.iter().map(|&p| Circle::new(p, 4, c.filled())))
                            .map_err(err)?;
                    }
                    if !s.point_labels.is_empty() {
                        chart
                            .draw_series(pts.iter().filter_map(|(i, p)| {
                                s.point_labels.get(*i).map(|t| {
                                    EmptyElement::at(*p)
                                        + Text::new(t.clone(), (6, -16), (FONT, 14).into_font())
                                })
                            }))
                            .map_err(err)?;
                    }
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font((FONT, 15))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(err)?;
            }};
        }
        let (x0, x1, y0, y1) = (xr.0, xr.1, yr.0, yr.1);
        match (self.log_x, self.log_y) {
            (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
            (true, false) => body!(b
                .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(err)?),
            (false, true) => body!(b
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?),
            (true, true) => body!(b
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(err)?),
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

/// Blue (low) to red (high) through green and yellow, for `s` in `[0, 1]`.
pub fn heat(s: f64) -> RGBColor {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let hsl = HSLColor(0.66 * (1.0 - s), 0.9, 0.45);
    let (r, g, b) = hsl.rgb();
    RGBColor(r, g, b)
}

/// A particle scatter: positions `(x, y)` coloured by `value`, walls grey; one panel per
/// field `(name with unit, values)`.
pub fn scatter(
    path: &Path,
    title: &str,
    xy: &[(f64, f64)],
    walls: &[(f64, f64)],
    fields: &[(&str, Vec<f64>)],
    axes: (&str, &str),
) -> Result<()> {
    register();
    let root =
        BitMapBackend::new(path, (900 * fields.len().max(1) as u32, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        title.to_string(),
        (20, 8),
        (FONT, 24).into_font(),
    ))
    .map_err(err)?;
    let panels = body.split_evenly((1, fields.len().max(1)));
    let every = xy.iter().chain(walls);
    let xr = range(every.clone().map(|p| p.0), false).unwrap_or((0.0, 1.0));
    let yr = range(every.map(|p| p.1), false).unwrap_or((0.0, 1.0));
    for (panel, (name, values)) in panels.iter().zip(fields) {
        let (lo, hi) = values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = if hi > lo { hi - lo } else { 1.0 };
        let caption = format!("{name}: blue {lo:.3e} .. red {hi:.3e}");
        let mut chart = ChartBuilder::on(panel)
            .caption(caption, (FONT, 17))
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(axes.0)
            .y_desc(axes.1)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                walls
                    .iter()
                    .map(|&p| Circle::new(p, 1, RGBColor(170, 170, 170).filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(
                xy.iter()
                    .zip(values)
                    .map(|(&p, &v)| Circle::new(p, 2, heat((v - lo) / span).filled())),
            )
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_draw_with_log_axes_and_without_data() {
        let dir = std::env::temp_dir().join(format!("bench-suite-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = Series::new(
            "a",
            vec![(1.0, 0.1), (2.0, 0.02), (4.0, 0.004)],
            Style::LinePoints,
        );
        s.point_labels = vec!["N=10".into(), "N=20".into(), "N=40".into()];
        let c = Chart {
            title: "t".into(),
            x_label: "wall time (s)".into(),
            y_label: "error (-)".into(),
            log_x: true,
            log_y: true,
            series: vec![
                s,
                Series::new("exact", vec![(1.0, 0.1), (4.0, 0.01)], Style::Exact),
            ],
        };
        c.draw(&dir.join("a.png")).unwrap();
        let empty = Chart {
            series: vec![],
            ..c
        };
        empty.draw(&dir.join("b.png")).unwrap();
        scatter(
            &dir.join("c.png"),
            "s",
            &[(0.0, 0.0), (1.0, 1.0)],
            &[(0.5, -0.1)],
            &[("p (Pa)", vec![0.0, 1.0])],
            ("x (m)", "y (m)"),
        )
        .unwrap();
        for f in ["a.png", "b.png", "c.png"] {
            assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 1000, "{f}");
        }
        assert_eq!(heat(0.0), heat(-1.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
