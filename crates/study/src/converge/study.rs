//! The study's data: probes, references, the measured points and the analysis that turns them into
//! errors and observed orders. Everything here is plain data and arithmetic, serialised to study.json so
//! that [`super::merge`] recomputes exactly the numbers an unsharded run computes.

use serde::{Deserialize, Serialize};

use crate::StudyError;

/// The quantity a study measures at the end of each run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Probe {
    /// The displacement `x - X` (m, 3 components) of the vertex nearest the material point `point`.
    Vertex { point: [f64; 3] },
    /// The potential energy (J): elastic terms plus gravity's `-sum m g.x`, or one named term.
    Energy { term: Option<String> },
    /// `max_i |x_i - X_i|` (m).
    MaxDisplacement,
    /// The RMS over the mesh's vertices of `|u_i - u_ref(X_i)|` (m), `u_ref` the reference file's
    /// displacement interpolated linearly at each vertex's material point. Its value is already the
    /// error; the reference value is 0.
    Field,
}

impl Probe {
    /// Parses `vertex:X,Y,Z`, `energy`, `energy:TERM` or `max-displacement`.
    pub fn parse(s: &str) -> Result<Probe, StudyError> {
        let bad = |why: &str| {
            StudyError::Input(format!(
                "--probe {s:?}: {why}; give vertex:X,Y,Z (a material point, m), energy, energy:TERM, \
                 max-displacement or field"
            ))
        };
        let s = s.trim();
        if let Some(rest) = s.strip_prefix("vertex:") {
            let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
            if parts.len() != 3 {
                return Err(bad("a vertex probe takes three coordinates"));
            }
            let mut point = [0.0; 3];
            for (p, text) in point.iter_mut().zip(&parts) {
                *p = text
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(&format!("{text:?} is not a finite number")))?;
            }
            Ok(Probe::Vertex { point })
        } else if s == "energy" {
            Ok(Probe::Energy { term: None })
        } else if let Some(term) = s.strip_prefix("energy:") {
            if term.is_empty() {
                return Err(bad("name the term after `energy:`"));
            }
            Ok(Probe::Energy {
                term: Some(term.to_string()),
            })
        } else if s == "max-displacement" {
            Ok(Probe::MaxDisplacement)
        } else if s == "field" {
            Ok(Probe::Field)
        } else {
            Err(bad("unknown probe"))
        }
    }

    /// The number of components of the measured value.
    pub fn components(&self) -> usize {
        match self {
            Probe::Vertex { .. } => 3,
            _ => 1,
        }
    }

    /// `vertex:1,0.5,0` and so on, for tables.
    pub fn describe(&self) -> String {
        match self {
            Probe::Vertex { point: [x, y, z] } => format!("vertex:{x},{y},{z}"),
            Probe::Energy { term: None } => "energy".into(),
            Probe::Energy { term: Some(t) } => format!("energy:{t}"),
            Probe::MaxDisplacement => "max-displacement".into(),
            Probe::Field => "field".into(),
        }
    }
}

impl std::str::FromStr for Probe {
    type Err = StudyError;

    /// [`Probe::parse`].
    fn from_str(s: &str) -> Result<Probe, StudyError> {
        Probe::parse(s)
    }
}

/// What the errors are measured against.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Reference {
    /// `[reference] value` of the scene.
    Analytic { value: Vec<f64> },
    /// Each variant's finest run, Richardson-extrapolated from its three finest runs when they allow it.
    Finest,
    /// A reference solution file (`--reference FILE`), its displacement read at the probe (`value`;
    /// `[0]` for the field probe, whose value is already the difference).
    File { path: String, value: Vec<f64> },
}

/// Which parameter a study refines: the mesh (grid cells), the time step, or both together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Refines {
    Mesh,
    Time,
    Both,
}

/// Everything that defines a study; identical in every shard of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub drape_version: String,
    /// The scene file as given on the command line.
    pub scene: String,
    pub probe: Probe,
    pub reference: Reference,
    pub refines: Refines,
    /// Refinement levels (grid cells along x), ascending; empty when only dt is refined.
    pub refine: Vec<usize>,
    /// Time steps (s), descending; empty when only the mesh is refined.
    pub dt: Vec<f64>,
    /// Variant names in scene order (`["scene"]` when the scene lists none).
    pub variants: Vec<String>,
    /// Points in the whole study (variants x levels).
    pub points_total: usize,
}

