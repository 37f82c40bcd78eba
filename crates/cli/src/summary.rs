//! `summary.json`: what was run, how far it got, and how it went. The schema is documented field by
//! field in docs/cli.md; every key is always present (values that do not apply are `null`), so scripts can
//! index without checking.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use serde::{Deserialize, Serialize, Serializer};

use crate::contact::{ContactRecord, ContactTally};
use crate::error::CliError;

/// The whole file.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// drape's version, from Cargo.
    pub drape_version: &'static str,
    /// `"run"`.
    pub command: &'static str,
    /// The scene: its name, the file it came from (`null` for the embedded default) and its echo (the
    /// scene as drape understood it, every default filled in).
    pub scene: SceneRecord,
    /// `"energy"` (the energy pipeline, drape-integrate), `"baseline"` (drape-springs' mass-spring
    /// integrator) or `"static"` (a static equilibrium solve).
    pub pipeline: &'static str,
    /// The integrator's name (`null` for a static solve).
    pub integrator: Option<String>,
    /// `"completed"`, `"interrupted at step N"` or `"failed: <message>"`.
    pub status: String,
    /// Time step (s); `null` for a static solve.
    pub dt: Option<f64>,
    /// Steps the run was asked to take (after `--steps`).
    pub steps_planned: u64,
    /// Steps actually taken.
    pub steps_completed: u64,
    /// Simulated time reached (s).
    pub time: f64,
    /// Output steps: every `output_every` steps a frame and an energy record.
    pub output_every: Option<u64>,
    /// Frames written and listed in `run.pvd`, in order.
    pub frames: Vec<FrameRecord>,
    /// One record per frame: kinetic and each potential term's energy.
    pub energies: Vec<EnergyRecord>,
    /// Newton statistics over all steps (zeros for explicit integrators).
    pub newton: NewtonStats,
    /// Wall-clock time split (s).
    pub timing: Timing,
    /// The static solve's report (`null` for dynamic runs).
    pub static_report: Option<serde_json::Value>,
    /// The contact figures of the whole run (`null` for a scene without obstacles).
    pub contact: Option<ContactRecord>,
    /// The Cholesky factor of the Newton systems (`null` when nothing was factored: explicit
    /// integrators, the CG solver, the mass-spring baseline).
    pub linear_system: Option<LinearSystemRecord>,
    /// `final.vtu` relative to the output directory, `null` if it was not written (a failed run).
    pub final_state: Option<String>,
    /// The step of the checkpoint this run was resumed from (`drape run --resume`), `null` for a run
    /// started from the scene's initial state. Frames, energies, Newton statistics and timing cover the
    /// whole run, both parts.
    pub resumed_from_step: Option<u64>,
}

/// The scene that was run.
#[derive(Clone, Debug, Serialize)]
pub struct SceneRecord {
    pub name: String,
    pub file: Option<String>,
    pub echo: serde_json::Value,
}

/// A frame on disk.
#[derive(Clone, Debug, Serialize)]
pub struct FrameRecord {
    pub step: u64,
    pub time: f64,
    /// Relative to the output directory.
    pub file: String,
}

/// The energies (J) at an output step.
#[derive(Clone, Debug, Serialize)]
pub struct EnergyRecord {
    pub step: u64,
    pub time: f64,
    /// `1/2 sum m_i |v_i|^2`.
    pub kinetic: f64,
    /// Each potential term by name (a repeated name gets `#2`, `#3`, ...).
    pub potential: BTreeMap<String, f64>,
    /// Kinetic plus every potential term.
    pub total: f64,
    /// Contact over the steps since the previous record, written as [`ContactTally::frame_record`]:
    /// `null` for a scene without obstacles and at the initial frame.
    #[serde(serialize_with = "frame_contact")]
    pub contact: Option<ContactTally>,
}

fn frame_contact<S: Serializer>(c: &Option<ContactTally>, s: S) -> Result<S::Ok, S::Error> {
    c.and_then(|t| t.frame_record()).serialize(s)
}

