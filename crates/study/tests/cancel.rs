//! `Progress::cancelled`: a study asked to stop starts no further point or cell and says so.

use std::sync::atomic::{AtomicUsize, Ordering};

use drape_study::converge::{self, ConvergeSpec, Probe};
use drape_study::stability::{self, Scheme, StabilitySpec, Sweep};
use drape_study::{Progress, SceneSource, StudyError};

const MEMBRANE: &str = r#"
[mesh]
grid = { size = [1.0, 0.5], cells = [2, 1], diagonal = "ij", plane = "xy" }
[mass]
density = 0.02
[[energy]]
kind = "stvk"
young = 500.0
poisson = 0.25
thickness = 0.02
[[pin]]
where = "x <= 0.0"
[load]
gravity = [0.0, -1.0, 0.0]
[solve]
kind = "static"
"#;

const CLOTH: &str = r#"
[mesh]
grid = { size = [1.0, 1.0], cells = [2, 2], diagonal = "ij", plane = "xz" }
[mass]
density = 0.2
[[energy]]
kind = "stvk"
young = 1.0e3
poisson = 0.3
thickness = 1.0e-3
[[pin]]
corners = ["x0z1", "x1z1"]
[solve]
kind = "symplectic-euler"
dt = 1.0e-3
steps = 1
"#;

/// Cancels once `after` units are done; counts the units.
struct CancelAfter {
    after: usize,
    done: AtomicUsize,
}

impl Progress for CancelAfter {
    fn advance(&self) {
        self.done.fetch_add(1, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.done.load(Ordering::Relaxed) >= self.after
    }
}

fn cancel_after(after: usize) -> CancelAfter {
    CancelAfter {
        after,
        done: AtomicUsize::new(0),
    }
}

#[test]
fn a_cancelled_convergence_study_stops_after_the_running_point() {
    let scene = SceneSource::from_str(MEMBRANE, "membrane", ".");
    let spec = ConvergeSpec {
        refine: vec![2, 4, 8],
        probe: Some(Probe::MaxDisplacement),
        max_runs: 1,
        ..ConvergeSpec::default()
    };
    let p = cancel_after(1);
    let err = converge::run(&spec, &scene, &p).unwrap_err();
    assert!(
        matches!(&err, StudyError::Failed(m) if m.contains("cancelled before point")),
        "{err}"
    );
    assert_eq!(p.done.load(Ordering::Relaxed), 1, "one point ran");
    // and the default never cancels
    assert_eq!(converge::run(&spec, &scene, &()).unwrap().points.len(), 3);
}

#[test]
fn a_cancelled_stability_study_stops_before_the_next_cell() {
    let scene = SceneSource::from_str(CLOTH, "cloth", ".");
    let spec = StabilitySpec {
        sweep: Some(Sweep::Young(vec![1e3, 1e4])),
        dt: Some(vec![1e-4, 1e-3]),
        integrators: Some(vec![Scheme::SymplecticEuler]),
        steps: 5,
        ..StabilitySpec::default()
    };
    let p = cancel_after(3);
    let err = stability::run(&spec, &scene, &p).unwrap_err();
    assert!(
        matches!(&err, StudyError::Failed(m) if m.contains("cancelled before young = 1e4")),
        "{err}"
    );
    assert_eq!(p.done.load(Ordering::Relaxed), 3);
    assert_eq!(stability::run(&spec, &scene, &()).unwrap().cells.len(), 4);
}
