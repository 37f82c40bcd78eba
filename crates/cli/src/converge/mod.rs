//! `drape converge`: convergence studies that report error against run time (docs/converge.md).
//!
//! A study is a sequence of refinement levels (grid cells `--refine`, time steps `--dt`, or both paired
//! level by level) for each `[[variant]]` of the scene. Each point is the scene's TOML with the level's
//! `cells` / `dt` and the variant's tables merged in, loaded through drape-scene and run in-process
//! through drape-integrate exactly as `drape run` would (static solve or time loop), without writing
//! frames. The probe is read at the end; [`study::analyse`] turns the values into errors against an
//! analytic value or the (Richardson-extrapolated) finest run, and observed orders.
//!
//! **Validated before anything runs.** Every point's scene is built once up front, so a bad option, a
//! scene without a grid under `--refine`, a dt that does not divide the duration, a probe outside the
//! mesh or a missing reference exits with 2 before the first solve; outputs are written only at the end,
//! atomically, so a failed study leaves nothing behind.
//!
//! **Honest timing.** A point's wall time is the median over repeated runs (scene build + solve),
//! repeated until 1 s of total time or 5 runs; the count is in every output. `--jobs N` runs points in
//! parallel only when asked, and marks those times as concurrent.
//!
//! **Job arrays.** `--shard K/N` runs the points with `index % N == K` and writes a partial study.json;
//! `--merge DIR...` checks that the partial studies belong to one study and cover it exactly once, and
//! writes the same outputs as an unsharded run, with the same errors bit for bit (values round-trip
//! through JSON exactly).

