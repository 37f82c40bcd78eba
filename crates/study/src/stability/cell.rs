//! One cell of the study (a stiffness, a time step, an integrator) and the bisection of an explicit
//! integrator's critical time step.

use std::time::Instant;

use drape_integrate::{
    BackwardEuler, BaraffWitkin, Bdf2, ForwardEuler, GROWTH_LIMIT, IntegrateError, Integrator,
    NewtonParams, State, SymplecticEuler, bounding_diagonal,
};
use drape_scene::Scene;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The seed of the initial perturbation (splitmix64), the same for every cell.
pub const SEED: u64 = 0x5EED_0005_57AB_1E00;

/// Bisection stops when the bracket `[stable, unstable]` is narrower than this ratio minus one (0.5%).
pub const BISECT_TOLERANCE: f64 = 5e-3;

/// The integrators of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    ForwardEuler,
    SymplecticEuler,
    BackwardEuler,
    BaraffWitkin,
    Bdf2,
    /// drape-springs' own symplectic Euler on the scene's `MassSpring` (springs-only scenes).
    Baseline,
}

impl Scheme {
    /// The five energy-pipeline integrators, in the order of the study.
    pub const ENERGY: [Scheme; 5] = [
        Scheme::ForwardEuler,
        Scheme::SymplecticEuler,
        Scheme::BackwardEuler,
        Scheme::BaraffWitkin,
        Scheme::Bdf2,
    ];

    /// The name on the command line and in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::ForwardEuler => "forward-euler",
            Scheme::SymplecticEuler => "symplectic-euler",
            Scheme::BackwardEuler => "backward-euler",
            Scheme::BaraffWitkin => "baraff-witkin",
            Scheme::Bdf2 => "bdf2",
            Scheme::Baseline => "baseline",
        }
    }

    /// The scheme named `s`, if any.
    pub fn parse(s: &str) -> Option<Scheme> {
        Scheme::ENERGY
            .into_iter()
            .chain([Scheme::Baseline])
            .find(|k| k.name() == s)
    }

    /// Explicit schemes: a critical time step exists and is bisected.
    pub fn is_explicit(self) -> bool {
        matches!(
            self,
            Scheme::ForwardEuler | Scheme::SymplecticEuler | Scheme::Baseline
        )
    }
}

impl std::str::FromStr for Scheme {
    type Err = crate::StudyError;

    /// The scheme named `s` (`forward-euler`, ..., `baseline`), or an error listing the names.
    fn from_str(s: &str) -> Result<Scheme, crate::StudyError> {
        Scheme::parse(s).ok_or_else(|| {
            crate::StudyError::Input(format!(
                "unknown integrator `{s}`; allowed: forward-euler, symplectic-euler, backward-euler, \
                 baraff-witkin, bdf2, baseline"
            ))
        })
    }
}

/// How a cell ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every step finished, every Newton iteration converged, the energy stayed below the bound.
    Stable,
    /// `IntegrateError::Unstable`, a non-finite state, or the total energy grew by more than
    /// `GROWTH_LIMIT` times the energy scale.
    Unstable,
    /// A Newton step that did not converge (the cell's max residual and count), or a solver error.
    Failed,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Stable => "stable",
            Status::Unstable => "unstable",
            Status::Failed => "failed",
        }
    }
}

/// What one cell measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub stiffness: f64,
    pub dt: f64,
    pub integrator: Scheme,
    pub status: Status,
    /// Why the cell is not `stable` (the error message, or the energy bound crossed); empty if stable.
    pub reason: String,
    /// Steps completed.
    pub steps: usize,
    /// The energy scale `max(K_0 + E_0, sum m |g| L)` (J) the drift and the bound are relative to.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub energy_scale: f64,
    /// `(H_last - H_0) / scale`, `H = kinetic + elastic + gravity potential` at the last completed step.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub energy_drift: f64,
    /// The largest per-step energy change `max_n (H_{n+1} - H_n)` (J); negative if the energy fell at every
    /// step.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub max_step_gain: f64,
    /// `max_step_gain / scale`.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub max_step_gain_rel: f64,
    /// `max |l / L - 1|` over edges and steps (sampled every step, initial state included).
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub max_strain: f64,
    /// Newton iterations per step: mean and max (1 for Baraff-Witkin, 0 for explicit schemes).
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub newton_mean: f64,
    pub newton_max: usize,
    /// Steps whose Newton iteration stopped without meeting its criterion.
    pub nonconverged_steps: usize,
    /// The largest final relative residual `|grad Phi| / F` of any step (0 for explicit schemes and
    /// Baraff-Witkin), or of the non-converged steps when there are any.
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub max_residual: f64,
    /// Wall time of the cell (s).
    #[serde(deserialize_with = "crate::json::nan_if_null")]
    pub wall_time: f64,
}

