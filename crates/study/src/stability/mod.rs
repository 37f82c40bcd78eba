//! The stiffness x time-step stability study (docs/stability.md).
//!
//! **What a cell is.** For each stiffness (Young's modulus on every `[[energy]]` entry that has `young`,
//! or the `springs` entry's structural stiffness with shear and bend scaled alike; the density never
//! changes), each time step and each integrator, the scene is run for [`StabilitySpec::steps`] steps
//! from its initial state plus a small seeded perturbation of the free vertices ([`SEED`]; amplitude
//! [`StabilitySpec::perturbation`] times the mean rest edge length), so that every mode, the fastest
//! included, starts with some energy. The scene's own integrator, time step and duration are ignored;
//! its Newton options are used. A cell is `unstable` when the step fails with
//! `IntegrateError::Unstable` or a non-finite value, or when the total energy
//! `H = kinetic + elastic + gravity potential` grows above its initial value by more than
//! [`GROWTH_LIMIT`] (1e3) times the energy scale `max(K_0 + E_0, sum m |g| L)`: the same bound as
//! drape-integrate's explicit detector, applied to every integrator and the baseline. A cell with any
//! Newton step that did not converge is `failed` (with the count and the max residual), and so is one
//! whose solver returned an error (with its message): failures are never folded into `stable`.
//!
//! **Critical time steps.** For every stiffness the estimate `2 / omega_max` ([`critical_time_step`] at
//! the unperturbed initial positions) is recorded; with [`StabilitySpec::bisect`] the largest stable dt
//! of each explicit integrator is found by bisection on `log(dt)` to 0.5% ([`bisect`]). Symplectic
//! Euler (drape's and the baseline's) should agree with `2 / omega_max`. Forward Euler has no such
//! limit: undamped it grows by `1 + h^2 omega^2` per step at every dt, so what bisection finds is the dt
//! at which that growth reaches the bound within the horizon, `h_N` with
//! `(1 - h gamma + h^2 omega^2)^N = GROWTH_LIMIT` ([`Critical::horizon_estimate`]); with drag `a`
//! (`gamma = a / m`) it is stable below `gamma / omega^2` ([`Critical::drag_estimate`]), from the
//! determinant of its one-step matrix `[[1, h], [-h omega^2, 1 - h gamma]]`.
//!
//! ```no_run
//! # mod drape { pub use drape_study as study; }
//! use drape::study::{SceneSource, stability::{self, Scheme, StabilitySpec, Sweep}};
//!
//! let scene = SceneSource::from_file("docs/scenes/default.toml")?;
//! let spec = StabilitySpec {
//!     sweep: Some(Sweep::Young(vec![1e4, 1e6])),
//!     dt: Some(vec![1e-4, 1e-3, 1e-2]),
//!     integrators: Some(vec![Scheme::SymplecticEuler, Scheme::BackwardEuler]),
//!     bisect: true,
//!     ..StabilitySpec::default()
//! };
//! let study = stability::run(&spec, &scene, &())?;
//! for c in &study.critical {
//!     println!("{} at {:e}: measured {:?}, 2/omega_max {:e}", c.integrator.name(), c.stiffness,
//!         c.measured_stable, c.symplectic_estimate);
//! }
//! # Ok::<(), drape::study::StudyError>(())
//! ```

mod cell;
mod report;

pub use drape_integrate::GROWTH_LIMIT;
use drape_integrate::critical_time_step;
use toml::{Table, Value};

use crate::{Progress, SceneSource, StudyError};
pub use cell::{
    BISECT_TOLERANCE, BRACKET_START, Bracket, Cell, SEED, Scheme, Setup, Status, bisect,
};
pub use report::{Critical, Parameters, StabilityStudy};

/// Which stiffness the study sweeps, and its values.
#[derive(Clone, Debug, PartialEq)]
pub enum Sweep {
    /// `young` (Pa) on every `[[energy]]` entry that has it.
    Young(Vec<f64>),
    /// The `springs` entry's structural stiffness (N/m), shear and bend scaled by the same factor.
    SpringK(Vec<f64>),
}

/// The stiffness axis of a study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// `young` (Pa).
    Young,
    /// The structural spring stiffness (N/m).
    SpringK,
}

