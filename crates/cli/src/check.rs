//! `drape check`: every term's derivatives, every way they can be computed, at the rest state and at a
//! perturbed state.
//!
//! At the rest state an elastic term is at its minimum: its gradient is zero up to round-off, and a
//! relative gradient error there divides round-off by round-off. So the gradient at rest is measured in
//! absolute terms, against the same term's gradient at the perturbed state; when it is zero to round-off
//! (below [`STATIONARY`] of it) the rest-state verdict rests on the Hessians alone and the gradient ratios
//! are printed as `n/a`. Gradients are judged at the perturbed state, where they are not zero. A term
//! whose rest state is not stationary (a curved shell built with a flat rest frame) is judged in full at
//! both states.

use std::fmt::Write;

use drape_forces::{CheckOptions, CheckReport};
use nalgebra::Vector3;

use crate::args::CheckArgs;
use crate::config::load_scene;
use crate::error::CliError;

/// `|g_rest| <= STATIONARY |g_perturbed|` counts as a zero gradient at rest. Round-off gives about
/// `1e-16 / amplitude`; a real residual stress gives order one.
pub const STATIONARY: f64 = 1e-8;

/// Which state a report is for, and what is known about the gradient there.
struct StateNote {
    /// `|g|` at this state (N), with the scene's method, if measured.
    gradient_norm: Option<f64>,
    /// Whether the state is a stationary point of the term (gradient ratios not applicable).
    stationary: bool,
}

/// Runs `drape check`; `Ok(true)` when every term passed at both states.
///
/// # Errors
/// [`CliError::Input`] for a bad scene or option; [`CliError::Failed`] if a term cannot be evaluated.
pub fn check(args: CheckArgs) -> Result<bool, CliError> {
    if !(args.amplitude.is_finite() && args.amplitude > 0.0 && args.amplitude < 1.0) {
        return Err(CliError::Input(format!(
            "--amplitude {} is out of range: give a relative amplitude in (0, 1), for example 0.05",
            args.amplitude
        )));
    }
    if !(args.fd_tolerance.is_finite() && args.fd_tolerance > 0.0) {
        return Err(CliError::Input(format!(
            "--fd-tolerance {} is out of range: give a positive relative error, for example 1e-6",
            args.fd_tolerance
        )));
    }
    if args.max_vertices == 0 {
        return Err(CliError::Input(
            "--max-vertices 0 checks nothing: give 1 or more".into(),
        ));
    }
    let loaded = load_scene(args.scene.as_deref())?;
    let scene = &loaded.scene;
    let terms = scene.checkable_terms().map_err(CliError::input)?;
    let energies = scene.model().potential().terms();
    // every node: the vertices, then a midedge shell's director nodes at their rest value 0
    let rest: Vec<Vector3<f64>> = scene
        .model()
        .state(scene.mesh().positions().to_vec())
        .map_err(|e| CliError::Failed(format!("{}: {e}", scene.name())))?
        .x;
    let mut options = CheckOptions {
        max_vertices: Some(args.max_vertices),
        ..CheckOptions::default()
    };
    options.tolerances.fd_gradient = args.fd_tolerance;
    options.tolerances.fd_hessian = args.fd_tolerance;
    let fail = |e: drape_forces::EvalError| CliError::Failed(format!("{}: {e}", scene.name()));
    // The scene's own adapter of term i, when the model lists the terms in the same order.
    let aligned = energies.len() == terms.len()
        && energies
            .iter()
            .zip(&terms)
            .all(|(e, t)| e.name() == t.name());
    let gradient_norm = |i: usize, x: &[Vector3<f64>]| -> Result<Option<f64>, CliError> {
        if !aligned {
            return Ok(None);
        }
        let mut g = vec![0.0; 3 * x.len()];
        energies[i].add_gradient(x, &mut g).map_err(fail)?;
        Ok(Some(g.iter().map(|c| c * c).sum::<f64>().sqrt()))
    };

    let mut out = String::new();
    let _ = writeln!(
        out,
        "drape check {}: {} term{}, at the rest state and at a perturbed state (amplitude {}, seed {})",
        scene.name(),
        terms.len(),
        if terms.len() == 1 { "" } else { "s" },
        args.amplitude,
        args.seed
    );
    let mut rest_reports = Vec::with_capacity(terms.len());
    let mut perturbed_reports = Vec::with_capacity(terms.len());
    for (i, term) in terms.iter().enumerate() {
        let x = term.perturbed(&rest, args.amplitude, args.seed);
        let perturbed = term.check(&x, &options).map_err(fail)?;
        let at_rest = term.check(&rest, &options).map_err(fail)?;
        let (g_rest, g_pert) = (gradient_norm(i, &rest)?, gradient_norm(i, &x)?);
        let stationary = match (g_rest, g_pert) {
            (Some(r), Some(p)) => r <= STATIONARY * p,
            // Without the scene's gradient, fall back on the check's own reading: an undefined ratio.
            _ => at_rest.best_gradient().is_none_or(|(_, e)| !e.is_finite()),
        };
        rest_reports.push((
            at_rest,
            StateNote {
                gradient_norm: g_rest,
                stationary,
            },
            g_pert,
        ));
        perturbed_reports.push((
            perturbed,
            StateNote {
                gradient_norm: g_pert,
                stationary: false,
            },
            None,
        ));
    }
    let mut failed = Vec::new();
    for (label, reports) in [
        ("rest state", &rest_reports),
        ("perturbed state", &perturbed_reports),
    ] {
        let _ = writeln!(out, "\n== {label} ==");
        for (report, note, reference) in reports {
            let failures = verdict(report, note);
            render(&mut out, report, note, *reference, &failures);
            if !failures.is_empty() {
                failed.push(format!("{} at the {label}", report.term));
            }
        }
    }
    let _ = writeln!(out);
    if failed.is_empty() {
        let _ = writeln!(
            out,
            "PASSED: {} term{} of {} at both states",
            terms.len(),
            if terms.len() == 1 { "" } else { "s" },
            scene.name()
        );
    } else {
        let _ = writeln!(out, "FAILED: {}", failed.join("; "));
    }
    print!("{out}");
    Ok(failed.is_empty())
}

