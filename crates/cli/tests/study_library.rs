//! The studies run through drape-study's API give what `drape converge` and `drape stability` write:
//! the same study.json and CSV files, field by field and bit for bit, except the wall times (and the
//! count of timed runs, which follows from them), which no two runs share.

mod common;

use std::path::Path;

use common::*;
use drape_study::SceneSource;
use drape_study::converge::{self, ConvergeSpec, ConvergeStudy, Probe};
use drape_study::stability::{self, Scheme, StabilitySpec, StabilityStudy, Sweep};

/// `text` (CSV) with the named columns blanked.
fn blank_columns(text: &str, names: &[&str]) -> String {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    let skip: Vec<usize> = header
        .split(',')
        .enumerate()
        .filter(|(_, c)| names.contains(c))
        .map(|(i, _)| i)
        .collect();
    std::iter::once(header.to_string())
        .chain(lines.map(|l| {
            l.split(',')
                .enumerate()
                .map(|(i, f)| if skip.contains(&i) { "*" } else { f })
                .collect::<Vec<_>>()
                .join(",")
        }))
        .collect::<Vec<_>>()
        .join("\n")
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn a_convergence_study_through_the_library_equals_the_clis() {
    let scene = workspace().join("docs/scenes/membrane_static.toml");
    let out = temp_dir("study-library-converge").join("study");
    let o = run(drape()
        .args([
            "converge",
            "--refine",
            "4,8,16",
            "--probe",
            "max-displacement",
            "-q",
            "--out",
        ])
        .arg(&out)
        .arg(&scene));
    assert_exit(&o, 0);
    let spec = ConvergeSpec {
        refine: vec![16, 4, 8],
        probe: Some(Probe::MaxDisplacement),
        ..ConvergeSpec::default()
    };
    let mut ours = converge::run(&spec, &SceneSource::from_file(&scene).unwrap(), &()).unwrap();
    let mut cli = ConvergeStudy::from_json(&read(&out, "study.json")).unwrap();
    let timing = ["wall_time_s", "runs"];
    assert_eq!(
        blank_columns(&ours.csv(), &timing),
        blank_columns(&read(&out, "study.csv"), &timing)
    );
    for p in ours.points.iter_mut().chain(cli.points.iter_mut()) {
        (p.wall_time, p.runs) = (0.0, 0);
    }
    assert_eq!(ours, cli);
    // and the JSON text itself, once the timings are equal
    assert_eq!(ours.to_json().unwrap(), cli.to_json().unwrap());
}

#[test]
fn a_stability_study_through_the_library_equals_the_clis() {
    let scene = workspace().join("validation/scenes/stability_membrane.toml");
    let out = temp_dir("study-library-stability").join("study");
    let o = run(drape()
        .arg("stability")
        .arg(&scene)
        .args([
            "--young",
            "1e3,1e5",
            "--dt",
            "1e-3,1e-2",
            "--integrators",
            "symplectic-euler,backward-euler",
            "--steps",
            "30",
            "--bisect",
            "-q",
            "--out",
        ])
        .arg(&out));
    assert_exit(&o, 0);
    let spec = StabilitySpec {
        sweep: Some(Sweep::Young(vec![1e3, 1e5])),
        dt: Some(vec![1e-3, 1e-2]),
        integrators: Some(vec![Scheme::SymplecticEuler, Scheme::BackwardEuler]),
        steps: 30,
        bisect: true,
        ..StabilitySpec::default()
    };
    let mut ours = stability::run(&spec, &SceneSource::from_file(&scene).unwrap(), &()).unwrap();
    let mut cli = StabilityStudy::from_json(&read(&out, "stability.json")).unwrap();
    assert_eq!(
        blank_columns(&ours.cells_csv(), &["wall_time"]),
        blank_columns(&read(&out, "stability.csv"), &["wall_time"])
    );
    assert_eq!(ours.critical_csv(), read(&out, "critical.csv"));
    for c in ours.cells.iter_mut().chain(cli.cells.iter_mut()) {
        c.wall_time = 0.0;
    }
    // as text: a blown-up cell's infinite energy is written null and read back NaN, which `==` on
    // f64 would call unequal to itself
    assert_eq!(ours.to_json().unwrap(), cli.to_json().unwrap());
}