impl Axis {
    /// `young` or `spring-k`, as the outputs name it.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Young => "young",
            Axis::SpringK => "spring-k",
        }
    }
}

/// A stability study, as asked for. `Default` is the study `drape stability SCENE` runs.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilitySpec {
    /// The stiffnesses; `None`: 1e2, 1e3, ..., 1e8 of `young` if an entry has it, else of the springs'
    /// structural stiffness. Sorted ascending, duplicates dropped; each finite and > 0.
    pub sweep: Option<Sweep>,
    /// Time steps (s); `None`: 1e-5, 1e-4, ..., 1e-1. Sorted ascending; each finite and > 0.
    pub dt: Option<Vec<f64>>,
    /// Integrators; `None`: the five energy integrators (the implicit ones only for a midedge shell,
    /// whose directors carry no mass), plus the baseline for a springs-only scene.
    pub integrators: Option<Vec<Scheme>>,
    /// Steps per cell (default 200).
    pub steps: usize,
    /// Initial perturbation amplitude, a fraction of the mean rest edge length, in (0, 0.5) (default
    /// 1e-3).
    pub perturbation: f64,
    /// Bisect each explicit integrator's critical time step at every stiffness (default false).
    pub bisect: bool,
}

impl Default for StabilitySpec {
    fn default() -> StabilitySpec {
        StabilitySpec {
            sweep: None,
            dt: None,
            integrators: None,
            steps: 200,
            perturbation: 1e-3,
            bisect: false,
        }
    }
}

/// One value per decade from `10^lo` to `10^hi`.
fn decades(lo: i32, hi: i32) -> Vec<f64> {
    (lo..=hi).map(|e| 10f64.powi(e)).collect()
}

