//! A study as data (study.json's [`ConvergeStudy`]), its flat table of rows ([`StudyRow`]), and the
//! text renderings the `drape` binary writes: the terminal table and study.csv.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::study::{Header, Point, Reference, Row, VariantAnalysis, analyse};

/// A convergence study: what study.json holds. The header, the shard it came from (none for a whole or
/// merged study), the measured points and, for a whole study, the analysis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergeStudy {
    pub header: Header,
    /// `"K/N"` for a partial study run as one shard.
    pub shard: Option<String>,
    pub points: Vec<Point>,
    /// Errors and orders; `None` in a partial study.
    pub analysis: Option<Vec<VariantAnalysis>>,
}

/// One row of a study's table: a point with its error and order, fields named as study.csv's columns.
/// A `Vec<StudyRow>` serialises to a list of records that pandas' `DataFrame` takes as it is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    pub variant: String,
    /// Step along the refinement sequence, 0 = coarsest.
    pub level: usize,
    /// Grid cells along x and y, when the mesh is refined.
    pub cells_x: Option<usize>,
    pub cells_y: Option<usize>,
    pub dofs: usize,
    /// Mesh size (m), for grid meshes.
    pub h: Option<f64>,
    /// Time step (s), for dynamic scenes.
    pub dt: Option<f64>,
    /// `|value - reference|` in the probe's unit; `None` for a finest run that is its own reference.
    pub error: Option<f64>,
    /// Observed order against the previous level.
    pub order: Option<f64>,
    /// Median wall time (s) of `runs` runs.
    pub wall_time_s: f64,
    pub runs: usize,
    pub concurrent: bool,
    pub newton_iterations: u64,
    /// The probe's value (1 or 3 components).
    pub value: Vec<f64>,
}

impl ConvergeStudy {
    /// Sorts the points by index and computes the analysis ([`analyse`]); `points` must hold the whole
    /// study.
    pub fn analyse(&mut self) {
        self.points.sort_by_key(|p| p.index);
        self.analysis = Some(analyse(&self.header, &self.points));
    }

    /// The point of each analysed row, in analysis order (none for a partial study).
    fn joined(&self) -> Vec<(&Point, &Row)> {
        self.analysis
            .iter()
            .flatten()
            .flat_map(|a| a.rows.iter())
            .filter_map(|r| {
                self.points
                    .iter()
                    .find(|p| p.index == r.index)
                    .map(|p| (p, r))
            })
            .collect()
    }

    /// The study as a flat table, one row per point, variant by variant, coarse to fine (empty for a
    /// partial study, which has no analysis).
    pub fn rows(&self) -> Vec<StudyRow> {
        self.joined()
            .into_iter()
            .map(|(p, r)| StudyRow {
                variant: p.variant.clone(),
                level: p.level,
                cells_x: p.cells.map(|c| c[0]),
                cells_y: p.cells.map(|c| c[1]),
                dofs: p.dofs,
                h: p.h,
                dt: p.dt,
                error: r.error,
                order: r.order,
                wall_time_s: p.wall_time,
                runs: p.runs,
                concurrent: p.concurrent,
                newton_iterations: p.newton_iterations,
                value: p.value.clone(),
            })
            .collect()
    }

    /// study.json's text (pretty-printed; every float written shortest-round-trip, [`crate::json`]).
    ///
    /// # Errors
    /// Only if serde_json fails, which plain data does not make it do.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        crate::json::to_string_pretty(self)
    }

    /// Reads study.json's text: every float back as the bits it was written from.
    ///
    /// # Errors
    /// serde_json's, naming line and column, when the text is not a study.
    pub fn from_json(text: &str) -> Result<ConvergeStudy, serde_json::Error> {
        crate::json::from_str(text)
    }

    /// The terminal table of a whole study.
    pub fn table(&self) -> String {
        let header = &self.header;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "probe {}, reference {}",
            header.probe.describe(),
            match &header.reference {
                Reference::Analytic { .. } => "analytic",
                Reference::Finest => "finest",
                Reference::File { .. } => "file",
            }
        );
        let _ = writeln!(
            s,
            "{:<20} {:>11} {:>9} {:>10} {:>10} {:>12} {:>7} {:>14} {:>5} {:>7}",
            "variant",
            "cells",
            "DOFs",
            "h",
            "dt",
            "error",
            "order",
            "wall time (s)",
            "runs",
            "Newton"
        );
        let mut concurrent = false;
        for (p, r) in self.joined() {
            concurrent |= p.concurrent;
            let cells = p
                .cells
                .map_or_else(|| "-".into(), |[a, b]| format!("{a}x{b}"));
            let _ = writeln!(
                s,
                "{:<20} {:>11} {:>9} {:>10} {:>10} {:>12} {:>7} {:>13}{} {:>5} {:>7}",
                p.variant,
                cells,
                p.dofs,
                opt(p.h, |v| format!("{v:.4e}")),
                opt(p.dt, |v| format!("{v:.3e}")),
                opt(r.error, |v| format!("{v:.4e}")),
                opt(r.order, |v| format!("{v:.2}")),
                format!("{:.4e}", p.wall_time),
                if p.concurrent { "*" } else { " " },
                p.runs,
                p.newton_iterations
            );
        }
        for a in self.analysis.iter().flatten() {
            let _ = writeln!(
                s,
                "{}: reference {} = {:?}{}",
                a.variant,
                a.reference_kind,
                a.reference,
                a.richardson_order
                    .map_or_else(String::new, |p| format!(" (Richardson order {p:.3})"))
            );
        }
        let _ = writeln!(
            s,
            "wall time: median of `runs` runs (scene build + solve), each point repeated until its time \
             budget or its run limit (--time-budget, default 1 s; --max-runs, default 5)"
        );
        if concurrent {
            let _ = writeln!(
                s,
                "* ran concurrently with other points (--jobs): not an idle-machine time"
            );
        }
        s
    }

    /// study.csv: one row per point (`{:e}` floats, shortest round trip).
    pub fn csv(&self) -> String {
        let d = self.header.probe.components();
        let mut s = String::from(
            "variant,level,cells_x,cells_y,dofs,h,dt,error,order,wall_time_s,runs,concurrent,newton_iterations",
        );
        for k in 0..d {
            let _ = write!(s, ",value_{k}");
        }
        s.push('\n');
        let num = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v:e}"));
        for (p, r) in self.joined() {
            let (cx, cy) = p.cells.map_or((String::new(), String::new()), |[a, b]| {
                (a.to_string(), b.to_string())
            });
            let _ = write!(
                s,
                "\"{}\",{},{cx},{cy},{},{},{},{},{},{:e},{},{},{}",
                p.variant.replace('"', "\"\""),
                p.level,
                p.dofs,
                num(p.h),
                num(p.dt),
                num(r.error),
                num(r.order),
                p.wall_time,
                p.runs,
                p.concurrent,
                p.newton_iterations
            );
            for v in &p.value {
                let _ = write!(s, ",{v:e}");
            }
            s.push('\n');
        }
        s
    }
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "-".into(), f)
}