/// A scene built at one stiffness, with what every cell at that stiffness shares.
pub struct Setup {
    pub scene: Scene,
    /// The baseline model, for springs-only scenes.
    pub baseline: Option<drape_springs::MassSpring>,
    /// The perturbed initial state.
    pub initial: State,
    /// Rest lengths of the mesh edges, and their vertices.
    edges: Vec<[usize; 2]>,
    rest_lengths: Vec<f64>,
    pub newton: NewtonParams,
}

impl Setup {
    /// `scene` with its initial state perturbed: every free vertex moved by
    /// `amplitude * mean_edge * u`, `u` uniform in `[-1, 1]^3` from the fixed seed [`SEED`].
    pub fn new(scene: Scene, baseline: Option<drape_springs::MassSpring>, amplitude: f64) -> Setup {
        let mesh = scene.mesh();
        let x = mesh.positions();
        let edges: Vec<[usize; 2]> = mesh
            .edges()
            .vertices()
            .iter()
            .map(|e| [e[0] as usize, e[1] as usize])
            .collect();
        let rest_lengths: Vec<f64> = edges.iter().map(|[a, b]| (x[*a] - x[*b]).norm()).collect();
        let mean_edge = rest_lengths.iter().sum::<f64>() / rest_lengths.len().max(1) as f64;
        let mut initial = scene.initial_state();
        let mut rng = drape_forces::SplitMix64::new(SEED);
        for (i, xi) in initial.x.iter_mut().enumerate() {
            let u = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric());
            if !scene.model().pins().is_pinned(i) {
                *xi += u * (amplitude * mean_edge);
            }
        }
        let newton =
            drape_scene::newton_params(&scene.spec().solve.newton, NewtonParams::default());
        Setup {
            scene,
            baseline,
            initial,
            edges,
            rest_lengths,
            newton,
        }
    }

    fn max_strain(&self, x: &[Vector3<f64>]) -> f64 {
        max_strain(&self.edges, &self.rest_lengths, x)
    }

    /// Runs one cell.
    pub fn run(&mut self, stiffness: f64, dt: f64, scheme: Scheme, steps: usize) -> Cell {
        let t0 = Instant::now();
        let mut cell = Cell {
            stiffness,
            dt,
            integrator: scheme,
            status: Status::Stable,
            reason: String::new(),
            steps: 0,
            energy_scale: 0.0,
            energy_drift: 0.0,
            max_step_gain: f64::NEG_INFINITY,
            max_step_gain_rel: f64::NEG_INFINITY,
            max_strain: self.max_strain(&self.initial.x),
            newton_mean: 0.0,
            newton_max: 0,
            nonconverged_steps: 0,
            max_residual: 0.0,
            wall_time: 0.0,
        };
        match scheme {
            Scheme::Baseline => self.run_baseline(&mut cell, steps),
            _ => self.run_energy(&mut cell, steps),
        }
        if cell.steps == 0 {
            cell.max_step_gain = 0.0;
            cell.max_step_gain_rel = 0.0;
        }
        cell.wall_time = t0.elapsed().as_secs_f64();
        cell
    }

    fn run_energy(&mut self, cell: &mut Cell, steps: usize) {
        let newton = self.newton;
        let mut integrator: Box<dyn Integrator> = match cell.integrator {
            Scheme::ForwardEuler => Box::new(ForwardEuler),
            Scheme::SymplecticEuler => Box::new(SymplecticEuler),
            Scheme::BackwardEuler => Box::new(BackwardEuler::new(newton)),
            Scheme::BaraffWitkin => Box::new(BaraffWitkin::new(drape_scene::baraff_witkin_params(
                &self.scene.spec().solve.newton,
            ))),
            Scheme::Bdf2 => Box::new(Bdf2::new(newton)),
            Scheme::Baseline => unreachable!("run_baseline"),
        };
        let mut state = self.initial.clone();
        let (edges, rest_lengths) = (&self.edges, &self.rest_lengths);
        let model = self.scene.model_mut();
        model.reset_run();
        let energy0 = match model.energies(&state) {
            Ok(e) => e,
            Err(e) => {
                cell.status = Status::Failed;
                cell.reason = format!("the initial state cannot be evaluated: {e}");
                return;
            }
        };
        let fall = model.masses().iter().sum::<f64>()
            * model.gravity().norm()
            * bounding_diagonal(&state.x);
        let scale = (energy0.kinetic + energy0.elastic)
            .abs()
            .max(fall)
            .max(1e-300);
        cell.energy_scale = scale;
        let (mut previous, h0) = (energy0.total, energy0.total);
        let mut newton_total = 0usize;
        let mut converged_residual = 0.0f64;
        for k in 0..steps {
            match integrator.step(model, &mut state, cell.dt) {
                Ok(r) => {
                    cell.steps += 1;
                    newton_total += r.newton_iterations;
                    cell.newton_max = cell.newton_max.max(r.newton_iterations);
                    if r.converged {
                        converged_residual = converged_residual.max(r.residual);
                    } else {
                        cell.nonconverged_steps += 1;
                        cell.max_residual = cell.max_residual.max(r.residual);
                    }
                }
                Err(e) => {
                    let unstable = matches!(
                        e,
                        IntegrateError::Unstable { .. } | IntegrateError::NonFinite { .. }
                    );
                    cell.status = if unstable {
                        Status::Unstable
                    } else {
                        Status::Failed
                    };
                    cell.reason = e.to_string();
                    break;
                }
            }
            cell.max_strain = cell
                .max_strain
                .max(max_strain(edges, rest_lengths, &state.x));
            let total = match model.energies(&state) {
                Ok(e) => e.total,
                Err(e) => {
                    cell.status = Status::Unstable;
                    cell.reason = format!("the energy cannot be evaluated after step {k}: {e}");
                    break;
                }
            };
            cell.max_step_gain = cell.max_step_gain.max(total - previous);
            cell.energy_drift = (total - h0) / scale;
            previous = total;
            if !total.is_finite() || total - h0 > GROWTH_LIMIT * scale {
                cell.status = Status::Unstable;
                cell.reason = format!(
                    "the total energy grew from {h0:e} J to {total:e} J by step {k}, more than {GROWTH_LIMIT:e} \
                     times the energy scale {scale:e} J"
                );
                break;
            }
        }
        cell.max_step_gain_rel = cell.max_step_gain / scale;
        cell.newton_mean = newton_total as f64 / cell.steps.max(1) as f64;
        if cell.nonconverged_steps > 0 {
            let note = format!(
                "{} of {} steps did not converge (max relative residual {:e})",
                cell.nonconverged_steps, cell.steps, cell.max_residual
            );
            cell.reason = if cell.reason.is_empty() {
                note
            } else {
                format!("{note}; then: {}", cell.reason)
            };
            cell.status = Status::Failed;
        } else {
            cell.max_residual = converged_residual;
        }
    }

    fn run_baseline(&mut self, cell: &mut Cell, steps: usize) {
        let Some(system) = self.baseline.as_ref() else {
            cell.status = Status::Failed;
            cell.reason = "the scene has no mass-spring baseline (it is not springs-only)".into();
            return;
        };
        let mut euler =
            match drape_springs::SymplecticEuler::new(drape_springs::SymplecticEulerParams {
                h: cell.dt,
            }) {
                Ok(e) => e,
                Err(e) => {
                    cell.status = Status::Failed;
                    cell.reason = e.to_string();
                    return;
                }
            };
        let mut state = drape_springs::State {
            x: self.initial.x.clone(),
            v: self.initial.v.clone(),
            t: 0.0,
        };
        let energy0 = match system.energies(&state) {
            Ok(e) => e,
            Err(e) => {
                cell.status = Status::Failed;
                cell.reason = e.to_string();
                return;
            }
        };
        let fall = system.masses().total() * system.gravity().norm() * bounding_diagonal(&state.x);
        let scale = (energy0.kinetic + energy0.spring)
            .abs()
            .max(fall)
            .max(1e-300);
        cell.energy_scale = scale;
        let (mut previous, h0) = (energy0.total(), energy0.total());
        for k in 0..steps {
            if let Err(e) = euler.step(system, &mut state) {
                cell.status = Status::Unstable;
                cell.reason = e.to_string();
                break;
            }
            cell.steps += 1;
            cell.max_strain = cell.max_strain.max(self.max_strain(&state.x));
            let total = match system.energies(&state) {
                Ok(e) => e.total(),
                Err(e) => {
                    cell.status = Status::Failed;
                    cell.reason = e.to_string();
                    break;
                }
            };
            cell.max_step_gain = cell.max_step_gain.max(total - previous);
            cell.energy_drift = (total - h0) / scale;
            previous = total;
            if !total.is_finite() || total - h0 > GROWTH_LIMIT * scale {
                cell.status = Status::Unstable;
                cell.reason = format!(
                    "the total energy grew from {h0:e} J to {total:e} J by step {k}, more than {GROWTH_LIMIT:e} \
                     times the energy scale {scale:e} J"
                );
                break;
            }
        }
        cell.max_step_gain_rel = cell.max_step_gain / scale;
    }
}

