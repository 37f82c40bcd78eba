//! Convergence studies through the library API: a sharded study merged through its JSON equals the
//! unsharded one bit for bit, every float survives the JSON round trip (with values serde_json's fast
//! path misreads), progress is reported, and bad specs are errors that say what to do.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use drape_study::converge::{self, ConvergeSpec, ConvergeStudy, Probe, ReferenceChoice, Shard};
use drape_study::{Progress, SceneSource, StudyError};

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The study of issue 11: the clamped membrane, 4x2, 8x4, 16x8 cells, its largest displacement.
fn membrane() -> (SceneSource, ConvergeSpec) {
    let scene = SceneSource::from_file(workspace().join("docs/scenes/membrane_static.toml"))
        .expect("the scene loads");
    let spec = ConvergeSpec {
        refine: vec![4, 8, 16],
        probe: Some(Probe::MaxDisplacement),
        max_runs: 1,
        time_budget: 0.0,
        ..ConvergeSpec::default()
    };
    (scene, spec)
}

/// Every float of a study's analysis and values, as bits, with the row it belongs to.
fn bits(s: &ConvergeStudy) -> Vec<(usize, &'static str, Option<u64>)> {
    let mut out = Vec::new();
    for a in s.analysis.as_ref().expect("a whole study") {
        for (k, r) in a.reference.iter().enumerate() {
            out.push((k, "reference", Some(r.to_bits())));
        }
        out.push((0, "richardson", a.richardson_order.map(f64::to_bits)));
        for r in &a.rows {
            out.push((r.index, "error", r.error.map(f64::to_bits)));
            out.push((r.index, "order", r.order.map(f64::to_bits)));
        }
    }
    for p in &s.points {
        for v in &p.value {
            out.push((p.index, "value", Some(v.to_bits())));
        }
    }
    out
}

