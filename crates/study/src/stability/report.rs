//! A stability study as data (stability.json's [`StabilityStudy`]) and the text renderings the `drape`
//! binary writes: stability.csv, critical.csv and the terminal table.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::cell::{Cell, Scheme, Status};

/// What was swept and how.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Critical {
    pub stiffness: f64,
    pub integrator: Scheme,
    /// `omega_max` (rad/s): `omega_max^2` the largest eigenvalue of `M^-1 K` at rest.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub omega_max: f64,
    /// `2 / omega_max` (s), drape-integrate's `critical_time_step`.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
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

/// A stability study: what stability.json holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StabilityStudy {
    pub drape_version: String,
    pub scene: String,
    pub scene_echo: String,
    pub parameters: Parameters,
    pub cells: Vec<Cell>,
    pub critical: Vec<Critical>,
}

impl StabilityStudy {
    /// stability.json's text (pretty-printed; finite floats round-trip exactly, [`crate::json`]).
    ///
    /// # Errors
    /// Only if serde_json fails, which plain data does not make it do.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        crate::json::to_string_pretty(self)
    }

    /// Reads stability.json's text (a `null` float, how NaN and infinities are written, reads as NaN).
    ///
    /// # Errors
    /// serde_json's, naming line and column, when the text is not a stability study.
    pub fn from_json(text: &str) -> Result<StabilityStudy, serde_json::Error> {
        crate::json::from_str(text)
    }

    /// stability.csv: one row per cell.
    pub fn cells_csv(&self) -> String {
        let mut out = String::from(
            "stiffness,dt,integrator,status,steps,energy_scale,energy_drift,max_step_gain,max_step_gain_rel,\
             max_strain,newton_mean,newton_max,nonconverged_steps,max_residual,wall_time,reason\n",
        );
        for c in &self.cells {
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
    pub fn critical_csv(&self) -> String {
        let mut out = String::from(
            "stiffness,integrator,omega_max,symplectic_estimate,estimate,drag_estimate,horizon_estimate,\
             baseline_bound,measured_stable,measured_unstable,ratio,horizon_ratio,bisection_runs\n",
        );
        for c in &self.critical {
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
    pub fn table(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:<18} {:>7} {:>9} {:>7}   worst cell",
            "integrator", "stable", "unstable", "failed"
        );
        for name in &self.parameters.integrators {
            let cells: Vec<&Cell> = self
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
                        self.parameters.axis,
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
        if !self.critical.is_empty() {
            let _ = writeln!(
                out,
                "\n{:<18} {:>10} {:>12} {:>12} {:>12} {:>8} {:>12} {:>8}",
                "critical dt (s)",
                self.parameters.axis,
                "2/omega_max",
                "estimate",
                "measured",
                "ratio",
                "FE horizon",
                "ratio"
            );
            for c in &self.critical {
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
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{v:e}"))
}