/// One measured point: one variant at one refinement level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Position in the whole study (variant-major); shard K of N runs the points with index % N == K.
    pub index: usize,
    pub variant: String,
    /// Step along the refinement sequence, 0 = coarsest.
    pub level: usize,
    /// Grid cells, when the mesh is refined.
    pub cells: Option<[usize; 2]>,
    /// Mesh size `size[0] / cells[0]` (m), when the mesh is a grid.
    pub h: Option<f64>,
    /// Time step (s), for dynamic scenes.
    pub dt: Option<f64>,
    pub dofs: usize,
    /// The probe's value at the end of the run.
    pub value: Vec<f64>,
    /// The probed vertex (vertex probes).
    pub probe_vertex: Option<usize>,
    /// Simulated time at the end (s).
    pub time: f64,
    /// Median wall time of the runs (s): scene build plus solve or time loop.
    pub wall_time: f64,
    /// Number of timed runs behind the median.
    pub runs: usize,
    /// True when the point ran alongside others (`--jobs` > 1): its time is not that of an idle machine.
    pub concurrent: bool,
    /// Newton iterations of the run (summed over steps or load steps; 0 for explicit integrators).
    pub newton_iterations: u64,
}

/// A point's error and observed order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub index: usize,
    /// `|value - reference|` (Euclidean norm over components); `None` for the finest run when it is
    /// itself the reference.
    pub error: Option<f64>,
    /// `ln(e_prev / e) / ln(s_prev / s)` against the previous level, `s` = h (or dt when only dt is
    /// refined).
    pub order: Option<f64>,
}

/// One variant's reference and rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantAnalysis {
    pub variant: String,
    /// `analytic`, `richardson` or `finest`.
    pub reference_kind: String,
    pub reference: Vec<f64>,
    /// The order Richardson extrapolation estimated from the three finest runs.
    pub richardson_order: Option<f64>,
    pub rows: Vec<Row>,
}