mod reference;
mod report;
pub mod study;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use drape_integrate::solve_static;
use drape_scene::{Scene, SolveKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use toml::{Table, Value};

use crate::args::ConvergeArgs;
use crate::error::CliError;
use crate::outdir::OutputDir;
use reference::ReferenceField;
use report::StudyFile;
use study::{Header, Point, Probe, Reference, Refines};

/// Repeat a point until this much total wall time (s) ...
const TIME_BUDGET: f64 = 1.0;
/// ... or this many runs.
const MAX_RUNS: usize = 5;

/// One point, ready to run: its scene text and where it sits in the study.
struct Job {
    index: usize,
    variant: String,
    level: usize,
    cells: Option<[usize; 2]>,
    h: Option<f64>,
    dt: Option<f64>,
    text: String,
    name: String,
    probe_vertex: Option<usize>,
    /// The reference field at each vertex's material point (the field probe).
    field_reference: Option<Vec<nalgebra::Vector3<f64>>>,
}

/// Runs `drape converge`.
///
/// # Errors
/// [`CliError::Input`] (exit 2) for bad options, scenes, probes and references, before anything is run
/// or written; [`CliError::Failed`] (exit 1) when a point's solve fails or an output cannot be written.
pub fn converge(args: ConvergeArgs) -> Result<ExitCode, CliError> {
    if !args.merge.is_empty() {
        return merge(args);
    }
    let scene_path = args
        .scene
        .clone()
        .ok_or_else(|| CliError::Input("give a scene file, or --merge DIR...".into()))?;
    if args.jobs == 0 {
        return Err(CliError::Input(
            "--jobs 0 runs nothing: give --jobs 1 or more".into(),
        ));
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    // The scene as drape run sees it: errors point at FILE:LINE:COL.
    let base_scene = Scene::from_file(&scene_path).map_err(CliError::input)?;
    let text = std::fs::read_to_string(&scene_path)
        .map_err(|e| CliError::Input(format!("cannot read {}: {e}", scene_path.display())))?;
    let mut table: Table = text
        .parse()
        .map_err(|e| CliError::Input(format!("{}: {e}", scene_path.display())))?;
    let base_dir = scene_path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();

    // Refinement sequence.
    let mut refine = args.refine.clone();
    refine.sort_unstable();
    refine.dedup();
    if refine.contains(&0) {
        return Err(CliError::Input(
            "--refine 0: levels are cell counts >= 1".into(),
        ));
    }
    let mut dts = args.dt.clone();
    if let Some(bad) = dts.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(CliError::Input(format!(
            "--dt {bad}: time steps are finite numbers > 0 (s)"
        )));
    }
    dts.sort_by(|a, b| b.total_cmp(a));
    dts.dedup();
    let refines = match (refine.is_empty(), dts.is_empty()) {
        (true, true) => {
            return Err(CliError::Input(
                "nothing to refine: give --refine 8,16,32 (grid cells) and/or --dt 1e-2,5e-3 (s)"
                    .into(),
            ));
        }
        (false, true) => Refines::Mesh,
        (true, false) => Refines::Time,
        (false, false) => {
            if refine.len() != dts.len() {
                return Err(CliError::Input(format!(
                    "--refine has {} levels and --dt {}: given both, they are paired level by level, \
                     so give as many of each",
                    refine.len(),
                    dts.len()
                )));
            }
            Refines::Both
        }
    };
    let levels = refine.len().max(dts.len());
    if refines != Refines::Mesh && base_scene.solve().kind == SolveKind::Static {
        return Err(CliError::Input(format!(
            "--dt refines the time step, and {} is a static solve: drop --dt",
            scene_path.display()
        )));
    }
    if refines != Refines::Time && grid_cells(&table).is_none() {
        return Err(CliError::Input(format!(
            "--refine scales the grid's cells, and {} has no `[mesh] grid` with `cells`: use a grid mesh \
             or refine only --dt",
            scene_path.display()
        )));
    }

    // Reference and probe.
    let declared = table
        .remove("reference")
        .and_then(|v| v.as_table().cloned());
    let probe_text = args
        .probe
        .clone()
        .or_else(|| {
            declared
                .as_ref()
                .and_then(|r| r.get("probe"))
                .and_then(Value::as_str)
                .map(str::to_string)
        })
        .ok_or_else(|| {
            CliError::Input(format!(
                "no probe: give --probe (vertex:X,Y,Z, energy, energy:TERM or max-displacement) or \
                 `[reference] probe` in {}",
                scene_path.display()
            ))
        })?;
    let probe = Probe::parse(&probe_text)?;
    let mut reference_field = None;
    let reference = match args.reference.as_str() {
        "finest" => {
            if levels < 2 {
                return Err(CliError::Input(
                    "--reference finest needs at least two levels: give more --refine or --dt values"
                        .into(),
                ));
            }
            Reference::Finest
        }
        "analytic" => {
            let value = declared
                .as_ref()
                .and_then(|r| r.get("value"))
                .ok_or_else(|| {
                    CliError::Input(format!(
                        "--reference analytic needs `[reference] value` in {}: add it, or use \
                         --reference finest",
                        scene_path.display()
                    ))
                })?;
            let value: Vec<f64> = match value {
                Value::Array(a) => a.iter().filter_map(number).collect(),
                v => number(v).into_iter().collect(),
            };
            if value.len() != probe.components() {
                return Err(CliError::Input(format!(
                    "`[reference] value` has {} numbers and the probe {} measures {}: give {}",
                    value.len(),
                    probe.describe(),
                    probe.components(),
                    if probe.components() == 3 {
                        "[ux, uy, uz] (m)"
                    } else {
                        "one number"
                    }
                )));
            }
            Reference::Analytic { value }
        }
        file => {
            if !Path::new(file).is_file() {
                return Err(CliError::Input(format!(
                    "--reference {file:?}: give analytic, finest, or an existing file (a VTU with a \
                     `displacement` point field)"
                )));
            }
            let field = ReferenceField::read(Path::new(file))?;
            let value = match &probe {
                Probe::Vertex { point } => {
                    let u = field.at(&nalgebra::Vector3::from(*point)).ok_or_else(|| {
                        CliError::Input(format!(
                            "--probe {}: the point is outside the reference mesh of {file}",
                            probe.describe()
                        ))
                    })?;
                    vec![u.x, u.y, u.z]
                }
                Probe::MaxDisplacement => vec![field.max_displacement()],
                Probe::Field => vec![0.0],
                Probe::Energy { .. } => {
                    return Err(CliError::Input(format!(
                        "--probe {} has no value in a reference file, which holds displacements: \
                         use a vertex, max-displacement or field probe",
                        probe.describe()
                    )));
                }
            };
            reference_field = Some(field);
            Reference::File {
                path: file.to_string(),
                value,
            }
        }
    };
    if probe == Probe::Field && reference_field.is_none() {
        return Err(CliError::Input(
            "--probe field compares with a reference field: give --reference FILE".into(),
        ));
    }

    // Variants.
    let variants: Vec<(String, Table)> = match table.remove("variant") {
        None => vec![("scene".to_string(), Table::new())],
        Some(Value::Array(items)) => items
            .into_iter()
            .filter_map(|v| match v {
                Value::Table(mut t) => {
                    let name = t.remove("name")?.as_str()?.to_string();
                    Some((name, t))
                }
                _ => None,
            })
            .collect(),
        Some(_) => unreachable_shape()?,
    };
    let mut names: Vec<&str> = variants.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        return Err(CliError::Input(format!(
            "{}: two [[variant]] entries share a name: give each its own",
            scene_path.display()
        )));
    }

    // Every point, validated and built once.
    let out_dir = args.out.clone().unwrap_or_else(|| default_out(&scene_path));
    let out = OutputDir::validate(out_dir)?;
    out.refuse_reuse(args.force, STUDY_OUTPUTS, false)?;
    let mut jobs = Vec::new();
    let stem = scene_path.display().to_string();
    for (variant, overrides) in &variants {
        let mut merged = table.clone();
        merge_tables(&mut merged, overrides);
        let duration = duration_of(&mut merged);
        for level in 0..levels {
            let mut t = merged.clone();
            let cells = match refine.get(level) {
                Some(&n) => Some(set_cells(&mut t, n)?),
                None => None,
            };
            let dt = dts.get(level).copied();
            if let Some(dt) = dt {
                set_dt(&mut t, dt);
            }
            let name = format!(
                "{stem} (variant {variant:?}, level {level}{}{})",
                cells.map_or_else(String::new, |[a, b]| format!(", cells {a}x{b}")),
                dt.map_or_else(String::new, |d| format!(", dt {d}"))
            );
            let text = toml::to_string(&t).map_err(CliError::failed)?;
            let mut scene = Scene::from_str(&text, &name, &base_dir).map_err(CliError::input)?;
            if let (Some(duration), Some(dt)) = (duration, scene.solve().dt) {
                let planned = dt * scene.solve().steps as f64;
                if (planned - duration).abs() > 1e-9 * duration.max(dt) {
                    return Err(CliError::Input(format!(
                        "{name}: dt {dt} does not divide the duration {duration} s (the runs would end at \
                         {planned} s): choose time steps that divide it"
                    )));
                }
            }
            let probe_vertex = check_probe(&probe, &mut scene, &name)?;
            if let (Some(i), Probe::Vertex { point }) = (probe_vertex, &probe)
                && !args.quiet
            {
                let offset = (scene.mesh().positions()[i] - nalgebra::Vector3::from(*point)).norm();
                let h = grid_h(&t).unwrap_or(1.0);
                if offset > 1e-6 * h {
                    eprintln!(
                        "drape: warning: {name}: the probe point is {offset:.3e} m from its nearest vertex \
                         {i}; choose a point that is a vertex at every level, or the error includes the offset"
                    );
                }
            }
            let field_reference = match &reference_field {
                Some(f) if probe == Probe::Field => Some(field_at_vertices(f, &scene, &name)?),
                _ => None,
            };
            let h = grid_h(&t);
            jobs.push(Job {
                index: jobs.len(),
                variant: variant.clone(),
                level,
                cells,
                h,
                dt: scene.solve().dt,
                text,
                name,
                probe_vertex,
                field_reference,
            });
        }
    }
    let header = Header {
        drape_version: env!("CARGO_PKG_VERSION").into(),
        scene: stem,
        probe: probe.clone(),
        reference,
        refines,
        refine,
        dt: dts,
        variants: variants.iter().map(|(n, _)| n.clone()).collect(),
        points_total: jobs.len(),
    };
    let mine: Vec<&Job> = jobs
        .iter()
        .filter(|j| shard.is_none_or(|(k, n)| j.index % n == k))
        .collect();

    // Run.
    let concurrent = args.jobs > 1 && mine.len() > 1;
    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(mine.len() as u64), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] point {pos}/{len} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let results: Mutex<Vec<Option<Result<Point, CliError>>>> =
        Mutex::new((0..mine.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    let work = || {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            let Some(job) = mine.get(k) else { break };
            let r = measure(job, &probe, &base_dir, concurrent);
            bar.inc(1);
            bar.set_message(job.name.clone());
            let failed = r.is_err();
            results.lock().expect("no panics while locked")[k] = Some(r);
            if failed {
                next.store(mine.len(), Ordering::Relaxed);
                break;
            }
        }
    };
    if concurrent {
        std::thread::scope(|s| {
            for _ in 0..args.jobs.min(mine.len()) {
                s.spawn(work);
            }
        });
    } else {
        work();
    }
    bar.finish_and_clear();
    let mut points = Vec::with_capacity(mine.len());
    for r in results
        .into_inner()
        .expect("no panics while locked")
        .into_iter()
        .flatten()
    {
        points.push(r?);
    }
    if points.len() != mine.len() {
        return Err(CliError::Failed(
            "the study stopped before its last point".into(),
        ));
    }
    let study = StudyFile {
        header,
        shard: shard.map(|(k, n)| format!("{k}/{n}")),
        points,
        analysis: None,
    };
    finish(study, &out, args.quiet)
}

