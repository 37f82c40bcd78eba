//! The study's outputs: stability.json, stability.csv, critical.csv, stability.svg and the terminal table.

use std::fmt::Write as _;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::cell::{Cell, Scheme, Status};
use crate::error::CliError;

/// What was swept and how.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Parameters {
    /// `young` (Pa) or `spring-k` (N/m).
    pub axis: String,
    pub stiffness: Vec<f64>,
    pub dt: Vec<f64>,
    pub integrators: Vec<String>,
    /// Steps per cell.
    pub steps: usize,
    /// Initial perturbation amplitude, relative to the mean rest edge length.
    pub perturbation: f64,
    pub seed: u64,
    /// A cell is unstable when its total energy grows by more than this times its energy scale.
    pub growth_limit: f64,
    pub bisect: bool,
    /// The bisection's final bracket ratio minus one.
    pub bisect_tolerance: f64,
}

/// The critical time step of one explicit integrator at one stiffness.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Critical {
    pub stiffness: f64,
    pub integrator: Scheme,
    /// `omega_max` (rad/s): `omega_max^2` the largest eigenvalue of `M^-1 K` at rest.
    pub omega_max: f64,
    /// `2 / omega_max` (s), drape-integrate's `critical_time_step`.
    pub symplectic_estimate: f64,
    /// The estimate the measurement is compared with: `2 / omega_max` for symplectic Euler and the
    /// baseline, `gamma / omega_max^2` for forward Euler with drag, none for undamped forward Euler.
    pub estimate: Option<f64>,
    pub estimate_kind: String,
    /// Forward Euler with drag `a > 0`: `min(gamma / omega^2, 2 / gamma)`, `gamma = a / m` (median mass).
    pub drag_estimate: Option<f64>,
    /// Forward Euler: the dt at which its growth `(1 - h gamma + h^2 omega^2)^N` reaches the bound
    /// within the `N` steps of a cell.
    pub horizon_estimate: Option<f64>,
    /// The baseline's own sufficient bound (`MassSpring::stable_step`, Gershgorin).
    pub baseline_bound: Option<f64>,
    /// The largest dt found stable, and the smallest found unstable (with `--bisect`).
    pub measured_stable: Option<f64>,
    pub measured_unstable: Option<f64>,
    /// `measured_stable / estimate`.
    pub ratio: Option<f64>,
    /// Forward Euler: `measured_stable / horizon_estimate`.
    pub horizon_ratio: Option<f64>,
    pub bisection_runs: usize,
}

/// stability.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StabilityFile {
    pub drape_version: String,
    pub scene: String,
    pub scene_echo: String,
    pub parameters: Parameters,
    pub cells: Vec<Cell>,
    pub critical: Vec<Critical>,
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v:e}"))
}

/// stability.csv: one row per cell.
pub fn cells_csv(s: &StabilityFile) -> String {
    let mut out = String::from(
        "stiffness,dt,integrator,status,steps,energy_scale,energy_drift,max_step_gain,max_step_gain_rel,\
         max_strain,newton_mean,newton_max,nonconverged_steps,max_residual,wall_time,reason\n",
    );
    for c in &s.cells {
        let _ = writeln!(
            out,
            "{:e},{:e},{},{},{},{:e},{:e},{:e},{:e},{:e},{},{},{},{:e},{:e},\"{}\"",
            c.stiffness,
            c.dt,
            c.integrator.name(),
            c.status.name(),
            c.steps,
            c.energy_scale,
            c.energy_drift,
            c.max_step_gain,
            c.max_step_gain_rel,
            c.max_strain,
            c.newton_mean,
            c.newton_max,
            c.nonconverged_steps,
            c.max_residual,
            c.wall_time,
            c.reason.replace('"', "'")
        );
    }
    out
}

/// critical.csv: one row per explicit integrator and stiffness.
pub fn critical_csv(s: &StabilityFile) -> String {
    let mut out = String::from(
        "stiffness,integrator,omega_max,symplectic_estimate,estimate,drag_estimate,horizon_estimate,\
         baseline_bound,measured_stable,measured_unstable,ratio,horizon_ratio,bisection_runs\n",
    );
    for c in &s.critical {
        let _ = writeln!(
            out,
            "{:e},{},{:e},{:e},{},{},{},{},{},{},{},{},{}",
            c.stiffness,
            c.integrator.name(),
            c.omega_max,
            c.symplectic_estimate,
            opt(c.estimate),
            opt(c.drag_estimate),
            opt(c.horizon_estimate),
            opt(c.baseline_bound),
            opt(c.measured_stable),
            opt(c.measured_unstable),
            opt(c.ratio),
            opt(c.horizon_ratio),
            c.bisection_runs
        );
    }
    out
}

