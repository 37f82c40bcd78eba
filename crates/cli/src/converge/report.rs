//! The study's outputs: the terminal table, study.csv, study.json and study.svg (plotters, SVG backend).

use std::fmt::Write as _;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::study::{Header, Point, Refines, VariantAnalysis, step_size};
use crate::error::CliError;

/// study.json: the header, the shard it came from (none for a whole or merged study), the points and,
/// for a whole study, the analysis.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyFile {
    pub header: Header,
    /// `"K/N"` for a partial study written by `--shard`.
    pub shard: Option<String>,
    pub points: Vec<Point>,
    /// Errors and orders; absent in a partial study.
    pub analysis: Option<Vec<VariantAnalysis>>,
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "-".into(), f)
}

/// The point of each row, in analysis order.
fn joined<'a>(
    points: &'a [Point],
    analysis: &'a [VariantAnalysis],
) -> Vec<(&'a Point, &'a super::study::Row)> {
    analysis
        .iter()
        .flat_map(|a| a.rows.iter())
        .filter_map(|r| points.iter().find(|p| p.index == r.index).map(|p| (p, r)))
        .collect()
}

/// The terminal table.
pub fn table(header: &Header, points: &[Point], analysis: &[VariantAnalysis]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "probe {}, reference {}",
        header.probe.describe(),
        match &header.reference {
            super::study::Reference::Analytic { .. } => "analytic",
            super::study::Reference::Finest => "finest",
            super::study::Reference::File { .. } => "file",
        }
    );
    let _ = writeln!(
        s,
        "{:<20} {:>11} {:>9} {:>10} {:>10} {:>12} {:>7} {:>14} {:>5} {:>7}",
        "variant", "cells", "DOFs", "h", "dt", "error", "order", "wall time (s)", "runs", "Newton"
    );
    let mut concurrent = false;
    for (p, r) in joined(points, analysis) {
        concurrent |= p.concurrent;
        let cells = p
            .cells
            .map_or_else(|| "-".into(), |[a, b]| format!("{a}x{b}"));
        let _ = writeln!(
            s,
            "{:<20} {:>11} {:>9} {:>10} {:>10} {:>12} {:>7} {:>13}{} {:>5} {:>7}",
            p.variant,
            cells,
            p.dofs,
            opt(p.h, |v| format!("{v:.4e}")),
            opt(p.dt, |v| format!("{v:.3e}")),
            opt(r.error, |v| format!("{v:.4e}")),
            opt(r.order, |v| format!("{v:.2}")),
            format!("{:.4e}", p.wall_time),
            if p.concurrent { "*" } else { " " },
            p.runs,
            p.newton_iterations
        );
    }
    for a in analysis {
        let _ = writeln!(
            s,
            "{}: reference {} = {:?}{}",
            a.variant,
            a.reference_kind,
            a.reference,
            a.richardson_order
                .map_or_else(String::new, |p| format!(" (Richardson order {p:.3})"))
        );
    }
    let _ = writeln!(
        s,
        "wall time: median of `runs` runs (scene build + solve), repeated until 1 s or 5 runs"
    );
    if concurrent {
        let _ = writeln!(
            s,
            "* ran concurrently with other points (--jobs): not an idle-machine time"
        );
    }
    s
}

/// study.csv: one row per point.
pub fn csv(header: &Header, points: &[Point], analysis: &[VariantAnalysis]) -> String {
    let d = header.probe.components();
    let mut s = String::from(
        "variant,level,cells_x,cells_y,dofs,h,dt,error,order,wall_time_s,runs,concurrent,newton_iterations",
    );
    for k in 0..d {
        let _ = write!(s, ",value_{k}");
    }
    s.push('\n');
    let num = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:e}"));
    for (p, r) in joined(points, analysis) {
        let (cx, cy) = p.cells.map_or((String::new(), String::new()), |[a, b]| {
            (a.to_string(), b.to_string())
        });
        let _ = write!(
            s,
            "\"{}\",{},{cx},{cy},{},{},{},{},{},{:e},{},{},{}",
            p.variant.replace('"', "\"\""),
            p.level,
            p.dofs,
            num(p.h),
            num(p.dt),
            num(r.error),
            num(r.order),
            p.wall_time,
            p.runs,
            p.concurrent,
            p.newton_iterations
        );
        for v in &p.value {
            let _ = write!(s, ",{v:e}");
        }
        s.push('\n');
    }
    s
}

/// A variant's name, its (wall time, error) and its (h or dt, error) points.
type Series = (String, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// study.svg: error against wall time, and error against h (or dt), log-log, one line per variant.
pub fn svg(
    header: &Header,
    points: &[Point],
    analysis: &[VariantAnalysis],
) -> Result<String, CliError> {
    let mut out = String::new();
    let x_name = match header.refines {
        Refines::Time => "dt (s)",
        _ => "h (m)",
    };
    let series: Vec<Series> = analysis
        .iter()
        .map(|a| {
            let mut time = Vec::new();
            let mut size = Vec::new();
            for r in &a.rows {
                let Some(p) = points.iter().find(|p| p.index == r.index) else {
                    continue;
                };
                let Some(e) = r.error.filter(|e| *e > 0.0 && e.is_finite()) else {
                    continue;
                };
                if p.wall_time > 0.0 {
                    time.push((p.wall_time, e));
                }
                if let Some(s) = step_size(header.refines, p).filter(|s| *s > 0.0) {
                    size.push((s, e));
                }
            }
            (a.variant.clone(), time, size)
        })
        .collect();
    let fail = |e: String| CliError::Failed(format!("drawing study.svg: {e}"));
    {
        let root = SVGBackend::with_string(&mut out, (1200, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let areas = root.split_evenly((1, 2));
        let plots: [(&str, &str, bool); 2] = [
            ("error against wall time", "wall time (s)", true),
            ("error against mesh or step size", x_name, false),
        ];
        for (area, (caption, x_desc, by_time)) in areas.iter().zip(plots) {
            let all: Vec<(f64, f64)> = series
                .iter()
                .flat_map(|(_, t, s)| if by_time { t.clone() } else { s.clone() })
                .collect();
            let range = |f: fn(&(f64, f64)) -> f64| {
                let lo = all.iter().map(f).fold(f64::INFINITY, f64::min);
                let hi = all.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
                if lo.is_finite() && hi.is_finite() {
                    (lo / 2.0)..(hi * 2.0)
                } else {
                    1e-3..1.0
                }
            };
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 20))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(range(|p| p.0).log_scale(), range(|p| p.1).log_scale())
                .map_err(|e| fail(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(format!("error ({})", header.probe.describe()))
                .x_label_formatter(&|v| format!("{v:.1e}"))
                .y_label_formatter(&|v| format!("{v:.1e}"))
                .draw()
                .map_err(|e| fail(e.to_string()))?;
            for (k, (name, time, size)) in series.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                let pts = if by_time { time.clone() } else { size.clone() };
                chart
                    .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                    .map_err(|e| fail(e.to_string()))?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                chart
                    .draw_series(PointSeries::of_element(
                        pts,
                        4,
                        color.filled(),
                        &|c, s, st| Circle::new(c, s, st),
                    ))
                    .map_err(|e| fail(e.to_string()))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}
