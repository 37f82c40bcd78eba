//! stability.svg: one panel per integrator, log dt against log stiffness, a coloured cell per status
//! (green stable, red unstable, orange failed); on the explicit panels the estimated critical dt
//! (`2 / omega_max`, dashed black) and, with `--bisect`, the measured one (blue dots). A legend row
//! under the title names every colour and mark; both axes are labelled at every decade
//! ([`crate::plot::LogAxis`]). Drawn in the binary, not in drape-study, for the reason
//! `converge/plot.rs` gives.

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use drape_study::stability::{StabilityStudy, Status};

use crate::error::CliError;
use crate::plot::{LogAxis, log_label};

/// Geometric cell edges around sorted values: midpoints in log scale, half a step beyond the ends.
fn log_edges(v: &[f64]) -> Vec<f64> {
    let l: Vec<f64> = v.iter().map(|x| x.log10()).collect();
    let step = |i: usize| {
        if l.len() < 2 {
            1.0
        } else if i == 0 {
            l[1] - l[0]
        } else {
            l[i] - l[i - 1]
        }
    };
    let mut e = Vec::with_capacity(l.len() + 1);
    e.push(l[0] - 0.5 * step(0));
    for i in 1..l.len() {
        e.push(0.5 * (l[i - 1] + l[i]));
    }
    e.push(l[l.len() - 1] + 0.5 * step(l.len() - 1));
    e.into_iter().map(|x| 10f64.powf(x)).collect()
}

/// Status colours: green stable, red unstable, orange failed.
const STABLE: RGBColor = RGBColor(90, 180, 90);
const UNSTABLE: RGBColor = RGBColor(210, 60, 60);
const FAILED: RGBColor = RGBColor(240, 160, 40);
/// The measured critical time step's dots.
const MEASURED: RGBColor = RGBColor(20, 60, 200);

/// stability.svg of a study.
pub fn svg(s: &StabilityStudy) -> Result<String, CliError> {
    let p = &s.parameters;
    let (xe, ye) = (log_edges(&p.dt), log_edges(&p.stiffness));
    let mut out = String::new();
    let fail = |e: String| CliError::Failed(format!("drawing stability.svg: {e}"));
    let n = p.integrators.len().max(1);
    let cols = n.min(3);
    let rows = n.div_ceil(cols);
    let y_name = if p.axis == "young" {
        "Young's modulus (Pa)"
    } else {
        "structural spring stiffness (N/m)"
    };
    let explicit = !s.critical.is_empty();
    {
        let width = 440 * cols as u32;
        let root =
            SVGBackend::with_string(&mut out, (width, 400 * rows as u32 + 64)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (top, body) = root.split_vertically(64);
        let (title, legend) = top.split_vertically(30);
        title
            .titled(
                &format!("stability map: {} steps per cell", p.steps),
                ("sans-serif", 18),
            )
            .map_err(|e| fail(e.to_string()))?;
        draw_legend(&legend, explicit).map_err(|e| fail(e.to_string()))?;
        let areas = body.split_evenly((rows, cols));
        let (x0, x1) = (xe[0], xe[xe.len() - 1]);
        let (y0, y1) = (ye[0], ye[ye.len() - 1]);
        let (xs, ys) = (LogAxis::over(x0..x1), LogAxis::over(y0..y1));
        for (area, name) in areas.iter().zip(&p.integrators) {
            let mut chart = ChartBuilder::on(area)
                .caption(name, ("sans-serif", 17))
                .margin(12)
                .x_label_area_size(46)
                .y_label_area_size(64)
                .build_cartesian_2d(
                    (x0..x1)
                        .log_scale()
                        .with_key_points(xs.major.clone())
                        .with_light_points(xs.minor.clone()),
                    (y0..y1)
                        .log_scale()
                        .with_key_points(ys.major.clone())
                        .with_light_points(ys.minor.clone()),
                )
                .map_err(|e| fail(e.to_string()))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("dt (s)")
                .y_desc(y_name)
                .x_label_formatter(&|v| log_label(*v))
                .y_label_formatter(&|v| log_label(*v))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .draw()
                .map_err(|e| fail(e.to_string()))?;
            let rects = s
                .cells
                .iter()
                .filter(|c| c.integrator.name() == name)
                .filter_map(|c| {
                    let i = p.dt.iter().position(|d| *d == c.dt)?;
                    let j = p.stiffness.iter().position(|k| *k == c.stiffness)?;
                    let color = match c.status {
                        Status::Stable => STABLE,
                        Status::Unstable => UNSTABLE,
                        Status::Failed => FAILED,
                    };
                    Some(Rectangle::new(
                        [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                        color.filled(),
                    ))
                });
            chart.draw_series(rects).map_err(|e| fail(e.to_string()))?;
            // Thin white lines between cells, so that neighbours of one colour stay countable.
            let grid = s
                .cells
                .iter()
                .filter(|c| c.integrator.name() == name)
                .filter_map(|c| {
                    let i = p.dt.iter().position(|d| *d == c.dt)?;
                    let j = p.stiffness.iter().position(|k| *k == c.stiffness)?;
                    Some(Rectangle::new(
                        [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                        WHITE.stroke_width(1),
                    ))
                });
            chart.draw_series(grid).map_err(|e| fail(e.to_string()))?;
            let rows: Vec<_> = s
                .critical
                .iter()
                .filter(|c| c.integrator.name() == name)
                .collect();
            if !rows.is_empty() {
                let clip = |v: f64| v.clamp(x0, x1);
                let line: Vec<(f64, f64)> = rows
                    .iter()
                    .map(|c| (clip(c.symplectic_estimate), c.stiffness))
                    .collect();
                chart
                    .draw_series(DashedLineSeries::new(line, 6, 4, BLACK.stroke_width(2)))
                    .map_err(|e| fail(e.to_string()))?;
                let dots = rows.iter().filter_map(|c| {
                    c.measured_stable
                        .filter(|m| *m >= x0 && *m <= x1)
                        .map(|m| Circle::new((m, c.stiffness), 5, MEASURED.filled()))
                });
                chart.draw_series(dots).map_err(|e| fail(e.to_string()))?;
            }
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

/// The legend row: a swatch per status, and the estimate's and the measurement's marks when an
/// explicit integrator was swept.
fn draw_legend(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    explicit: bool,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    let mut x = 16;
    let y = 16;
    for (label, colour) in [
        ("stable", STABLE),
        ("unstable", UNSTABLE),
        ("failed", FAILED),
    ] {
        area.draw(&Rectangle::new(
            [(x, y - 7), (x + 16, y + 7)],
            colour.filled(),
        ))?;
        area.draw(&Text::new(label, (x + 22, y - 8), font.clone()))?;
        x += 30 + 9 * label.len() as i32;
    }
    if explicit {
        x += 12;
        area.draw(&DashedPathElement::new(
            vec![(x, y), (x + 28, y)],
            6,
            4,
            BLACK.stroke_width(2),
        ))?;
        let label = "estimate 2/ω_max";
        area.draw(&Text::new(label, (x + 34, y - 8), font.clone()))?;
        x += 48 + 9 * label.chars().count() as i32;
        area.draw(&Circle::new((x + 6, y), 5, MEASURED.filled()))?;
        area.draw(&Text::new(
            "largest stable dt found by bisection (--bisect)",
            (x + 16, y - 8),
            font,
        ))?;
    }
    Ok(())
}