/// Runs a stability study: every cell, then (per stiffness) the critical time steps.
///
/// # Errors
/// [`StudyError::Input`] for a bad spec or scene, before anything is run; [`StudyError::Failed`] if the
/// critical time step cannot be computed. A cell that blows up or fails is a result, not an error.
pub fn run(
    spec: &StabilitySpec,
    scene: &SceneSource,
    progress: &dyn Progress,
) -> Result<StabilityStudy, StudyError> {
    let name = scene.name.as_str();
    let base_scene = scene.build()?;
    let table: Table = scene
        .text
        .parse()
        .map_err(|e| StudyError::Input(format!("{name}: {e}")))?;
    let base_dir = &scene.base_dir;
    let springs_only = base_scene.baseline().is_some();

    // The stiffness axis.
    let has_young = energy_tables(&table).any(|t| t.contains_key("young"));
    let has_springs = energy_tables(&table).any(is_springs);
    let (axis, stiffness) = match &spec.sweep {
        Some(Sweep::Young(v)) => (Axis::Young, v.clone()),
        Some(Sweep::SpringK(v)) => (Axis::SpringK, v.clone()),
        None if has_young => (Axis::Young, decades(2, 8)),
        None if has_springs => (Axis::SpringK, decades(2, 8)),
        None => {
            return Err(StudyError::Input(format!(
                "{name}: no `[[energy]]` entry has `young` and none is `springs`, so there is no stiffness \
                 to sweep: give the entries young/poisson/thickness, or use a springs scene with --spring-k"
            )));
        }
    };
    let option = match axis {
        Axis::Young => "--young",
        Axis::SpringK => "--spring-k",
    };
    let stiffness = positive_list(option, stiffness, "Pa or N/m")?;
    match axis {
        Axis::Young if !has_young => {
            return Err(StudyError::Input(format!(
                "--young: no `[[energy]]` entry of {name} has `young`: give the entries to sweep \
                 young/poisson/thickness (not explicit constants), or sweep a springs scene with --spring-k"
            )));
        }
        Axis::SpringK => structural_stiffness(&table).ok_or_else(|| {
            StudyError::Input(format!(
                "--spring-k: {name} has no `springs` entry with `structural = {{ stiffness = K }}`, K > 0: \
                 add one, or sweep --young on a membrane scene"
            ))
        }).map(|_| ())?,
        Axis::Young => {}
    }

    let dts = positive_list(
        "--dt",
        spec.dt.clone().unwrap_or_else(|| decades(-5, -1)),
        "s",
    )?;

    // A midedge shell's directors carry no mass: no explicit step, no explicit critical time step.
    let directors = base_scene.model().has_directors();
    let integrators = match &spec.integrators {
        None => {
            let mut v = Scheme::ENERGY.to_vec();
            if directors {
                v.retain(|s| !s.is_explicit());
            }
            if springs_only {
                v.push(Scheme::Baseline);
            }
            v
        }
        Some(schemes) => {
            if schemes.is_empty() {
                return Err(StudyError::Input(
                    "--integrators is empty: give one or more of forward-euler, symplectic-euler, \
                     backward-euler, baraff-witkin, bdf2, baseline"
                        .into(),
                ));
            }
            let mut v = Vec::new();
            for &s in schemes {
                if !v.contains(&s) {
                    v.push(s);
                }
            }
            v
        }
    };
    if directors && let Some(s) = integrators.iter().find(|s| s.is_explicit()) {
        return Err(StudyError::Input(format!(
            "--integrators {}: {name} has midedge-bending, whose directors carry no mass, so an explicit \
             step is not defined; drop the explicit integrators (the default study does) or use hinge \
             bending",
            s.name(),
        )));
    }
    if integrators.contains(&Scheme::Baseline) && !springs_only {
        return Err(StudyError::Input(format!(
            "--integrators baseline: {name} is not springs-only, so it has no mass-spring baseline; drop \
             `baseline` or use a scene whose only energy is `springs`"
        )));
    }
    if spec.steps == 0 {
        return Err(StudyError::Input(
            "--steps 0 runs nothing: give --steps 1 or more".into(),
        ));
    }
    if !(spec.perturbation.is_finite() && spec.perturbation > 0.0 && spec.perturbation < 0.5) {
        return Err(StudyError::Input(format!(
            "--perturbation {}: give a finite amplitude in (0, 0.5) (a fraction of the mean edge length)",
            spec.perturbation
        )));
    }

    // One scene per stiffness, all built before anything runs.
    let mut setups = Vec::with_capacity(stiffness.len());
    for &k in &stiffness {
        let mut t = table.clone();
        set_stiffness(&mut t, axis, k);
        let text = toml::to_string(&t).map_err(|e| StudyError::Input(format!("{name}: {e}")))?;
        let label = format!("{name} ({} = {k:e})", axis.name());
        let scene =
            drape_scene::Scene::from_str(&text, &label, base_dir).map_err(StudyError::input)?;
        let baseline = if integrators.contains(&Scheme::Baseline) {
            match scene.baseline() {
                Some(Ok(b)) => Some(b),
                Some(Err(e)) => return Err(StudyError::input(e)),
                None => None,
            }
        } else {
            None
        };
        setups.push(Setup::new(scene, baseline, spec.perturbation));
    }

    // Run.
    let total = (stiffness.len() * dts.len() * integrators.len()) as u64;
    progress.start(total);
    let result = run_cells(
        spec,
        axis,
        &stiffness,
        &dts,
        &integrators,
        directors,
        &mut setups,
        progress,
    );
    progress.finish();
    let (cells, critical) = result?;
    Ok(StabilityStudy {
        drape_version: env!("CARGO_PKG_VERSION").to_string(),
        scene: name.to_string(),
        scene_echo: scene.text.clone(),
        parameters: Parameters {
            axis: axis.name().to_string(),
            stiffness,
            dt: dts,
            integrators: integrators.iter().map(|s| s.name().to_string()).collect(),
            steps: spec.steps,
            perturbation: spec.perturbation,
            seed: SEED,
            growth_limit: GROWTH_LIMIT,
            bisect: spec.bisect,
            bisect_tolerance: BISECT_TOLERANCE,
        },
        cells,
        critical,
    })
}

/// The error of a study stopped by [`Progress::cancelled`] before the cell `(k, scheme)`.
fn cancelled(axis: Axis, k: f64, scheme: Scheme) -> StudyError {
    StudyError::Failed(format!(
        "the study was cancelled before {} = {k:e}, {}",
        axis.name(),
        scheme.name()
    ))
}

