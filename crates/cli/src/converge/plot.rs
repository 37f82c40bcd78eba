//! study.svg: two log-log panels, error against wall time and error against h (or dt), one line per
//! variant, with reference slopes on the second.
//!
//! The plot is drawn here, in the binary, and not in drape-study: the library returns the study's
//! data and leaves the picture to its caller (a notebook plots with matplotlib), so neither plotters
//! nor a drawing decision becomes part of the library's API or of the Python bindings' build.
//!
//! **Reading an order off the plot.** The error-against-h panel carries dashed reference lines of slope
//! 1 and 2 (`O(h)`, `O(h²)`; `O(dt)`, `O(dt²)` for a time-step study) and, when the Richardson
//! extrapolation estimated an order `p` other than those, one of slope `p`. Each runs over the data's h
//! range through a point a factor 0.7 below the finest point of the variant with the smallest error
//! there, so it sits just under the data without covering it. Both axes are labelled at every decade
//! ([`crate::plot::LogAxis`]), with light ticks at 2..9 times each decade.

use plotters::coord::combinators::{LogCoord, WithKeyPoints};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use drape_study::converge::{ConvergeStudy, Refines, step_size};

use crate::error::CliError;
use crate::plot::{LogAxis, log_label};

/// A variant's name, its (wall time, error) and its (h or dt, error) points.
type Series = (String, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// Line colours that stay apart in print and for colour-blind readers (Okabe and Ito's palette).
const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// study.svg of a whole study.
pub fn svg(study: &ConvergeStudy) -> Result<String, CliError> {
    let header = &study.header;
    let points = &study.points;
    let analysis = study.analysis.as_deref().unwrap_or_default();
    let (x_name, step) = match header.refines {
        Refines::Time => ("time step dt (s)", "dt"),
        _ => ("mesh size h (m)", "h"),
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
    // Orders to draw reference slopes for: 1 and 2, and a Richardson order that is neither.
    let mut orders: Vec<f64> = vec![1.0, 2.0];
    for p in analysis.iter().filter_map(|a| a.richardson_order) {
        if orders.iter().all(|q| (q - p).abs() > 0.15) && p.is_finite() && p > 0.0 && p < 8.0 {
            orders.push(p);
        }
    }
    let fail = |e: String| CliError::Failed(format!("drawing study.svg: {e}"));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1280, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (title, body) = root.split_vertically(36);
        title
            .titled(
                &format!(
                    "convergence of {} ({} reference)",
                    header.probe.describe(),
                    analysis.first().map_or("no", |a| a.reference_kind.as_str())
                ),
                ("sans-serif", 20),
            )
            .map_err(|e| fail(e.to_string()))?;
        let areas = body.split_evenly((1, 2));
        let plots: [(String, &str, bool); 2] = [
            ("error against wall time".to_string(), "wall time (s)", true),
            (format!("error against {step}"), x_name, false),
        ];
        let errors = LogAxis::covering(
            series
                .iter()
                .flat_map(|(_, t, s)| t.iter().chain(s).map(|p| p.1)),
            1.6,
        );
        for (area, (caption, x_desc, by_time)) in areas.iter().zip(plots) {
            let data: Vec<(f64, f64)> = series
                .iter()
                .flat_map(|(_, t, s)| if by_time { t.clone() } else { s.clone() })
                .collect();
            let xs = LogAxis::covering(data.iter().map(|p| p.0), 1.6);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 18))
                .margin(18)
                // room for the last x label (`2×10⁻¹`), centred on the frame's right edge
                .margin_right(40)
                .x_label_area_size(50)
                .y_label_area_size(76)
                .build_cartesian_2d(
                    xs.range
                        .clone()
                        .log_scale()
                        .with_key_points(xs.major.clone())
                        .with_light_points(xs.minor.clone()),
                    errors
                        .range
                        .clone()
                        .log_scale()
                        .with_key_points(errors.major.clone())
                        .with_light_points(errors.minor.clone()),
                )
                .map_err(|e| fail(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(x_desc)
                .y_desc(format!("error of {}", header.probe.describe()))
                .x_label_formatter(&|v| log_label(*v))
                .y_label_formatter(&|v| log_label(*v))
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 16))
                .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
                .light_line_style(RGBColor(236, 236, 236).stroke_width(1))
                .draw()
                .map_err(|e| fail(e.to_string()))?;
            if !by_time {
                draw_slopes(&mut chart, &series, &orders, step).map_err(fail)?;
            }
            for (k, (name, time, size)) in series.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let pts = if by_time { time.clone() } else { size.clone() };
                chart
                    .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                    .map_err(|e| fail(e.to_string()))?;
                // Markers cycle with the colours, so that lines differ in grey print too; the legend
                // entry (line and marker) hangs on the markers.
                let line = move |(x, y): (i32, i32)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(-2, 0), (22, 0)], colour.stroke_width(2))
                };
                let drawn = match k % 3 {
                    0 => chart
                        .draw_series(pts.iter().map(|&c| Circle::new(c, 4, colour.filled())))
                        .map(|a| {
                            a.label(name.as_str()).legend(move |(x, y)| {
                                line((x, y)) + Circle::new((10, 0), 4, colour.filled())
                            });
                        }),
                    1 => chart
                        .draw_series(
                            pts.iter()
                                .map(|&c| TriangleMarker::new(c, 5, colour.filled())),
                        )
                        .map(|a| {
                            a.label(name.as_str()).legend(move |(x, y)| {
                                line((x, y)) + TriangleMarker::new((10, 0), 5, colour.filled())
                            });
                        }),
                    _ => chart
                        .draw_series(
                            pts.iter()
                                .map(|&c| Cross::new(c, 4, colour.stroke_width(2))),
                        )
                        .map(|a| {
                            a.label(name.as_str()).legend(move |(x, y)| {
                                line((x, y)) + Cross::new((10, 0), 4, colour.stroke_width(2))
                            });
                        }),
                };
                drawn.map_err(|e| fail(e.to_string()))?;
            }
            chart
                .configure_series_labels()
                // where converging data leaves room: top left against h (the error falls with h),
                // top right against wall time (it falls as time grows)
                .position(if by_time {
                    SeriesLabelPosition::UpperRight
                } else {
                    SeriesLabelPosition::UpperLeft
                })
                .label_font(("sans-serif", 15))
                .background_style(WHITE)
                .border_style(RGBColor(120, 120, 120))
                .margin(8)
                .draw()
                .map_err(|e| fail(e.to_string()))?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}