/// The refinement parameter of a point: h for mesh (or both), dt for time.
pub fn step_size(refines: Refines, p: &Point) -> Option<f64> {
    match refines {
        Refines::Mesh | Refines::Both => p.h,
        Refines::Time => p.dt,
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Errors and orders of every variant. `points` must hold the whole study.
///
/// Against `finest`, with three or more levels whose step ratio is constant (`s1/s2 = s2/s3` to 1e-6),
/// the reference is the Richardson extrapolation of the three finest values `q1, q2, q3`:
/// `p = ln(|q1 - q2| / |q2 - q3|) / ln r`, `q* = q3 + (q3 - q2) / (r^p - 1)`, `r = s2 / s3`. If the
/// differences vanish or `p <= 0` (no asymptotic convergence), or with fewer levels, the finest value
/// itself is the reference and its row has no error.
pub fn analyse(header: &Header, points: &[Point]) -> Vec<VariantAnalysis> {
    let mut out = Vec::new();
    for variant in &header.variants {
        let mut pts: Vec<&Point> = points.iter().filter(|p| &p.variant == variant).collect();
        pts.sort_by_key(|p| p.level);
        let sizes: Vec<Option<f64>> = pts.iter().map(|p| step_size(header.refines, p)).collect();
        let (kind, reference, richardson_order) = match &header.reference {
            Reference::Analytic { value } => ("analytic", value.clone(), None),
            Reference::File { value, .. } => ("file", value.clone(), None),
            Reference::Finest => {
                let n = pts.len();
                let finest = pts.last().map(|p| p.value.clone()).unwrap_or_default();
                let mut chosen = ("finest", finest, None);
                if n >= 3
                    && let (Some(s1), Some(s2), Some(s3)) =
                        (sizes[n - 3], sizes[n - 2], sizes[n - 1])
                {
                    let (q1, q2, q3) = (&pts[n - 3].value, &pts[n - 2].value, &pts[n - 1].value);
                    let (r1, r2) = (s1 / s2, s2 / s3);
                    let (d1, d2) = (distance(q1, q2), distance(q2, q3));
                    if ((r1 / r2) - 1.0).abs() < 1e-6 && r2 > 1.0 && d1 > 0.0 && d2 > 0.0 {
                        let p = (d1 / d2).ln() / r2.ln();
                        if p.is_finite() && p > 0.0 {
                            let f = r2.powf(p) - 1.0;
                            let star = q3.iter().zip(q2).map(|(a, b)| a + (a - b) / f).collect();
                            chosen = ("richardson", star, Some(p));
                        }
                    }
                }
                chosen
            }
        };
        let finest_is_reference = kind == "finest";
        let mut rows: Vec<Row> = Vec::with_capacity(pts.len());
        for (k, p) in pts.iter().enumerate() {
            let error = if finest_is_reference && k + 1 == pts.len() {
                None
            } else {
                Some(distance(&p.value, &reference))
            };
            let order = match (k.checked_sub(1), error) {
                (Some(j), Some(e)) => match (rows[j].error, sizes[j], sizes[k]) {
                    (Some(ep), Some(sp), Some(s)) if e > 0.0 && ep > 0.0 && sp != s => {
                        Some((ep / e).ln() / (sp / s).ln())
                    }
                    _ => None,
                },
                _ => None,
            };
            rows.push(Row {
                index: p.index,
                error,
                order,
            });
        }
        out.push(VariantAnalysis {
            variant: variant.clone(),
            reference_kind: kind.into(),
            reference,
            richardson_order,
            rows,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(reference: Reference) -> Header {
        Header {
            drape_version: "t".into(),
            scene: "s".into(),
            probe: Probe::MaxDisplacement,
            reference,
            refines: Refines::Time,
            refine: vec![],
            dt: vec![0.4, 0.2, 0.1, 0.05],
            variants: vec!["a".into()],
            points_total: 4,
        }
    }

    fn point(level: usize, dt: f64, value: f64) -> Point {
        Point {
            index: level,
            variant: "a".into(),
            level,
            cells: None,
            h: None,
            dt: Some(dt),
            dofs: 3,
            value: vec![value],
            probe_vertex: None,
            time: 1.0,
            wall_time: 0.0,
            runs: 1,
            concurrent: false,
            newton_iterations: 0,
        }
    }

    /// q(dt) = 1 + 3 dt^2: Richardson recovers q* = 1 and p = 2, every order is 2.
    #[test]
    fn richardson_recovers_limit_and_order_of_a_quadratic_sequence() {
        let dts = [0.4, 0.2, 0.1, 0.05];
        let pts: Vec<Point> = dts
            .iter()
            .enumerate()
            .map(|(k, &dt)| point(k, dt, 1.0 + 3.0 * dt * dt))
            .collect();
        let a = &analyse(&header(Reference::Finest), &pts)[0];
        assert_eq!(a.reference_kind, "richardson");
        assert!((a.reference[0] - 1.0).abs() < 1e-12, "{:?}", a.reference);
        assert!((a.richardson_order.unwrap() - 2.0).abs() < 1e-9);
        for (row, dt) in a.rows.iter().zip(dts) {
            assert!((row.error.unwrap() - 3.0 * dt * dt).abs() < 1e-12);
        }
        for row in &a.rows[1..] {
            assert!((row.order.unwrap() - 2.0).abs() < 1e-8, "{row:?}");
        }
    }

    #[test]
    fn analytic_reference_gives_first_order_for_a_linear_error() {
        let pts: Vec<Point> = [0.4, 0.2, 0.1]
            .iter()
            .enumerate()
            .map(|(k, &dt)| point(k, dt, 2.0 - 0.5 * dt))
            .collect();
        let a = &analyse(&header(Reference::Analytic { value: vec![2.0] }), &pts)[0];
        assert!(a.rows[0].order.is_none());
        for row in &a.rows[1..] {
            assert!((row.order.unwrap() - 1.0).abs() < 1e-9, "{row:?}");
        }
    }

    #[test]
    fn a_non_converging_sequence_falls_back_to_the_finest_run() {
        let pts: Vec<Point> = [0.4, 0.2, 0.1]
            .iter()
            .enumerate()
            .map(|(k, &dt)| point(k, dt, [1.0, 1.1, 1.3][k]))
            .collect();
        let a = &analyse(&header(Reference::Finest), &pts)[0];
        assert_eq!(a.reference_kind, "finest");
        assert_eq!(a.rows[2].error, None);
        assert!((a.rows[0].error.unwrap() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn probes_parse_and_reject() {
        assert_eq!(
            Probe::parse("vertex:1, 0.5,0").unwrap(),
            Probe::Vertex {
                point: [1.0, 0.5, 0.0]
            }
        );
        assert_eq!(
            Probe::parse("energy:stvk").unwrap(),
            Probe::Energy {
                term: Some("stvk".into())
            }
        );
        for bad in [
            "vertex:1,2",
            "vertex:a,b,c",
            "energy:",
            "displacement",
            "vertex:1,2,inf",
        ] {
            assert!(
                matches!(Probe::parse(bad), Err(StudyError::Input(_))),
                "{bad}"
            );
        }
    }
}