/// Every cell, and the critical rows of every stiffness.
#[allow(clippy::too_many_arguments)]
fn run_cells(
    spec: &StabilitySpec,
    axis: Axis,
    stiffness: &[f64],
    dts: &[f64],
    integrators: &[Scheme],
    directors: bool,
    setups: &mut [Setup],
    progress: &dyn Progress,
) -> Result<(Vec<Cell>, Vec<Critical>), StudyError> {
    let mut cells: Vec<Cell> = Vec::with_capacity(stiffness.len() * dts.len() * integrators.len());
    let mut critical: Vec<Critical> = Vec::new();
    for (setup, &k) in setups.iter_mut().zip(stiffness) {
        for &scheme in integrators {
            for &dt in dts {
                if progress.cancelled() {
                    return Err(cancelled(axis, k, scheme));
                }
                progress.message(&format!(
                    "{} = {k:.0e}, {}, dt = {dt:.0e}",
                    axis.name(),
                    scheme.name()
                ));
                cells.push(setup.run(k, dt, scheme, spec.steps));
                progress.advance();
            }
        }
        if directors {
            continue; // no explicit integrator ran: nothing to compare with an explicit limit
        }
        let x0 = setup.scene.initial_state().x;
        let estimate = critical_time_step(setup.scene.model_mut(), &x0).map_err(|e| {
            StudyError::Failed(format!(
                "critical time step at {} = {k:e}: {e}",
                axis.name()
            ))
        })?;
        let omega = 2.0 / estimate;
        let model = setup.scene.model();
        let mut masses: Vec<f64> = (0..model.num_vertices())
            .filter(|&v| !model.pins().is_pinned(v))
            .map(|v| model.masses()[v])
            .collect();
        masses.sort_by(f64::total_cmp);
        let m = masses.get(masses.len() / 2).copied().unwrap_or(f64::NAN);
        let drag = model.drag();
        let gamma = drag / m;
        let baseline_bound = setup
            .baseline
            .as_ref()
            .and_then(|b| b.stable_step(&x0).ok());
        for &scheme in integrators.iter().filter(|s| s.is_explicit()) {
            let growth = GROWTH_LIMIT.powf(1.0 / spec.steps as f64) - 1.0;
            let horizon = (gamma + (gamma * gamma + 4.0 * omega * omega * growth).sqrt())
                / (2.0 * omega * omega);
            let drag_estimate = (drag > 0.0).then(|| (gamma / (omega * omega)).min(2.0 / gamma));
            let (estimate_kind, reference) = match scheme {
                Scheme::ForwardEuler => match drag_estimate {
                    Some(d) => ("gamma / omega_max^2 (drag)", Some(d)),
                    None => ("none: undamped forward Euler is unstable at every dt", None),
                },
                _ => ("2 / omega_max", Some(estimate)),
            };
            let bracket = if spec.bisect && estimate.is_finite() {
                if progress.cancelled() {
                    return Err(cancelled(axis, k, scheme));
                }
                progress.message(&format!(
                    "{} = {k:.0e}, {}: bisecting",
                    axis.name(),
                    scheme.name()
                ));
                let start = BRACKET_START
                    * match scheme {
                        Scheme::ForwardEuler => drag_estimate.unwrap_or(horizon).max(horizon),
                        _ => estimate,
                    };
                Some(bisect(setup, k, scheme, spec.steps, start))
            } else {
                None
            };
            let measured = bracket.and_then(|b| b.stable);
            critical.push(Critical {
                stiffness: k,
                integrator: scheme,
                omega_max: omega,
                symplectic_estimate: estimate,
                estimate: reference,
                estimate_kind: estimate_kind.to_string(),
                drag_estimate,
                horizon_estimate: (scheme == Scheme::ForwardEuler).then_some(horizon),
                baseline_bound: if scheme == Scheme::Baseline {
                    baseline_bound
                } else {
                    None
                },
                measured_stable: measured,
                measured_unstable: bracket.and_then(|b| b.unstable),
                ratio: match (measured, reference) {
                    (Some(m), Some(r)) => Some(m / r),
                    _ => None,
                },
                horizon_ratio: match (measured, scheme) {
                    (Some(m), Scheme::ForwardEuler) => Some(m / horizon),
                    _ => None,
                },
                bisection_runs: bracket.map_or(0, |b| b.runs),
            });
        }
    }
    Ok((cells, critical))
}

/// The `[[energy]]` tables of a scene.
fn energy_tables(t: &Table) -> impl Iterator<Item = &Table> {
    t.get("energy")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(Value::as_table)
}

