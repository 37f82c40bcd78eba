//! Convergence studies: error against h (or dt) and against wall time (docs/converge.md).
//!
//! A study is a sequence of refinement levels (grid cells [`ConvergeSpec::refine`], time steps
//! [`ConvergeSpec::dt`], or both paired level by level) for each `[[variant]]` of the scene. Each point
//! is the scene's TOML with the level's `cells` / `dt` and the variant's tables merged in, loaded
//! through drape-scene and run in-process through drape-integrate exactly as `drape run` would (static
//! solve or time loop), without writing frames. The probe is read at the end; [`analyse`] turns the
//! values into errors against an analytic value, a reference file or the (Richardson-extrapolated)
//! finest run, and observed orders.
//!
//! **Validated before anything runs.** [`plan`] builds every point's scene once, so a bad spec, a scene
//! without a grid under `refine`, a dt that does not divide the duration, a probe outside the mesh or a
//! missing reference is a [`StudyError::Input`] before the first solve.
//!
//! **Honest timing.** A point's wall time is the median over repeated runs (scene build + solve),
//! repeated until [`ConvergeSpec::time_budget`] of total time or [`ConvergeSpec::max_runs`] runs; the
//! count is in every output. `jobs > 1` runs points in parallel only when asked, and marks those times
//! as concurrent.
//!
//! **Job arrays.** A [`Shard`] runs the points with `index % n == k` and returns a partial study;
//! [`merge`] checks that partial studies belong to one study and cover it exactly once, and analyses the
//! whole, with the same errors bit for bit as an unsharded run (the values round-trip through JSON
//! exactly: [`crate::json`]).
//!
//! ```no_run
//! # mod drape { pub use drape_study as study; }
//! use drape::study::{SceneSource, converge::{self, ConvergeSpec, Probe}};
//!
//! let scene = SceneSource::from_file("docs/scenes/membrane_static.toml")?;
//! let spec = ConvergeSpec {
//!     refine: vec![4, 8, 16],
//!     probe: Some(Probe::MaxDisplacement),
//!     ..ConvergeSpec::default()
//! };
//! let study = converge::run(&spec, &scene, &())?;
//! for row in study.rows() {
//!     println!("{} {:?} {:?} {:?}", row.variant, row.h, row.error, row.order);
//! }
//! # Ok::<(), drape::study::StudyError>(())
//! ```

mod reference;
mod report;
mod study;

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use drape_integrate::solve_static;
use drape_scene::{Scene, SolveKind};
use toml::{Table, Value};

use crate::{Progress, SceneSource, StudyError};
pub use reference::ReferenceField;
pub use report::{ConvergeStudy, StudyRow};
pub use study::{
    Header, Point, Probe, Reference, Refines, Row, VariantAnalysis, analyse, step_size,
};

/// What the errors are measured against, as asked for (a [`Reference`] is what was found).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ReferenceChoice {
    /// Each variant's finest run, Richardson-extrapolated from its three finest runs when they allow it.
    #[default]
    Finest,
    /// The scene's `[reference] value`.
    Analytic,
    /// A reference solution file: an ASCII VTU with a `displacement` point field ([`ReferenceField`]).
    File(PathBuf),
}

impl ReferenceChoice {
    /// `finest`, `analytic`, or else a file path (as `drape converge --reference` reads it).
    pub fn parse(s: &str) -> ReferenceChoice {
        match s {
            "finest" => ReferenceChoice::Finest,
            "analytic" => ReferenceChoice::Analytic,
            file => ReferenceChoice::File(PathBuf::from(file)),
        }
    }
}