/// The failed criteria of `report`: all of the check's own at a non-stationary state; at a stationary
/// one, only the Hessian criteria (FD Hessian, Hessians of the other methods, AD symmetry).
fn verdict(report: &CheckReport, note: &StateNote) -> Vec<String> {
    if !note.stationary {
        return report.failures.clone();
    }
    let tol = report.tolerances;
    let within = |e: f64, t: f64| e <= t; // false for NaN
    let mut failures = Vec::new();
    if let Some((s, e)) = report.best_hessian()
        && !within(e, tol.fd_hessian)
    {
        failures.push(format!(
            "FD Hessian: best error {e:.2e} (step {s:.0e}) > {:.1e}",
            tol.fd_hessian
        ));
    }
    for a in &report.agreements {
        if !within(a.hessian, tol.exact) {
            failures.push(format!(
                "{} Hessian disagrees with ad: {:.2e} > {:.1e}",
                a.method, a.hessian, tol.exact
            ));
        }
    }
    if !within(report.ad_asymmetry, tol.symmetry) {
        failures.push(format!(
            "ad Hessian asymmetry {:.2e} > {:.1e}",
            report.ad_asymmetry, tol.symmetry
        ));
    }
    failures
}

/// A relative error, or `n/a` where it is not meaningful.
fn rel(e: f64, applicable: bool) -> String {
    if applicable {
        format!("{e:.2e}")
    } else {
        "n/a".into()
    }
}