/// The chart type of both panels.
type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<WithKeyPoints<LogCoord<f64>>, WithKeyPoints<LogCoord<f64>>>,
>;

/// Dashed lines `e = C s^p` for each order `p`, over the data's step range, through a point a factor
/// 0.7 below the smallest error at the finest step (inside the error axis, which is padded by 1.6).
fn draw_slopes(
    chart: &mut Chart<'_, '_>,
    series: &[Series],
    orders: &[f64],
    step: &str,
) -> Result<(), String> {
    let pts: Vec<(f64, f64)> = series.iter().flat_map(|s| s.2.iter().copied()).collect();
    let (Some(s_min), Some(s_max)) = (
        pts.iter().map(|p| p.0).min_by(f64::total_cmp),
        pts.iter().map(|p| p.0).max_by(f64::total_cmp),
    ) else {
        return Ok(());
    };
    if s_max <= s_min {
        return Ok(());
    }
    let anchor = pts
        .iter()
        .filter(|p| p.0 == s_min)
        .map(|p| p.1)
        .min_by(f64::total_cmp)
        .unwrap_or(1.0)
        * 0.7;
    let greys = [
        RGBColor(90, 90, 90),
        RGBColor(150, 150, 150),
        RGBColor(120, 60, 150),
    ];
    for (i, &p) in orders.iter().enumerate() {
        let colour = greys[i.min(greys.len() - 1)];
        let c = anchor / s_min.powf(p);
        // a straight line on log-log axes: its two ends
        let line = [(s_min, anchor), (s_max, c * s_max.powf(p))];
        let (dash, gap) = if i == 0 { (8, 5) } else { (3, 4) };
        let label = match p {
            1.0 => format!("O({step})"),
            2.0 => format!("O({step}²)"),
            p => format!("O({step}^{p:.2}) (Richardson)"),
        };
        chart
            .draw_series(DashedLineSeries::new(
                line,
                dash,
                gap,
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| {
                DashedPathElement::new(
                    vec![(x - 2, y), (x + 22, y)],
                    dash,
                    gap,
                    colour.stroke_width(2),
                )
            });
    }
    Ok(())
}