/// Analyses a whole study (not a shard), writes its outputs and prints the table.
fn finish(mut study: StudyFile, out: &OutputDir, quiet: bool) -> Result<ExitCode, CliError> {
    let dir = out.root();
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::Failed(format!("cannot create {}: {e}", dir.display())))?;
    if let Some(shard) = study.shard.clone() {
        let json = serde_json::to_string_pretty(&study).map_err(CliError::failed)?;
        crate::outdir::write_text(&dir.join("study.json"), &json)?;
        if !quiet {
            println!(
                "drape: shard {shard}: ran {} of {} points; wrote {}/study.json (combine the shards \
                 with drape converge --merge)",
                study.points.len(),
                study.header.points_total,
                dir.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    study.points.sort_by_key(|p| p.index);
    let analysis = study::analyse(&study.header, &study.points);
    let table = report::table(&study.header, &study.points, &analysis);
    let csv = report::csv(&study.header, &study.points, &analysis);
    let svg = report::svg(&study.header, &study.points, &analysis)?;
    study.analysis = Some(analysis);
    let json = serde_json::to_string_pretty(&study).map_err(CliError::failed)?;
    crate::outdir::write_text(&dir.join("study.csv"), &csv)?;
    crate::outdir::write_text(&dir.join("study.json"), &json)?;
    crate::outdir::write_text(&dir.join("study.svg"), &svg)?;
    if !quiet {
        print!("{table}");
        println!("drape: wrote {}/study.{{csv,json,svg}}", dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `drape converge --merge DIR...`.
fn merge(args: ConvergeArgs) -> Result<ExitCode, CliError> {
    let mut header: Option<Header> = None;
    let mut points: Vec<Point> = Vec::new();
    for dir in &args.merge {
        let path = dir.join("study.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            CliError::Input(format!(
                "--merge {}: cannot read {}: {e}; give directories written by drape converge",
                dir.display(),
                path.display()
            ))
        })?;
        let part: StudyFile = serde_json::from_str(&text).map_err(|e| {
            CliError::Input(format!(
                "{}: not a drape converge study: {e}",
                path.display()
            ))
        })?;
        match &header {
            None => header = Some(part.header),
            Some(h) if *h == part.header => {}
            Some(_) => {
                return Err(CliError::Input(format!(
                    "{} belongs to another study (its scene, probe, reference, levels or variants \
                     differ from {}): merge shards of one study only",
                    path.display(),
                    args.merge[0].join("study.json").display()
                )));
            }
        }
        for p in part.points {
            if points.iter().any(|q| q.index == p.index) {
                return Err(CliError::Input(format!(
                    "point {} appears twice ({}): give each shard's directory once",
                    p.index,
                    path.display()
                )));
            }
            points.push(p);
        }
    }
    let header = header.ok_or_else(|| CliError::Input("--merge needs directories".into()))?;
    let missing: Vec<usize> = (0..header.points_total)
        .filter(|i| !points.iter().any(|p| p.index == *i))
        .collect();
    if !missing.is_empty() || points.len() != header.points_total {
        return Err(CliError::Input(format!(
            "the merged shards miss points {missing:?} of {}: run the missing shards and merge again",
            header.points_total
        )));
    }
    let out = args
        .out
        .clone()
        .ok_or_else(|| CliError::Input("--merge needs --out DIR for the combined study".into()))?;
    let out = OutputDir::validate(out)?;
    out.refuse_reuse(args.force, STUDY_OUTPUTS, false)?;
    finish(
        StudyFile {
            header,
            shard: None,
            points,
            analysis: None,
        },
        &out,
        args.quiet,
    )
}

/// Runs one point until the time budget is spent, returning the first run's values and the median time.
fn measure(job: &Job, probe: &Probe, base_dir: &Path, concurrent: bool) -> Result<Point, CliError> {
    let mut times = Vec::new();
    let mut first = None;
    let mut total = 0.0;
    while times.len() < MAX_RUNS && (times.is_empty() || total < TIME_BUDGET) {
        let start = Instant::now();
        let r = run_once(job, probe, base_dir)?;
        let elapsed = start.elapsed().as_secs_f64();
        total += elapsed;
        times.push(elapsed);
        first.get_or_insert(r);
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    let (value, time, dofs, newton) = first.expect("at least one run");
    Ok(Point {
        index: job.index,
        variant: job.variant.clone(),
        level: job.level,
        cells: job.cells,
        h: job.h,
        dt: job.dt,
        dofs,
        value,
        probe_vertex: job.probe_vertex,
        time,
        wall_time: median,
        runs: n,
        concurrent,
        newton_iterations: newton,
    })
}

/// Builds the point's scene and runs it: `(probe value, end time, DOFs, Newton iterations)`.
fn run_once(
    job: &Job,
    probe: &Probe,
    base_dir: &Path,
) -> Result<(Vec<f64>, f64, usize, u64), CliError> {
    let mut scene = Scene::from_str(&job.text, &job.name, base_dir).map_err(CliError::input)?;
    // the unknowns: 3 per vertex, plus one per edge director of a midedge shell
    let dofs = scene.describe().dofs;
    let mut state = scene.initial_state();
    let fail = |m: String| CliError::Failed(format!("{}: {m}", job.name));
    let newton = if let Some(params) = scene.static_params() {
        let r = solve_static(scene.model_mut(), &mut state, &params)
            .map_err(|e| fail(format!("static solve: {e}")))?;
        if !r.converged {
            return Err(fail(format!(
                "the static solve did not converge (relative residual {:.3e} after {} Newton iterations)",
                r.residual, r.newton_iterations
            )));
        }
        r.newton_iterations as u64
    } else {
        let mut integrator = scene
            .integrator()
            .ok_or_else(|| fail("the dynamic solve has no integrator".into()))?;
        let dt = scene
            .solve()
            .dt
            .ok_or_else(|| fail("no time step".into()))?;
        let mut newton = 0;
        for step in 1..=scene.solve().steps {
            let r = integrator
                .step(scene.model_mut(), &mut state, dt)
                .map_err(|e| fail(format!("step {step}: {e}")))?;
            if !r.converged {
                return Err(fail(format!(
                    "step {step} did not converge (relative residual {:.3e})",
                    r.residual
                )));
            }
            newton += r.newton_iterations as u64;
        }
        newton
    };
    let rest = scene.mesh().positions();
    let value = match probe {
        Probe::Vertex { .. } => {
            let i = job.probe_vertex.expect("checked");
            let u = state.x[i] - rest[i];
            vec![u.x, u.y, u.z]
        }
        Probe::Field => {
            let reference = job.field_reference.as_ref().expect("checked");
            let sum: f64 = state
                .x
                .iter()
                .zip(rest)
                .zip(reference)
                .map(|((x, x0), u)| (x - x0 - u).norm_squared())
                .sum();
            vec![(sum / reference.len().max(1) as f64).sqrt()]
        }
        Probe::MaxDisplacement => vec![
            state
                .x
                .iter()
                .zip(rest)
                .map(|(x, x0)| (x - x0).norm())
                .fold(0.0, f64::max),
        ],
        Probe::Energy { term } => {
            let e = scene
                .model_mut()
                .energies(&state)
                .map_err(|e| fail(e.to_string()))?;
            vec![match term {
                None => e.elastic + e.gravity,
                Some(name) => e
                    .terms
                    .iter()
                    .filter(|t| t.name == name.as_str())
                    .map(|t| t.energy)
                    .sum(),
            }]
        }
    };
    Ok((value, state.t, dofs, newton))
}

/// Checks the probe against a built point: a vertex probe's point inside the mesh's bounding box (its
/// nearest vertex is returned), an energy term present.
fn check_probe(probe: &Probe, scene: &mut Scene, name: &str) -> Result<Option<usize>, CliError> {
    match probe {
        Probe::Vertex { point } => {
            let rest = scene.mesh().positions();
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            for p in rest {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
            let tol = 1e-9 * diag.max(1.0);
            if (0..3).any(|k| point[k] < lo[k] - tol || point[k] > hi[k] + tol) {
                return Err(CliError::Input(format!(
                    "{name}: the probe point {point:?} is outside the mesh (bounding box {lo:?} to \
                     {hi:?}): give a material point on the mesh"
                )));
            }
            let target = nalgebra::Vector3::from(*point);
            let best = rest
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - target).norm().total_cmp(&(b.1 - target).norm()))
                .map(|(i, _)| i);
            Ok(best)
        }
        Probe::Energy { term: Some(term) } => {
            let terms: Vec<String> = scene.describe().terms.into_iter().map(|t| t.name).collect();
            if !terms.iter().any(|t| t == term) {
                return Err(CliError::Input(format!(
                    "{name}: --probe energy:{term} names no term of the scene; its terms are {}",
                    terms.join(", ")
                )));
            }
            Ok(None)
        }
        _ => Ok(None),
    }
}

/// The reference displacement at every vertex's rest position.
fn field_at_vertices(
    field: &ReferenceField,
    scene: &Scene,
    name: &str,
) -> Result<Vec<nalgebra::Vector3<f64>>, CliError> {
    scene
        .mesh()
        .positions()
        .iter()
        .enumerate()
        .map(|(i, x)| {
            field.at(x).ok_or_else(|| {
                CliError::Input(format!(
                    "{name}: vertex {i} at {:?} is outside the reference mesh (farther than {:.1e} m): \
                     the reference must cover the scene's mesh",
                    [x.x, x.y, x.z],
                    field.tolerance
                ))
            })
        })
        .collect()
}

fn unreachable_shape<T>() -> Result<T, CliError> {
    Err(CliError::Input(
        "`variant` must be an array of tables (write each as [[variant]])".into(),
    ))
}

fn number(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// `K/N` with `K < N`.
fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || {
        CliError::Input(format!(
            "--shard {s:?}: give K/N with 0 <= K < N, e.g. --shard 0/4 (shard K runs points i with \
             i mod N = K)"
        ))
    };
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// What a study writes: a directory holding any of them holds another study, refused without `--force`.
const STUDY_OUTPUTS: &[&str] = &["study.json", "study.csv", "study.svg"];

/// `drape-out/<scene stem>-converge`.
fn default_out(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("drape-out").join(format!("{stem}-converge"))
}

/// The grid table, if the mesh is a grid.
fn grid(t: &Table) -> Option<&Table> {
    t.get("mesh")?.as_table()?.get("grid")?.as_table()
}

fn grid_mut(t: &mut Table) -> Option<&mut Table> {
    t.get_mut("mesh")?
        .as_table_mut()?
        .get_mut("grid")?
        .as_table_mut()
}

/// The grid's `cells`.
fn grid_cells(t: &Table) -> Option<[usize; 2]> {
    let a = grid(t)?.get("cells")?.as_array()?;
    let c: Vec<usize> = a
        .iter()
        .filter_map(|v| v.as_integer().and_then(|i| usize::try_from(i).ok()))
        .collect();
    (c.len() == 2 && a.len() == 2 && c[0] > 0).then(|| [c[0], c[1]])
}

/// `size[0] / cells[0]` (m) of a grid mesh.
fn grid_h(t: &Table) -> Option<f64> {
    let cells = grid_cells(t)?;
    let size = number(grid(t)?.get("size")?.as_array()?.first()?)?;
    Some(size / cells[0] as f64)
}

/// Refine level `n`: cells `[a, b]` become `[n, n b / a]`, which must be an integer, so the aspect ratio
/// of the cells is kept and doubling `n` keeps every grid point.
fn set_cells(t: &mut Table, n: usize) -> Result<[usize; 2], CliError> {
    let [a, b] = grid_cells(t).ok_or_else(|| {
        CliError::Input("--refine needs a `[mesh] grid` with `cells` (in every variant)".into())
    })?;
    if (n * b) % a != 0 {
        return Err(CliError::Input(format!(
            "--refine {n}: the scene's cells [{a}, {b}] scale to [{n}, {n} x {b} / {a}], which is not an \
             integer: give levels that are multiples of {}",
            a / gcd(a, b)
        )));
    }
    let cells = [n, n * b / a];
    let g = grid_mut(t).expect("checked");
    g.insert(
        "cells".into(),
        Value::Array(cells.iter().map(|&c| Value::Integer(c as i64)).collect()),
    );
    Ok(cells)
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The simulated duration of a dynamic scene, made explicit: `steps = N` becomes `duration = N dt` so
/// that every dt of the study ends at the same time.
fn duration_of(t: &mut Table) -> Option<f64> {
    let solve = t.get_mut("solve")?.as_table_mut()?;
    if let Some(d) = solve.get("duration").and_then(number) {
        return Some(d);
    }
    let dt = solve.get("dt").and_then(number)?;
    let steps = solve.get("steps")?.as_integer()?;
    let d = dt * steps as f64;
    solve.remove("steps");
    solve.insert("duration".into(), Value::Float(d));
    Some(d)
}

fn set_dt(t: &mut Table, dt: f64) {
    if let Some(solve) = t.get_mut("solve").and_then(Value::as_table_mut) {
        solve.insert("dt".into(), Value::Float(dt));
    }
}

/// Merges `over` into `base`: tables merge key by key, recursively; anything else replaces.
fn merge_tables(base: &mut Table, over: &Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge_tables(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}