/// `max |l / L - 1|` over the edges `[a, b]` with rest lengths `L`, at positions `x`.
fn max_strain(edges: &[[usize; 2]], rest_lengths: &[f64], x: &[Vector3<f64>]) -> f64 {
    edges
        .iter()
        .zip(rest_lengths)
        .map(|([a, b], l0)| ((x[*a] - x[*b]).norm() / l0 - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The result of a bisection: the largest dt found stable and the smallest found unstable.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Bracket {
    pub stable: Option<f64>,
    pub unstable: Option<f64>,
    /// Cells run.
    pub runs: usize,
}

/// Where bracketing starts, as a fraction of the estimate: off the estimate, so that the estimate is not
/// itself one of the points tried and the measurement cannot round to it.
pub const BRACKET_START: f64 = 0.6;

/// The critical time step of `scheme` at this stiffness by bisection on `log(dt)`: starting from
/// `start` ([`BRACKET_START`] times the estimate), the step is doubled (or halved) until the status flips, then the bracket is
/// halved in `log(dt)` until `unstable / stable <= 1 + BISECT_TOLERANCE`. A cell counts as stable only
/// with status `stable`. Gives up bracketing after a factor 2^40 either way.
pub fn bisect(
    setup: &mut Setup,
    stiffness: f64,
    scheme: Scheme,
    steps: usize,
    start: f64,
) -> Bracket {
    let mut b = Bracket::default();
    if !(start.is_finite() && start > 0.0) {
        return b;
    }
    let mut stable_at = |dt: f64, b: &mut Bracket| {
        b.runs += 1;
        setup.run(stiffness, dt, scheme, steps).status == Status::Stable
    };
    let mut dt = start;
    if stable_at(dt, &mut b) {
        b.stable = Some(dt);
        for _ in 0..40 {
            dt *= 2.0;
            if stable_at(dt, &mut b) {
                b.stable = Some(dt);
            } else {
                b.unstable = Some(dt);
                break;
            }
        }
    } else {
        b.unstable = Some(dt);
        for _ in 0..40 {
            dt *= 0.5;
            if stable_at(dt, &mut b) {
                b.stable = Some(dt);
                break;
            }
            b.unstable = Some(dt);
        }
    }
    let (Some(mut lo), Some(mut hi)) = (b.stable, b.unstable) else {
        return b;
    };
    while hi / lo > 1.0 + BISECT_TOLERANCE {
        let mid = (lo * hi).sqrt();
        if stable_at(mid, &mut b) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    b.stable = Some(lo);
    b.unstable = Some(hi);
    b
}