impl EnergyRecord {
    /// A record from the kinetic energy and the terms in order.
    pub fn new(step: u64, time: f64, kinetic: f64, terms: &[(String, f64)]) -> EnergyRecord {
        let mut potential = BTreeMap::new();
        for (name, value) in terms {
            let mut key = name.clone();
            let mut k = 2;
            while potential.contains_key(&key) {
                key = format!("{name}#{k}");
                k += 1;
            }
            potential.insert(key, *value);
        }
        let total = kinetic + terms.iter().map(|(_, v)| v).sum::<f64>();
        EnergyRecord {
            step,
            time,
            kinetic,
            potential,
            total,
            contact: None,
        }
    }
}

/// The factored free-DOF system: its size, the ordering used and the factor's size.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinearSystemRecord {
    /// Free unknowns (vertex DOFs and director angles).
    pub unknowns: usize,
    /// `"metis"` or `"amd"` (`[solve] ordering = "auto"` resolved by size).
    pub ordering: &'static str,
    /// Stored entries of one triangle of the system matrix.
    pub matrix_entries: usize,
    /// Stored entries of the Cholesky factor.
    pub factor_entries: usize,
    /// The factor's values in MiB (8 bytes per entry).
    pub factor_mib: f64,
    /// The ordering and symbolic analysis (s, once per run).
    pub analysis_seconds: f64,
    /// `"cholesky"` (the factor above is the system's) or `"pcg"` (the system is solved by CG and
    /// the factor above is its preconditioner's, on one unknown per node: `unknowns` and
    /// `matrix_entries` are that matrix's; `"component-factor"` holds three such factors).
    pub solver: &'static str,
    /// The preconditioner under `"pcg"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preconditioner: Option<&'static str>,
    /// What `solver = "auto"` weighed and picked.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auto: Option<AutoRecord>,
}

/// `solver = "auto"`'s choice: Cholesky when its predicted factor takes at most half the budget.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AutoRecord {
    /// `"cholesky"` or `"pcg"`.
    pub picked: &'static str,
    /// The predicted Cholesky factor (MiB, 8 bytes an entry).
    pub predicted_factor_mib: f64,
    /// The memory budget (GB): `memory_budget`, else the memory available when it chose.
    pub budget_gb: f64,
    /// The pick was kept from the run this one resumes (its memory may have differed), not made
    /// from `budget_gb`.
    pub kept: bool,
}

impl LinearSystemRecord {
    /// The record of `info`.
    pub fn new(info: drape_integrate::FactorInfo) -> LinearSystemRecord {
        LinearSystemRecord {
            unknowns: info.dim,
            ordering: info.ordering.name(),
            matrix_entries: info.matrix_entries,
            factor_entries: info.factor_entries,
            factor_mib: info.factor_entries as f64 * 8.0 / (1024.0 * 1024.0),
            analysis_seconds: info.analysis_time.as_secs_f64(),
            solver: info.solver,
            preconditioner: info.preconditioner,
            auto: info.auto.map(|a| AutoRecord {
                picked: if a.picked_cholesky { "cholesky" } else { "pcg" },
                predicted_factor_mib: a.predicted_factor_entries * 8.0 / (1024.0 * 1024.0),
                budget_gb: a.budget_bytes / 1e9,
                kept: a.kept,
            }),
        }
    }
}

/// Newton iterations and line-search work, summed over steps.
#[derive(Clone, Debug, Default, Serialize)]
pub struct NewtonStats {
    pub iterations_total: u64,
    pub iterations_max: u64,
    /// Mean over the steps taken (0 when none).
    pub iterations_mean: f64,
    pub line_search_backtracks: u64,
    /// Steps whose Newton solve stopped at its iteration limit without meeting the tolerance.
    pub unconverged_steps: u64,
    /// Largest final residual over the steps (the integrator's own measure).
    pub residual_max: f64,
    /// Numeric Cholesky factorisations over the run (one per Newton iteration with `solver =
    /// "cholesky"`, fewer with `"reused-cholesky"`, 0 with `"cg"`; with `"pcg"` the preconditioner's
    /// builds that factor); their time is `timing.factorization`.
    pub factorizations: u64,
    /// Conjugate-gradient iterations over the run (`"cg"`, `"pcg"`, or on a reused factor); their time
    /// is `timing.solve`.
    pub cg_iterations: u64,
}