/// Shard `k` of `n` of a study: the points with `index % n == k`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    /// `K/N` with `0 <= K < N`.
    ///
    /// # Errors
    /// [`StudyError::Input`] naming the form to use.
    pub fn parse(s: &str) -> Result<Shard, StudyError> {
        let bad = || {
            StudyError::Input(format!(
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
        Ok(Shard { k, n })
    }

    fn holds(self, index: usize) -> bool {
        index % self.n == self.k
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// A convergence study, as asked for. `Default` refines nothing: set `refine` and/or `dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvergeSpec {
    /// Grid refinement levels: cells along x. The scene's `[mesh] grid` `cells = [a, b]` becomes
    /// `[n, n b / a]` at level `n` (an integer, or [`StudyError::Input`]); `h = size[0] / n` (m). Sorted
    /// ascending, duplicates dropped.
    pub refine: Vec<usize>,
    /// Time steps (s), sorted descending. The simulated duration is kept (`steps = N` becomes
    /// `duration = N dt`), and each dt must divide it. With `refine` too, paired level by level.
    pub dt: Vec<f64>,
    /// The measured quantity; `None` takes the scene's `[reference] probe`.
    pub probe: Option<Probe>,
    /// What errors are measured against.
    pub reference: ReferenceChoice,
    /// Points run in parallel (>= 1). With more than one, their times are marked concurrent.
    pub jobs: usize,
    /// Run only one shard of the study (the result is partial: no analysis).
    pub shard: Option<Shard>,
    /// A point is repeated until its runs total this many seconds ... (default 1 s)
    pub time_budget: f64,
    /// ... or this many runs (default 5), at least once; the wall time is their median.
    pub max_runs: usize,
}

impl Default for ConvergeSpec {
    fn default() -> ConvergeSpec {
        ConvergeSpec {
            refine: Vec::new(),
            dt: Vec::new(),
            probe: None,
            reference: ReferenceChoice::Finest,
            jobs: 1,
            shard: None,
            time_budget: 1.0,
            max_runs: 5,
        }
    }
}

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

/// A validated study: every point's scene built once, nothing run yet.
pub struct Plan {
    header: Header,
    jobs: Vec<Job>,
    base_dir: PathBuf,
    shard: Option<Shard>,
    threads: usize,
    time_budget: f64,
    max_runs: usize,
}

/// Validates `spec` against `scene` and builds every point ([`plan`]), runs them ([`Plan::run`]) and,
/// for a whole study, analyses them.
///
/// # Errors
/// [`StudyError::Input`] for a bad spec, scene, probe or reference, before anything is run;
/// [`StudyError::Failed`] when a point's solve fails.
pub fn run(
    spec: &ConvergeSpec,
    scene: &SceneSource,
    progress: &dyn Progress,
) -> Result<ConvergeStudy, StudyError> {
    plan(spec, scene, progress)?.run(progress)
}

/// Validates `spec` against `scene` and builds every point's scene once. Warnings (a vertex probe that
/// is not a grid point at some level) go to `progress`.
///
/// # Errors
/// [`StudyError::Input`] naming what is wrong and how to fix it.
pub fn plan(
    spec: &ConvergeSpec,
    scene: &SceneSource,
    progress: &dyn Progress,
) -> Result<Plan, StudyError> {
    if spec.jobs == 0 {
        return Err(StudyError::Input(
            "--jobs 0 runs nothing: give --jobs 1 or more".into(),
        ));
    }
    if !(spec.time_budget.is_finite() && spec.time_budget >= 0.0) || spec.max_runs == 0 {
        return Err(StudyError::Input(format!(
            "time budget {} s and at most {} runs: give a finite budget >= 0 s and max_runs >= 1",
            spec.time_budget, spec.max_runs
        )));
    }
    let scene_name = scene.name.as_str();
    // The scene as drape run sees it: errors point at FILE:LINE:COL.
    let base_scene = scene.build()?;
    let mut table: Table = scene
        .text
        .parse()
        .map_err(|e| StudyError::Input(format!("{scene_name}: {e}")))?;
    let base_dir = scene.base_dir.clone();

    // Refinement sequence.
    let mut refine = spec.refine.clone();
    refine.sort_unstable();
    refine.dedup();
    if refine.contains(&0) {
        return Err(StudyError::Input(
            "--refine 0: levels are cell counts >= 1".into(),
        ));
    }
    let mut dts = spec.dt.clone();
    if let Some(bad) = dts.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(StudyError::Input(format!(
            "--dt {bad}: time steps are finite numbers > 0 (s)"
        )));
    }
    dts.sort_by(|a, b| b.total_cmp(a));
    dts.dedup();
    let refines = match (refine.is_empty(), dts.is_empty()) {
        (true, true) => {
            return Err(StudyError::Input(
                "nothing to refine: give --refine 8,16,32 (grid cells) and/or --dt 1e-2,5e-3 (s)"
                    .into(),
            ));
        }
        (false, true) => Refines::Mesh,
        (true, false) => Refines::Time,
        (false, false) => {
            if refine.len() != dts.len() {
                return Err(StudyError::Input(format!(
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
        return Err(StudyError::Input(format!(
            "--dt refines the time step, and {scene_name} is a static solve: drop --dt"
        )));
    }
    if refines != Refines::Time && grid_cells(&table).is_none() {
        return Err(StudyError::Input(format!(
            "--refine scales the grid's cells, and {scene_name} has no `[mesh] grid` with `cells`: use a \
             grid mesh or refine only --dt"
        )));
    }

    // Reference and probe.
    let declared = table
        .remove("reference")
        .and_then(|v| v.as_table().cloned());
    let probe = match &spec.probe {
        Some(p) => p.clone(),
        None => {
            let text = declared
                .as_ref()
                .and_then(|r| r.get("probe"))
                .and_then(Value::as_str)
                .ok_or_else(|| {
                    StudyError::Input(format!(
                        "no probe: give --probe (vertex:X,Y,Z, energy, energy:TERM or max-displacement) \
                         or `[reference] probe` in {scene_name}"
                    ))
                })?;
            Probe::parse(text)?
        }
    };
    let mut reference_field = None;
    let reference = match &spec.reference {
        ReferenceChoice::Finest => {
            if levels < 2 {
                return Err(StudyError::Input(
                    "--reference finest needs at least two levels: give more --refine or --dt values"
                        .into(),
                ));
            }
            Reference::Finest
        }
        ReferenceChoice::Analytic => {
            let value = declared
                .as_ref()
                .and_then(|r| r.get("value"))
                .ok_or_else(|| {
                    StudyError::Input(format!(
                        "--reference analytic needs `[reference] value` in {scene_name}: add it, or use \
                         --reference finest"
                    ))
                })?;
            let value: Vec<f64> = match value {
                Value::Array(a) => a.iter().filter_map(number).collect(),
                v => number(v).into_iter().collect(),
            };
            if value.len() != probe.components() {
                return Err(StudyError::Input(format!(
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
        ReferenceChoice::File(path) => {
            let file = path.display().to_string();
            if !path.is_file() {
                return Err(StudyError::Input(format!(
                    "--reference {file:?}: give analytic, finest, or an existing file (a VTU with a \
                     `displacement` point field)"
                )));
            }
            let field = ReferenceField::read(path)?;
            let value = match &probe {
                Probe::Vertex { point } => {
                    let u = field.at(&nalgebra::Vector3::from(*point)).ok_or_else(|| {
                        StudyError::Input(format!(
                            "--probe {}: the point is outside the reference mesh of {file}",
                            probe.describe()
                        ))
                    })?;
                    vec![u.x, u.y, u.z]
                }
                Probe::MaxDisplacement => vec![field.max_displacement()],
                Probe::Field => vec![0.0],
                Probe::Energy { .. } => {
                    return Err(StudyError::Input(format!(
                        "--probe {} has no value in a reference file, which holds displacements: \
                         use a vertex, max-displacement or field probe",
                        probe.describe()
                    )));
                }
            };
            reference_field = Some(field);
            Reference::File { path: file, value }
        }
    };
    if probe == Probe::Field && reference_field.is_none() {
        return Err(StudyError::Input(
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
        Some(_) => {
            return Err(StudyError::Input(
                "`variant` must be an array of tables (write each as [[variant]])".into(),
            ));
        }
    };
    let mut names: Vec<&str> = variants.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    if names.windows(2).any(|w| w[0] == w[1]) {
        return Err(StudyError::Input(format!(
            "{scene_name}: two [[variant]] entries share a name: give each its own"
        )));
    }

    // Every point, validated and built once.
    let mut jobs = Vec::new();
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
                "{scene_name} (variant {variant:?}, level {level}{}{})",
                cells.map_or_else(String::new, |[a, b]| format!(", cells {a}x{b}")),
                dt.map_or_else(String::new, |d| format!(", dt {d}"))
            );
            let text = toml::to_string(&t).map_err(StudyError::failed)?;
            let mut scene = Scene::from_str(&text, &name, &base_dir).map_err(StudyError::input)?;
            if let (Some(duration), Some(dt)) = (duration, scene.solve().dt) {
                let planned = dt * scene.solve().steps as f64;
                if (planned - duration).abs() > 1e-9 * duration.max(dt) {
                    return Err(StudyError::Input(format!(
                        "{name}: dt {dt} does not divide the duration {duration} s (the runs would end at \
                         {planned} s): choose time steps that divide it"
                    )));
                }
            }
            let probe_vertex = check_probe(&probe, &mut scene, &name)?;
            if let (Some(i), Probe::Vertex { point }) = (probe_vertex, &probe) {
                let offset = (scene.mesh().positions()[i] - nalgebra::Vector3::from(*point)).norm();
                let h = grid_h(&t).unwrap_or(1.0);
                if offset > 1e-6 * h {
                    progress.warn(&format!(
                        "{name}: the probe point is {offset:.3e} m from its nearest vertex {i}; choose a \
                         point that is a vertex at every level, or the error includes the offset"
                    ));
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
        scene: scene_name.to_string(),
        probe,
        reference,
        refines,
        refine,
        dt: dts,
        variants: variants.iter().map(|(n, _)| n.clone()).collect(),
        points_total: jobs.len(),
    };
    Ok(Plan {
        header,
        jobs,
        base_dir,
        shard: spec.shard,
        threads: spec.jobs,
        time_budget: spec.time_budget,
        max_runs: spec.max_runs,
    })
}

impl Plan {
    /// What defines the study (identical in every shard of it).
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The number of points this plan runs (all of them, or its shard's).
    pub fn points_to_run(&self) -> usize {
        self.mine().count()
    }

    fn mine(&self) -> impl Iterator<Item = &Job> {
        self.jobs
            .iter()
            .filter(|j| self.shard.is_none_or(|s| s.holds(j.index)))
    }

    /// Runs the plan's points (in parallel with `jobs > 1`) and, unless it is a shard, analyses them.
    ///
    /// # Errors
    /// [`StudyError::Failed`] naming the point whose solve failed; the first failure stops the study.
    pub fn run(&self, progress: &dyn Progress) -> Result<ConvergeStudy, StudyError> {
        let mine: Vec<&Job> = self.mine().collect();
        let concurrent = self.threads > 1 && mine.len() > 1;
        progress.start(mine.len() as u64);
        let results: Mutex<Vec<Option<Result<Point, StudyError>>>> =
            Mutex::new((0..mine.len()).map(|_| None).collect());
        let next = AtomicUsize::new(0);
        let work = || {
            loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = mine.get(k) else { break };
                if progress.cancelled() {
                    results.lock().expect("no panics while locked")[k] =
                        Some(Err(StudyError::Failed(format!(
                            "the study was cancelled before point {}",
                            job.name
                        ))));
                    next.store(mine.len(), Ordering::Relaxed);
                    break;
                }
                let r = self.measure(job, concurrent, progress);
                progress.advance();
                progress.message(&job.name);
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
                for _ in 0..self.threads.min(mine.len()) {
                    s.spawn(work);
                }
            });
        } else {
            work();
        }
        progress.finish();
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
            return Err(StudyError::Failed(
                "the study stopped before its last point".into(),
            ));
        }
        let mut study = ConvergeStudy {
            header: self.header.clone(),
            shard: self.shard.map(|s| s.to_string()),
            points,
            analysis: None,
        };
        if study.shard.is_none() {
            study.analyse();
        }
        Ok(study)
    }

    /// Runs one point until the time budget is spent, returning the first run's values and the median
    /// time.
    /// A cancelled study ([`Progress::cancelled`]) repeats no further run of the point.
    fn measure(
        &self,
        job: &Job,
        concurrent: bool,
        progress: &dyn Progress,
    ) -> Result<Point, StudyError> {
        let mut times = Vec::new();
        let mut first = None;
        let mut total = 0.0;
        while times.len() < self.max_runs
            && (times.is_empty() || (total < self.time_budget && !progress.cancelled()))
        {
            let start = Instant::now();
            let r = run_once(job, &self.header.probe, &self.base_dir)?;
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
}

/// Combines partial studies (shards) into the whole study and analyses it. Each part comes with a label
/// for messages (the file it was read from).
///
/// # Errors
/// [`StudyError::Input`] when the parts belong to different studies (their headers differ), a point
/// appears twice, or points are missing.
pub fn merge(parts: Vec<(String, ConvergeStudy)>) -> Result<ConvergeStudy, StudyError> {
    let mut header: Option<(String, Header)> = None;
    let mut points: Vec<Point> = Vec::new();
    for (label, part) in parts {
        match &header {
            None => header = Some((label.clone(), part.header)),
            Some((_, h)) if *h == part.header => {}
            Some((first, _)) => {
                return Err(StudyError::Input(format!(
                    "{label} belongs to another study (its scene, probe, reference, levels or variants \
                     differ from {first}): merge shards of one study only"
                )));
            }
        }
        for p in part.points {
            if points.iter().any(|q| q.index == p.index) {
                return Err(StudyError::Input(format!(
                    "point {} appears twice ({label}): give each shard's directory once",
                    p.index
                )));
            }
            points.push(p);
        }
    }
    let (_, header) =
        header.ok_or_else(|| StudyError::Input("--merge needs directories".into()))?;
    let missing: Vec<usize> = (0..header.points_total)
        .filter(|i| !points.iter().any(|p| p.index == *i))
        .collect();
    if !missing.is_empty() || points.len() != header.points_total {
        return Err(StudyError::Input(format!(
            "the merged shards miss points {missing:?} of {}: run the missing shards and merge again",
            header.points_total
        )));
    }
    let mut study = ConvergeStudy {
        header,
        shard: None,
        points,
        analysis: None,
    };
    study.analyse();
    Ok(study)
}

/// Builds the point's scene and runs it: `(probe value, end time, DOFs, Newton iterations)`.
fn run_once(
    job: &Job,
    probe: &Probe,
    base_dir: &Path,
) -> Result<(Vec<f64>, f64, usize, u64), StudyError> {
    let mut scene = Scene::from_str(&job.text, &job.name, base_dir).map_err(StudyError::input)?;
    // the unknowns: 3 per vertex, plus one per edge director of a midedge shell
    let dofs = scene.describe().dofs;
    let mut state = scene.initial_state();
    let fail = |m: String| StudyError::Failed(format!("{}: {m}", job.name));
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
fn check_probe(probe: &Probe, scene: &mut Scene, name: &str) -> Result<Option<usize>, StudyError> {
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
                return Err(StudyError::Input(format!(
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
                return Err(StudyError::Input(format!(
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
) -> Result<Vec<nalgebra::Vector3<f64>>, StudyError> {
    scene
        .mesh()
        .positions()
        .iter()
        .enumerate()
        .map(|(i, x)| {
            field.at(x).ok_or_else(|| {
                StudyError::Input(format!(
                    "{name}: vertex {i} at {:?} is outside the reference mesh (farther than {:.1e} m): \
                     the reference must cover the scene's mesh",
                    [x.x, x.y, x.z],
                    field.tolerance
                ))
            })
        })
        .collect()
}

fn number(v: &Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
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
fn set_cells(t: &mut Table, n: usize) -> Result<[usize; 2], StudyError> {
    let [a, b] = grid_cells(t).ok_or_else(|| {
        StudyError::Input("--refine needs a `[mesh] grid` with `cells` (in every variant)".into())
    })?;
    if (n * b) % a != 0 {
        return Err(StudyError::Input(format!(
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