/// study.csv with the timing columns (wall time, runs) blanked: they are the only fields two runs of
/// one study may differ in.
fn csv_without_timing(s: &ConvergeStudy) -> String {
    s.csv()
        .lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .map(|(i, f)| if i == 9 || i == 10 { "*" } else { f })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn shards_merged_through_their_json_equal_the_unsharded_study_bit_for_bit() {
    let (scene, spec) = membrane();
    let whole = converge::run(&spec, &scene, &()).expect("the study runs");
    assert_eq!(whole.points.len(), 3);
    let parts: Vec<(String, ConvergeStudy)> = (0..2)
        .map(|k| {
            let spec = ConvergeSpec {
                shard: Some(Shard { k, n: 2 }),
                ..spec.clone()
            };
            let part = converge::run(&spec, &scene, &()).expect("the shard runs");
            assert!(part.analysis.is_none(), "a shard is not analysed");
            assert_eq!(part.shard.as_deref(), Some(format!("{k}/2").as_str()));
            // through the file a cluster job would write
            let text = part.to_json().unwrap();
            (
                format!("shard {k}"),
                ConvergeStudy::from_json(&text).unwrap(),
            )
        })
        .collect();
    let merged = converge::merge(parts).expect("the shards make one study");
    assert_eq!(bits(&merged), bits(&whole));
    assert_eq!(csv_without_timing(&merged), csv_without_timing(&whole));
    // and the 4x2 point's value prints as the unsharded study prints it
    let coarse = |s: &ConvergeStudy| format!("{:e}", s.points[0].value[0]);
    assert_eq!(coarse(&merged), coarse(&whole));
}

#[test]
fn merge_refuses_missing_repeated_and_foreign_points() {
    let (scene, spec) = membrane();
    let spec0 = ConvergeSpec {
        shard: Some(Shard { k: 0, n: 2 }),
        ..spec.clone()
    };
    let part = converge::run(&spec0, &scene, &()).unwrap();
    let missing = converge::merge(vec![("a".into(), part.clone())]).unwrap_err();
    assert!(
        matches!(&missing, StudyError::Input(m) if m.contains("miss points [1]")),
        "{missing}"
    );
    let twice =
        converge::merge(vec![("a".into(), part.clone()), ("b".into(), part.clone())]).unwrap_err();
    assert!(twice.message().contains("appears twice (b)"), "{twice}");
    let mut foreign = part.clone();
    foreign.header.refine = vec![4, 8];
    let other = converge::merge(vec![("a".into(), part), ("b".into(), foreign)]).unwrap_err();
    assert!(
        other.message().contains("b belongs to another study"),
        "{other}"
    );
}

/// Strings whose correctly rounded `f64` serde_json's default (fast-path) parser misses by an ulp
/// (each checked against serde_json 1.0.157 built without `float_roundtrip`): the first is the 4x2
/// point's value of issue 11, which a merged study printed as ...872e-3.
const FAST_PATH_MISREADS: [&str; 3] = [
    "0.009235540887075873",
    "2.2250738585072011e-308",
    "9007199254740993.0",
];

/// f64s from SplitMix64 bits (finite ones): about 30% of them the fast path misreads.
fn random_floats(n: usize) -> Vec<f64> {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut values = Vec::with_capacity(n);
    while values.len() < n {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        let v = f64::from_bits(z ^ (z >> 31));
        if v.is_finite() {
            values.push(v);
        }
    }
    values
}

#[test]
fn every_float_of_a_study_survives_its_json_round_trip() {
    let (scene, spec) = membrane();
    let mut study = converge::run(&spec, &scene, &()).unwrap();
    // The 4x2 point's value as issue 11's shard held it: the analysis (errors, orders, Richardson
    // reference) is computed from it and must come back as the same bits, as must the whole study.
    study.points[0].value = vec![FAST_PATH_MISREADS[0].parse().unwrap()];
    study.analyse();
    let back = ConvergeStudy::from_json(&study.to_json().unwrap()).unwrap();
    assert_eq!(bits(&back), bits(&study));
    assert_eq!(back, study, "the whole study, timings included");
    // Values and times over every magnitude, hard strings included, through the same file.
    let hard: Vec<f64> = FAST_PATH_MISREADS
        .iter()
        .map(|s| s.parse().unwrap())
        .chain(random_floats(6000))
        .collect();
    let mut many = study.clone();
    many.analysis = None;
    for (p, chunk) in many.points.iter_mut().zip(hard.chunks(2001)) {
        p.value = chunk.to_vec();
        p.wall_time = chunk[1].abs();
    }
    let back = ConvergeStudy::from_json(&many.to_json().unwrap()).unwrap();
    let wrong: Vec<(f64, f64)> = many
        .points
        .iter()
        .zip(&back.points)
        .flat_map(|(a, b)| {
            let (a, b) = (
                a.value.iter().chain([&a.wall_time]),
                b.value.iter().chain([&b.wall_time]),
            );
            a.copied().zip(b.copied())
        })
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .collect();
    assert!(
        wrong.is_empty(),
        "{} of {} values changed in the JSON round trip, e.g. {:?}",
        wrong.len(),
        hard.len(),
        &wrong[..wrong.len().min(3)]
    );
    assert_eq!(back, many);
    for s in FAST_PATH_MISREADS {
        let v: f64 = drape_study::json::from_str(s).unwrap();
        assert_eq!(v.to_bits(), s.parse::<f64>().unwrap().to_bits(), "{s}");
    }
}

/// Counts what a study reports.
#[derive(Default)]
struct Counter {
    started: AtomicUsize,
    advanced: AtomicUsize,
    warnings: AtomicUsize,
    finished: AtomicUsize,
}

impl Progress for Counter {
    fn start(&self, total: u64) {
        self.started.store(total as usize, Ordering::SeqCst);
    }
    fn advance(&self) {
        self.advanced.fetch_add(1, Ordering::SeqCst);
    }
    fn warn(&self, _: &str) {
        self.warnings.fetch_add(1, Ordering::SeqCst);
    }
    fn finish(&self) {
        self.finished.fetch_add(1, Ordering::SeqCst);
    }
}

#[test]
fn progress_counts_every_point_and_warns_of_a_probe_off_the_grid() {
    let (scene, mut spec) = membrane();
    // (0.3125, 0.25) is a grid point only at 16x8 cells (h = 0.0625 m): two warnings, at 4x2 and 8x4
    spec.probe = Some("vertex:0.3125,0.25,0".parse().unwrap());
    spec.jobs = 2;
    let counter = Counter::default();
    let study = converge::run(&spec, &scene, &counter).unwrap();
    assert_eq!(counter.started.load(Ordering::SeqCst), 3);
    assert_eq!(counter.advanced.load(Ordering::SeqCst), 3);
    assert_eq!(counter.finished.load(Ordering::SeqCst), 1);
    assert_eq!(counter.warnings.load(Ordering::SeqCst), 2);
    assert!(study.points.iter().all(|p| p.concurrent));
    let rows = study.rows();
    assert_eq!(rows.len(), 3);
    assert_eq!((rows[2].cells_x, rows[2].cells_y), (Some(16), Some(8)));
    assert_eq!(rows[2].value.len(), 3);
}

#[test]
fn bad_specs_are_input_errors_that_say_what_to_give() {
    let (scene, spec) = membrane();
    let cases: Vec<(ConvergeSpec, &str)> = vec![
        (
            ConvergeSpec {
                refine: vec![],
                ..spec.clone()
            },
            "nothing to refine",
        ),
        (
            ConvergeSpec {
                refine: vec![0, 4],
                ..spec.clone()
            },
            "levels are cell counts >= 1",
        ),
        (
            ConvergeSpec {
                dt: vec![0.1],
                refine: vec![4],
                ..spec.clone()
            },
            "static solve: drop --dt",
        ),
        (
            ConvergeSpec {
                refine: vec![3],
                ..spec.clone()
            },
            "at least two levels",
        ),
        (
            ConvergeSpec {
                refine: vec![3, 6],
                reference: ReferenceChoice::Analytic,
                ..spec.clone()
            },
            "needs `[reference] value`",
        ),
        (
            ConvergeSpec {
                reference: ReferenceChoice::File("no/such/file.vtu".into()),
                ..spec.clone()
            },
            "an existing file",
        ),
        (
            ConvergeSpec {
                jobs: 0,
                ..spec.clone()
            },
            "--jobs 1 or more",
        ),
        (
            ConvergeSpec {
                time_budget: f64::NAN,
                ..spec.clone()
            },
            "finite budget",
        ),
        (
            ConvergeSpec {
                probe: Some(Probe::Energy {
                    term: Some("hinge".into()),
                }),
                ..spec.clone()
            },
            "names no term of the scene; its terms are stvk",
        ),
        (
            ConvergeSpec {
                probe: Some(Probe::Vertex {
                    point: [5.0, 0.0, 0.0],
                }),
                ..spec.clone()
            },
            "outside the mesh",
        ),
    ];
    for (spec, expected) in cases {
        match converge::plan(&spec, &scene, &()) {
            Err(StudyError::Input(m)) => assert!(m.contains(expected), "{m:?} lacks {expected:?}"),
            Err(e) => panic!("{expected}: not an input error: {e}"),
            Ok(_) => panic!("{expected}: accepted"),
        }
    }
    for bad in ["2/2", "1", "a/b", "0/0"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(Shard::parse("1/3").unwrap(), Shard { k: 1, n: 3 });
    let broken = SceneSource::from_str("[mesh]\ngrid = 3\n", "broken.toml", ".");
    let e = converge::plan(&spec, &broken, &())
        .err()
        .expect("a broken scene");
    assert!(
        matches!(&e, StudyError::Input(m) if m.contains("broken.toml")),
        "{e}"
    );
}