/// The terminal summary: status counts per integrator, then the critical time steps.
pub fn table(s: &StabilityFile) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>7} {:>9} {:>7}   worst cell",
        "integrator", "stable", "unstable", "failed"
    );
    for name in &s.parameters.integrators {
        let cells: Vec<&Cell> = s
            .cells
            .iter()
            .filter(|c| c.integrator.name() == name)
            .collect();
        let count = |st: Status| cells.iter().filter(|c| c.status == st).count();
        let worst = cells
            .iter()
            .find(|c| c.status == Status::Failed)
            .or_else(|| cells.iter().find(|c| c.status == Status::Unstable))
            .map(|c| {
                format!(
                    "{} at {} = {:.0e}, dt = {:.0e}",
                    c.status.name(),
                    s.parameters.axis,
                    c.stiffness,
                    c.dt
                )
            })
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{:<18} {:>7} {:>9} {:>7}   {worst}",
            name,
            count(Status::Stable),
            count(Status::Unstable),
            count(Status::Failed)
        );
    }
    if !s.critical.is_empty() {
        let _ = writeln!(
            out,
            "\n{:<18} {:>10} {:>12} {:>12} {:>12} {:>8} {:>12} {:>8}",
            "critical dt (s)",
            s.parameters.axis,
            "2/omega_max",
            "estimate",
            "measured",
            "ratio",
            "FE horizon",
            "ratio"
        );
        for c in &s.critical {
            let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4e}"));
            let _ = writeln!(
                out,
                "{:<18} {:>10.1e} {:>12.4e} {:>12} {:>12} {:>8} {:>12} {:>8}",
                c.integrator.name(),
                c.stiffness,
                c.symplectic_estimate,
                f(c.estimate),
                f(c.measured_stable),
                c.ratio.map_or("-".to_string(), |r| format!("{r:.4}")),
                f(c.horizon_estimate),
                c.horizon_ratio
                    .map_or("-".to_string(), |r| format!("{r:.4}"))
            );
        }
    }
    out
}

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

/// stability.svg: one panel per integrator, log dt against log stiffness, a coloured cell per status
/// (green stable, red unstable, orange failed); on the explicit panels the estimated critical dt
/// (`2 / omega_max`, dashed black) and, with `--bisect`, the measured one (blue dots).
pub fn svg(s: &StabilityFile) -> Result<String, CliError> {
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
    {
        let root = SVGBackend::with_string(&mut out, (420 * cols as u32, 380 * rows as u32 + 30))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let (title, body) = root.split_vertically(30);
        title
            .titled(
                "stability map: green stable, red unstable, orange failed; dashed 2/omega_max, dots measured",
                ("sans-serif", 16),
            )
            .map_err(|e| fail(e.to_string()))?;
        let areas = body.split_evenly((rows, cols));
        let (x0, x1) = (xe[0], xe[xe.len() - 1]);
        let (y0, y1) = (ye[0], ye[ye.len() - 1]);
        for (area, name) in areas.iter().zip(&p.integrators) {
            let mut chart = ChartBuilder::on(area)
                .caption(name, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(|e| fail(e.to_string()))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("dt (s)")
                .y_desc(y_name)
                .x_label_formatter(&|v| format!("{v:.0e}"))
                .y_label_formatter(&|v| format!("{v:.0e}"))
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
                        Status::Stable => RGBColor(90, 180, 90),
                        Status::Unstable => RGBColor(210, 60, 60),
                        Status::Failed => RGBColor(240, 160, 40),
                    };
                    Some(Rectangle::new(
                        [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                        color.filled(),
                    ))
                });
            chart.draw_series(rects).map_err(|e| fail(e.to_string()))?;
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
                        .map(|m| Circle::new((m, c.stiffness), 4, BLUE.filled()))
                });
                chart.draw_series(dots).map_err(|e| fail(e.to_string()))?;
            }
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(out)
}