fn is_springs(t: &Table) -> bool {
    t.get("kind").and_then(Value::as_str) == Some("springs")
}

fn number(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// The structural stiffness of the first `springs` entry, if it is given and `> 0`.
fn structural_stiffness(t: &Table) -> Option<f64> {
    energy_tables(t)
        .find(|t| is_springs(t))
        .and_then(|s| s.get("structural"))
        .and_then(Value::as_table)
        .and_then(|f| f.get("stiffness"))
        .and_then(number)
        .filter(|k| *k > 0.0 && k.is_finite())
}

/// Sets the swept stiffness in a scene table.
fn set_stiffness(t: &mut Table, axis: Axis, k: f64) {
    let factor = structural_stiffness(t).map(|k0| k / k0);
    let Some(Value::Array(entries)) = t.get_mut("energy") else {
        return;
    };
    for e in entries.iter_mut().filter_map(Value::as_table_mut) {
        match axis {
            Axis::Young => {
                if e.contains_key("young") {
                    e.insert("young".into(), Value::Float(k));
                }
            }
            Axis::SpringK => {
                if !is_springs(e) {
                    continue;
                }
                let Some(factor) = factor else { continue };
                for family in ["structural", "shear", "bend"] {
                    if let Some(f) = e.get_mut(family).and_then(Value::as_table_mut)
                        && let Some(s) = f.get("stiffness").and_then(number)
                    {
                        let value = if family == "structural" {
                            k
                        } else {
                            s * factor
                        };
                        f.insert("stiffness".into(), Value::Float(value));
                    }
                }
                break;
            }
        }
    }
}

/// Checks a list of values: non-empty, every value finite and `> 0`; sorted ascending, duplicates removed.
fn positive_list(option: &str, mut v: Vec<f64>, unit: &str) -> Result<Vec<f64>, StudyError> {
    if v.is_empty() {
        return Err(StudyError::Input(format!(
            "{option} is empty: give one or more values, comma-separated ({unit})"
        )));
    }
    if let Some(bad) = v.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(StudyError::Input(format!(
            "{option} {bad}: every value must be a finite number > 0 ({unit})"
        )));
    }
    v.sort_by(f64::total_cmp);
    v.dedup();
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        text.parse().unwrap()
    }

    #[test]
    fn spring_k_sets_structural_and_keeps_the_ratios() {
        let mut t = table(
            "[[energy]]\nkind = \"springs\"\nstructural = { stiffness = 200.0 }\nshear = { stiffness = 50 }\n\
             bend = { stiffness = 5.0 }\n",
        );
        set_stiffness(&mut t, Axis::SpringK, 2.0e4);
        let e = energy_tables(&t).next().unwrap();
        let k = |f: &str| number(&e[f].as_table().unwrap()["stiffness"]).unwrap();
        assert_eq!(k("structural"), 2.0e4);
        assert!((k("shear") - 5.0e3).abs() <= 1e-9 * 5.0e3);
        assert!((k("bend") - 5.0e2).abs() <= 1e-9 * 5.0e2);
    }

    #[test]
    fn young_is_set_only_where_it_is_given() {
        let mut t = table(
            "[[energy]]\nkind = \"stvk\"\nyoung = 1.0\npoisson = 0.3\nthickness = 0.001\n\
             [[energy]]\nkind = \"hinge\"\nstiffness = 0.5\n",
        );
        set_stiffness(&mut t, Axis::Young, 3.0e6);
        let e: Vec<&Table> = energy_tables(&t).collect();
        assert_eq!(number(&e[0]["young"]), Some(3.0e6));
        assert!(!e[1].contains_key("young"));
        assert_eq!(number(&e[1]["stiffness"]), Some(0.5));
    }

    #[test]
    fn lists_reject_nan_zero_and_empty() {
        assert!(positive_list("--dt", vec![], "s").is_err());
        assert!(positive_list("--dt", vec![1e-3, f64::NAN], "s").is_err());
        assert!(positive_list("--dt", vec![0.0], "s").is_err());
        assert_eq!(
            positive_list("--dt", vec![1e-2, 1e-3, 1e-2], "s").unwrap(),
            vec![1e-3, 1e-2]
        );
    }
}