impl NewtonStats {
    /// Adds one step's figures.
    pub fn add(&mut self, iterations: u64, backtracks: u64, residual: f64, converged: bool) {
        self.iterations_total += iterations;
        self.iterations_max = self.iterations_max.max(iterations);
        self.line_search_backtracks += backtracks;
        if !converged {
            self.unconverged_steps += 1;
        }
        if residual.is_finite() {
            self.residual_max = self.residual_max.max(residual);
        }
    }

    /// Adds one step's linear-solver counts.
    pub fn add_linear(&mut self, factorizations: u64, cg_iterations: u64) {
        self.factorizations += factorizations;
        self.cg_iterations += cg_iterations;
    }

    /// Fills the mean once `steps` steps were taken.
    pub fn finish(&mut self, steps: u64) {
        self.iterations_mean = if steps > 0 {
            self.iterations_total as f64 / steps as f64
        } else {
            0.0
        };
    }
}

/// Wall-clock seconds.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timing {
    /// Energy, gradient and Hessian evaluation inside the steps.
    pub assembly: f64,
    /// Numeric factorisation of the Newton systems.
    pub factorization: f64,
    /// Triangular solves.
    pub solve: f64,
    /// Stepping time not in the three above (line search, explicit updates, bookkeeping).
    pub step_other: f64,
    /// Writing frames, the index and the final state; evaluating output fields and energies.
    pub output: f64,
    /// Everything, from scene load to the summary.
    pub total: f64,
}

impl Timing {
    /// Adds one step: its wall time and the integrator's split of it.
    pub fn add_step(
        &mut self,
        wall: Duration,
        assembly: Duration,
        factor: Duration,
        solve: Duration,
    ) {
        let (a, f, s) = (
            assembly.as_secs_f64(),
            factor.as_secs_f64(),
            solve.as_secs_f64(),
        );
        self.assembly += a;
        self.factorization += f;
        self.solve += s;
        self.step_other += (wall.as_secs_f64() - a - f - s).max(0.0);
    }
}

/// Writes `summary` to `path` atomically, pretty-printed.
///
/// # Errors
/// [`CliError::Failed`] naming the path.
pub fn write(path: &Path, summary: &Summary) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(summary)
        .map_err(|e| CliError::Failed(format!("cannot encode {}: {e}", path.display())))?;
    drape_mesh::io::atomic_write(path, |w| {
        w.write_all(text.as_bytes())?;
        w.write_all(b"\n")
    })
    .map_err(CliError::failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_term_names_are_kept_apart_and_summed() {
        let r = EnergyRecord::new(
            3,
            0.1,
            2.0,
            &[
                ("gravity".into(), -1.0),
                ("stvk".into(), 0.5),
                ("stvk".into(), 0.25),
            ],
        );
        assert_eq!(r.potential.len(), 3);
        assert_eq!(r.potential["stvk"], 0.5);
        assert_eq!(r.potential["stvk#2"], 0.25);
        assert!((r.total - 1.75).abs() <= 1e-15);
    }

    #[test]
    fn newton_statistics_accumulate() {
        let mut s = NewtonStats::default();
        s.add(3, 1, 1e-9, true);
        s.add(5, 0, 1e-7, false);
        s.finish(2);
        assert_eq!(
            (s.iterations_total, s.iterations_max, s.unconverged_steps),
            (8, 5, 1)
        );
        assert_eq!(s.iterations_mean, 4.0);
        assert_eq!(s.residual_max, 1e-7);
    }
}