/// The table of one term at one state.
fn render(
    out: &mut String,
    r: &CheckReport,
    note: &StateNote,
    perturbed_gradient: Option<f64>,
    failures: &[String],
) {
    let _ = writeln!(
        out,
        "{}: {} elements ({} vertices each); {} of {} vertices checked",
        r.term, r.elements, r.stencil_len, r.vertices_checked, r.vertices_total
    );
    let g_ok = !note.stationary;
    match (note.gradient_norm, perturbed_gradient) {
        (Some(g), Some(p)) if note.stationary => {
            let _ = writeln!(
                out,
                "  |gradient| = {g:.2e} N here, {:.1e} of the perturbed state's {p:.2e} N: zero to \
                 round-off, so gradient ratios are n/a and only Hessians are judged",
                if p > 0.0 { g / p } else { 0.0 }
            );
        }
        (Some(g), _) => {
            let _ = writeln!(out, "  |gradient| = {g:.2e} N");
        }
        (None, _) if note.stationary => {
            let _ = writeln!(
                out,
                "  the gradient is zero here: gradient ratios are n/a and only Hessians are judged"
            );
        }
        (None, _) => {}
    }
    let _ = writeln!(
        out,
        "  {:>8}  {:>16}  {:>16}",
        "step", "gradient FD/AD", "Hessian FD/AD"
    );
    let best_g = r.best_gradient().map(|b| b.0);
    let best_h = r.best_hessian().map(|b| b.0);
    for s in &r.steps {
        let mark = |b: Option<f64>, ok: bool| if ok && b == Some(s.step) { '*' } else { ' ' };
        let _ = writeln!(
            out,
            "  {:>8.1e}  {:>15}{}  {:>15}{}",
            s.step,
            rel(s.gradient, g_ok),
            mark(best_g, g_ok),
            rel(s.hessian, true),
            mark(best_h, true)
        );
    }
    let _ = writeln!(
        out,
        "  best (*) against tolerance: gradient {:.1e}, Hessian {:.1e}",
        r.tolerances.fd_gradient, r.tolerances.fd_hessian
    );
    for a in &r.agreements {
        let _ = writeln!(
            out,
            "  {} vs ad: value {}, gradient {}, Hessian {:.2e} (tolerance {:.1e})",
            a.method,
            rel(a.value, g_ok),
            rel(a.gradient, g_ok),
            a.hessian,
            r.tolerances.exact
        );
    }
    let _ = writeln!(
        out,
        "  Hessian asymmetry: ad {:.2e} (tolerance {:.1e}), fd {:.2e}",
        r.ad_asymmetry, r.tolerances.symmetry, r.fd_asymmetry
    );
    if failures.is_empty() {
        let _ = writeln!(out, "  PASS");
    } else {
        for f in failures {
            let _ = writeln!(out, "  FAIL: {f}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use drape_forces::{Agreement, Method, StepErrors, Tolerances};

    fn report(gradient: f64, hessian: f64, agreement_hessian: f64) -> CheckReport {
        CheckReport {
            term: "stvk",
            stencil_len: 3,
            elements: 2,
            vertices_checked: 4,
            vertices_total: 4,
            steps: vec![StepErrors {
                step: 1e-4,
                gradient,
                hessian,
            }],
            agreements: vec![Agreement {
                method: Method::ReducedAd,
                value: f64::INFINITY,
                gradient: f64::INFINITY,
                hessian: agreement_hessian,
            }],
            ad_asymmetry: 0.0,
            fd_asymmetry: 0.0,
            tolerances: Tolerances::default(),
            failures: vec!["one-ring FD gradient: best error inf".into()],
        }
    }

    #[test]
    fn at_a_stationary_state_only_hessians_are_judged() {
        let note = StateNote {
            gradient_norm: Some(1e-17),
            stationary: true,
        };
        assert!(verdict(&report(f64::INFINITY, 1e-9, 1e-15), &note).is_empty());
        // A wrong Hessian still fails at rest, by FD and by the other method.
        assert_eq!(verdict(&report(f64::INFINITY, 1e-2, 1e-15), &note).len(), 1);
        assert_eq!(verdict(&report(f64::INFINITY, 1e-9, 1e-3), &note).len(), 1);
        // NaN never passes.
        assert_eq!(verdict(&report(0.0, f64::NAN, 1e-15), &note).len(), 1);
    }

    #[test]
    fn away_from_rest_the_checks_own_failures_stand() {
        let note = StateNote {
            gradient_norm: Some(1.0),
            stationary: false,
        };
        assert_eq!(verdict(&report(1e-9, 1e-9, 1e-15), &note).len(), 1);
    }

    #[test]
    fn the_table_marks_gradient_ratios_not_applicable_at_rest() {
        let note = StateNote {
            gradient_norm: Some(1e-17),
            stationary: true,
        };
        let mut s = String::new();
        render(
            &mut s,
            &report(f64::INFINITY, 1e-9, 1e-15),
            &note,
            Some(2.0),
            &[],
        );
        assert!(s.contains("n/a") && !s.contains("inf"), "{s}");
        assert!(s.contains("PASS"));
    }
}
