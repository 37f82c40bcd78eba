//! The derivative check: one term, differentiated every way it can be, compared over a sweep of steps.
//!
//! For a term and a configuration `x`, [`Checkable::check`] reports
//!
//! * per relative step `s` of the sweep (default `1e-2 .. 1e-8`; the absolute step at vertex `v` is
//!   `s L_v`, see [`OneRingFd`]): the relative error of the **one-ring FD gradient** against the AD
//!   gradient, and of the **FD Hessian** (central differences of the AD gradient) against the AD Hessian;
//! * step-free: **reduced AD** and **hand-derived** against plain AD (value, gradient, Hessian) where the
//!   term offers them, and the **asymmetry** of the AD element Hessians and of the FD Hessian;
//! * pass or fail against [`Tolerances`].
//!
//! ## Reading the table
//! Finite-difference errors trace a V over the sweep: on the left (large steps) truncation, falling like
//! `s^2` (two decades per decade of step); on the right (small steps) round-off, growing like `1/s`. The
//! bottom of the V sits near `s = eps^(1/3) ~ 6e-6` at a relative error near `eps^(2/3) ~ 1e-10`. A wrong
//! derivative shows as a floor: the error stops falling at some value far above round-off, whatever the
//! step. Only the best step of each column is held against the tolerance, so a V that is merely shifted
//! (a stiff term, a badly scaled mesh) does not fail; a floor does. A V shifted past the sweep's smallest
//! step (a sliver triangle, whose derivatives change over its height, far below the mean one-ring
//! distance) is followed further: while the smallest step's FD Hessian fails and its error still falls by
//! 10x a decade, the sweep goes on a decade at a time, down to `1e-12`.
//!
//! Errors are relative to the norm of the AD reference over the checked vertices: `|a - b| / |b|`. At an
//! exact rest state the reference gradient is zero and the ratio meaningless (reported as `inf`); check a
//! perturbed configuration ([`Checkable::perturbed`]).
//!
//! ## Cost
//! Every FD column touches only the one-ring of its vertex, so a check costs `O(checked vertices)`
//! element evaluations per step. [`CheckOptions::max_vertices`] caps the vertices checked (spread evenly
//! over the mesh), so a check of a large scene stays fast.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use drape_energy::{ElementDerivatives, ElementEnergy, HandDerived, ReducedEnergy};
use nalgebra::{Matrix3, Vector3};

use crate::assemble::gather;
use crate::energy::{Energy, Method};
use crate::error::{BuildError, EvalError, Quantity};
use crate::hand::Hand;
use crate::one_ring::OneRingFd;
use crate::reduced::ReducedAd;
use crate::stencil::{Stencil, SupportedStencil};

/// Pass/fail thresholds of a check, all relative errors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// One-ring FD gradient vs AD at the best step (default `1e-6`: the V bottom is near `1e-10`).
    pub fd_gradient: f64,
    /// FD-of-AD-gradient Hessian vs AD at the best step (default `1e-6`).
    pub fd_hessian: f64,
    /// Reduced AD and hand-derived vs plain AD, per quantity (default `1e-10`: same function, different
    /// round-off).
    pub exact: f64,
    /// Asymmetry `|H - H^T| / |H|` of the AD element Hessians (default `1e-12`).
    pub symmetry: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            fd_gradient: 1e-6,
            fd_hessian: 1e-6,
            exact: 1e-10,
            symmetry: 1e-12,
        }
    }
}

/// What to check and how hard.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckOptions {
    /// Relative steps of the sweep, in the order reported.
    pub steps: Vec<f64>,
    /// Check at most this many vertices (evenly spread); `None` checks all.
    pub max_vertices: Option<usize>,
    /// Pass/fail thresholds.
    pub tolerances: Tolerances,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            steps: (2..=8).map(|k| 10f64.powi(-k)).collect(),
            max_vertices: Some(200),
            tolerances: Tolerances::default(),
        }
    }
}

/// The finite-difference errors at one relative step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepErrors {
    /// The relative step `s`.
    pub step: f64,
    /// `|g_fd - g_ad| / |g_ad|` over the checked vertices.
    pub gradient: f64,
    /// `|H_fd - H_ad|_F / |H_ad|_F` over the checked columns.
    pub hessian: f64,
}

/// How far another method is from plain AD, per quantity, element by element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    /// The other method.
    pub method: Method,
    /// Relative error of the element energies (as a vector over elements).
    pub value: f64,
    /// Relative error of the element gradients.
    pub gradient: f64,
    /// Relative error of the element Hessians (Frobenius).
    pub hessian: f64,
}

impl Agreement {
    /// The largest of the three errors.
    pub fn worst(&self) -> f64 {
        self.value.max(self.gradient).max(self.hessian)
    }
}

/// The outcome of a derivative check; `Display` prints it as a table.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckReport {
    /// The term's kind.
    pub term: &'static str,
    /// Vertices per element.
    pub stencil_len: usize,
    /// The term's element count.
    pub elements: usize,
    /// Vertices checked / vertices that belong to an element.
    pub vertices_checked: usize,
    pub vertices_total: usize,
    /// The errors over the sweep.
    pub steps: Vec<StepErrors>,
    /// Step-free comparisons with plain AD.
    pub agreements: Vec<Agreement>,
    /// Largest `|H_e - H_e^T|_F / |H_e|_F` over the checked AD element Hessians.
    pub ad_asymmetry: f64,
    /// `|H_fd - H_fd^T|_F / |H_fd|_F` over pairs of checked vertices, at the best Hessian step.
    pub fd_asymmetry: f64,
    /// The thresholds applied.
    pub tolerances: Tolerances,
    /// One line per failed criterion; empty when the check passed.
    pub failures: Vec<String>,
}

impl CheckReport {
    /// Whether every criterion passed.
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }

    /// The step with the smallest gradient error, and that error.
    pub fn best_gradient(&self) -> Option<(f64, f64)> {
        best(self.steps.iter().map(|s| (s.step, s.gradient)))
    }

    /// The step with the smallest Hessian error, and that error.
    pub fn best_hessian(&self) -> Option<(f64, f64)> {
        best(self.steps.iter().map(|s| (s.step, s.hessian)))
    }
}

fn best(it: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64)> {
    it.min_by(|a, b| a.1.total_cmp(&b.1))
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} elements ({} vertices each); {} of {} vertices checked",
            self.term, self.elements, self.stencil_len, self.vertices_checked, self.vertices_total
        )?;
        writeln!(
            f,
            "  {:>8}  {:>16}  {:>16}",
            "step", "gradient FD/AD", "Hessian FD/AD"
        )?;
        let (bg, bh) = (self.best_gradient(), self.best_hessian());
        for s in &self.steps {
            let mark = |b: Option<(f64, f64)>| {
                if b.map(|b| b.0) == Some(s.step) {
                    '*'
                } else {
                    ' '
                }
            };
            writeln!(
                f,
                "  {:>8.1e}  {:>15.2e}{}  {:>15.2e}{}",
                s.step,
                s.gradient,
                mark(bg),
                s.hessian,
                mark(bh)
            )?;
        }
        writeln!(
            f,
            "  best (*) against tolerance: gradient {:.1e}, Hessian {:.1e}",
            self.tolerances.fd_gradient, self.tolerances.fd_hessian
        )?;
        for a in &self.agreements {
            writeln!(
                f,
                "  {} vs ad: value {:.2e}, gradient {:.2e}, Hessian {:.2e} (tolerance {:.1e})",
                a.method, a.value, a.gradient, a.hessian, self.tolerances.exact
            )?;
        }
        writeln!(
            f,
            "  Hessian asymmetry: ad {:.2e} (tolerance {:.1e}), fd {:.2e}",
            self.ad_asymmetry, self.tolerances.symmetry, self.fd_asymmetry
        )?;
        if self.passed() {
            writeln!(f, "  PASS")
        } else {
            for fail in &self.failures {
                writeln!(f, "  FAIL: {fail}")?;
            }
            Ok(())
        }
    }
}

/// One block column of a Hessian: block `(u, v)` for every vertex `u` coupled to `v`.
type Column = BTreeMap<u32, Matrix3<f64>>;

/// A term the derivative check can run on without knowing its concrete type: what a scene's list of
/// terms is turned into for `drape check`.
pub trait CheckableTerm: Send + Sync {
    /// The term's kind.
    fn name(&self) -> &'static str;

    /// Runs the check at `x`.
    fn check(&self, x: &[Vector3<f64>], options: &CheckOptions) -> Result<CheckReport, EvalError>;

    /// `x` with every vertex moved by a seeded pseudo-random offset of up to `amplitude L_v` per
    /// coordinate (so a check at rest can be moved off the zero-gradient state).
    fn perturbed(&self, x: &[Vector3<f64>], amplitude: f64, seed: u64) -> Vec<Vector3<f64>>;
}

/// A term with the adapters it can be checked through: plain AD and one-ring FD always, reduced AD and
/// hand-derived when asked ([`Checkable::with_reduced`], [`Checkable::with_hand`]).
pub struct Checkable<E, const N: usize> {
    fd: OneRingFd<E, N>,
    others: Vec<Box<dyn Energy>>,
}

impl<E: ElementEnergy<N>, const N: usize> fmt::Debug for Checkable<E, N> {
    /// The term and the methods it is checked with.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Checkable")
            .field("fd", &self.fd)
            .field(
                "others",
                &self
                    .others
                    .iter()
                    .map(|o| (o.name(), o.method()))
                    .collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl<E: ElementEnergy<N> + 'static, const N: usize> Checkable<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    /// Checks `term`; `reference` (rest positions) sets the length scale of the steps.
    pub fn new(term: Arc<E>, reference: &[Vector3<f64>]) -> Result<Checkable<E, N>, BuildError> {
        Ok(Checkable {
            fd: OneRingFd::new(term, reference)?,
            others: Vec::new(),
        })
    }

    /// Also compares the term's hand-derived derivatives with AD.
    pub fn with_hand(mut self) -> Self
    where
        E: HandDerived<N>,
    {
        self.others
            .push(Box::new(Hand::new(Arc::clone(self.fd.term()))));
        self
    }

    /// Also compares reduced AD with plain AD.
    pub fn with_reduced<const R: usize>(mut self) -> Self
    where
        E: ReducedEnergy<N, R>,
    {
        self.others
            .push(Box::new(ReducedAd::<E, N, R>::new(Arc::clone(
                self.fd.term(),
            ))));
        self
    }

    /// Also compares any other adapter of the same term (same elements) with AD.
    pub fn with_energy(mut self, other: Box<dyn Energy>) -> Self {
        self.others.push(other);
        self
    }

    fn ad_gradient(&self, e: usize, x: &[Vector3<f64>; N]) -> (f64, [Vector3<f64>; N]) {
        <Stencil<N> as SupportedStencil<N>>::ad_gradient(&**self.fd.term(), e, x)
    }

    fn ad_hessian(&self, e: usize, x: &[Vector3<f64>; N]) -> ElementDerivatives<N> {
        <Stencil<N> as SupportedStencil<N>>::ad_hessian(&**self.fd.term(), e, x)
    }

    /// The checked vertices: those in an element, evenly thinned to `max`.
    fn sample(&self, n: usize, max: Option<usize>) -> (Vec<usize>, usize) {
        let all: Vec<usize> = (0..n)
            .filter(|&v| !self.fd.vertex_elements(v).is_empty())
            .collect();
        let total = all.len();
        match max {
            Some(k) if k < total => ((0..k).map(|i| all[i * total / k]).collect(), total),
            _ => (all, total),
        }
    }

    /// The FD Hessian columns of vertex `v` (block `(u, v)` for every `u` of its one-ring), from central
    /// differences of the AD gradient with step `s L_v`.
    fn fd_column(&self, v: usize, x: &[Vector3<f64>], s: f64) -> Result<Column, EvalError> {
        let term = &**self.fd.term();
        let h = s * self.fd.vertex_scale(v);
        let mut col: Column = BTreeMap::new();
        for k in 0..3 {
            let (plus, minus) = (x[v][k] + h, x[v][k] - h);
            for &e in self.fd.vertex_elements(v) {
                let e = e as usize;
                let verts = term.element_vertices(e);
                let mut xp = gather(x, &verts);
                let mut xm = xp;
                for a in 0..N {
                    if verts[a] as usize == v {
                        xp[a][k] = plus;
                        xm[a][k] = minus;
                    }
                }
                let (ep, gp) = self.ad_gradient(e, &xp);
                let (em, gm) = self.ad_gradient(e, &xm);
                let finite =
                    |g: &[Vector3<f64>; N]| g.iter().all(|v| v.iter().all(|c| c.is_finite()));
                if !(ep.is_finite() && em.is_finite() && finite(&gp) && finite(&gm)) {
                    return Err(EvalError::NonFinite {
                        term: term.name(),
                        element: e,
                        vertices: verts.to_vec(),
                        what: Quantity::Hessian,
                    });
                }
                for b in 0..N {
                    let d = (gp[b] - gm[b]) / (plus - minus);
                    let block = col.entry(verts[b]).or_insert_with(Matrix3::zeros);
                    for i in 0..3 {
                        block[(i, k)] += d[i];
                    }
                }
            }
        }
        Ok(col)
    }
}

/// `err <= tol`, false for NaN.
fn within(err: f64, tol: f64) -> bool {
    matches!(
        err.partial_cmp(&tol),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

fn ratio(diff2: f64, ref2: f64) -> f64 {
    if ref2 > 0.0 {
        (diff2 / ref2).sqrt()
    } else if diff2 == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

impl<E: ElementEnergy<N> + 'static, const N: usize> CheckableTerm for Checkable<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    fn name(&self) -> &'static str {
        self.fd.term().name()
    }

    fn perturbed(&self, x: &[Vector3<f64>], amplitude: f64, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = crate::SplitMix64::new(seed);
        x.iter()
            .enumerate()
            .map(|(v, p)| {
                let scale = if v < self.fd_vertices() {
                    amplitude * self.fd.vertex_scale(v)
                } else {
                    0.0
                };
                p + Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * scale
            })
            .collect()
    }

    fn check(&self, x: &[Vector3<f64>], options: &CheckOptions) -> Result<CheckReport, EvalError> {
        let term = &**self.fd.term();
        self.fd.check_positions(x)?;
        let (sample, total) = self.sample(x.len().min(self.fd_vertices()), options.max_vertices);

        // AD element derivatives of every element touching a checked vertex.
        let mut elements: BTreeMap<usize, ElementDerivatives<N>> = BTreeMap::new();
        for &v in &sample {
            for &e in self.fd.vertex_elements(v) {
                let e = e as usize;
                if let std::collections::btree_map::Entry::Vacant(slot) = elements.entry(e) {
                    let d = self.ad_hessian(e, &gather(x, &term.element_vertices(e)));
                    if !d.value.is_finite() {
                        return Err(EvalError::NonFinite {
                            term: term.name(),
                            element: e,
                            vertices: term.element_vertices(e).to_vec(),
                            what: Quantity::Energy,
                        });
                    }
                    slot.insert(d);
                }
            }
        }
        // AD gradient and Hessian columns at the checked vertices.
        let mut g_ad: Vec<Vector3<f64>> = Vec::with_capacity(sample.len());
        let mut h_ad: Vec<Column> = Vec::with_capacity(sample.len());
        for &v in &sample {
            let mut g = Vector3::zeros();
            let mut col: Column = BTreeMap::new();
            for &e in self.fd.vertex_elements(v) {
                let d = &elements[&(e as usize)];
                let verts = term.element_vertices(e as usize);
                for a in (0..N).filter(|&a| verts[a] as usize == v) {
                    g += d.gradient[a];
                    for (b, &u) in verts.iter().enumerate() {
                        *col.entry(u).or_insert_with(Matrix3::zeros) += d.hessian[b][a];
                    }
                }
            }
            g_ad.push(g);
            h_ad.push(col);
        }
        let g_ref2: f64 = g_ad.iter().map(|g| g.norm_squared()).sum();
        let h_ref2: f64 = h_ad
            .iter()
            .flat_map(|c| c.values())
            .map(|b| b.norm_squared())
            .sum();

        // The sweep.
        let measure = |s: f64| -> Result<(StepErrors, Vec<Column>), EvalError> {
            let mut gd2 = 0.0;
            let mut hd2 = 0.0;
            let mut columns = Vec::with_capacity(sample.len());
            for (i, &v) in sample.iter().enumerate() {
                let g = self.fd.vertex_gradient(v, x, s)?;
                gd2 += (g - g_ad[i]).norm_squared();
                let col = self.fd_column(v, x, s)?;
                for (u, b) in &col {
                    let reference = h_ad[i].get(u).copied().unwrap_or_else(Matrix3::zeros);
                    hd2 += (b - reference).norm_squared();
                }
                for (u, b) in &h_ad[i] {
                    if !col.contains_key(u) {
                        hd2 += b.norm_squared();
                    }
                }
                columns.push(col);
            }
            let errors = StepErrors {
                step: s,
                gradient: ratio(gd2, g_ref2),
                hessian: ratio(hd2, h_ref2),
            };
            Ok((errors, columns))
        };
        let mut steps: Vec<StepErrors> = Vec::with_capacity(options.steps.len());
        let mut best_columns: Option<(f64, Vec<Column>)> = None;
        let mut keep = |errors: StepErrors, columns: Vec<Column>, steps: &mut Vec<StepErrors>| {
            if best_columns
                .as_ref()
                .is_none_or(|(e, _)| errors.hessian < *e)
            {
                best_columns = Some((errors.hessian, columns));
            }
            steps.push(errors);
        };
        for &s in &options.steps {
            let (errors, columns) = measure(s)?;
            keep(errors, columns, &mut steps);
        }
        // A V shifted to the right (a term whose derivatives change over a length far below the mean
        // one-ring distance, as in a sliver triangle): while the smallest step's FD Hessian still fails
        // and its error still falls like truncation (by at least 10x a decade), go on a decade at a
        // time, down to 1e-12.
        // (Judged on the Hessian column: at a stationary state the gradient's ratios mean nothing.)
        let failing =
            |e: &StepErrors| e.hessian.is_nan() || e.hessian > options.tolerances.fd_hessian;
        while let [.., before, last] = steps.as_slice() {
            let falling = last.hessian < 0.1 * before.hessian;
            let next = last.step / 10.0;
            if !(failing(last) && falling && next >= 1e-12 && last.step < before.step) {
                break;
            }
            let (errors, columns) = measure(next)?;
            keep(errors, columns, &mut steps);
        }

        // Asymmetry of the FD Hessian over pairs of checked vertices.
        let mut fd_asymmetry = 0.0;
        if let Some((_, columns)) = &best_columns {
            let index: BTreeMap<u32, usize> = sample
                .iter()
                .enumerate()
                .map(|(i, &v)| (v as u32, i))
                .collect();
            let (mut d2, mut r2) = (0.0, 0.0);
            for (j, &v) in sample.iter().enumerate() {
                for (u, b) in &columns[j] {
                    if let Some(&i) = index.get(u) {
                        let mirror = columns[i]
                            .get(&(v as u32))
                            .copied()
                            .unwrap_or_else(Matrix3::zeros);
                        d2 += (b - mirror.transpose()).norm_squared();
                        r2 += b.norm_squared();
                    }
                }
            }
            fd_asymmetry = ratio(d2, r2);
        }

        // Asymmetry of the AD element Hessians.
        let mut ad_asymmetry: f64 = 0.0;
        for d in elements.values() {
            let (mut d2, mut r2) = (0.0, 0.0);
            for a in 0..N {
                for b in 0..N {
                    d2 += (d.hessian[a][b] - d.hessian[b][a].transpose()).norm_squared();
                    r2 += d.hessian[a][b].norm_squared();
                }
            }
            ad_asymmetry = ad_asymmetry.max(ratio(d2, r2));
        }

        // Other methods against AD, element by element.
        let m = 3 * N;
        let mut agreements = Vec::with_capacity(self.others.len());
        let (mut grad, mut hess) = (vec![0.0; m], vec![0.0; m * m]);
        for other in &self.others {
            let (mut v2, mut vr2, mut g2, mut gr2, mut h2, mut hr2) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for (&e, d) in &elements {
                let value = other.element_derivatives(e, x, &mut grad, &mut hess)?;
                v2 += (value - d.value).powi(2);
                vr2 += d.value.powi(2);
                for i in 0..m {
                    let gi = d.gradient[i / 3][i % 3];
                    g2 += (grad[i] - gi).powi(2);
                    gr2 += gi * gi;
                    for j in 0..m {
                        let hij = d.hessian[i / 3][j / 3][(i % 3, j % 3)];
                        h2 += (hess[i * m + j] - hij).powi(2);
                        hr2 += hij * hij;
                    }
                }
            }
            agreements.push(Agreement {
                method: other.method(),
                value: ratio(v2, vr2),
                gradient: ratio(g2, gr2),
                hessian: ratio(h2, hr2),
            });
        }

        let tol = options.tolerances;
        let mut report = CheckReport {
            term: term.name(),
            stencil_len: N,
            elements: term.num_elements(),
            vertices_checked: sample.len(),
            vertices_total: total,
            steps,
            agreements,
            ad_asymmetry,
            fd_asymmetry,
            tolerances: tol,
            failures: Vec::new(),
        };
        let mut failures = Vec::new();
        if let Some((s, err)) = report.best_gradient()
            && !within(err, tol.fd_gradient)
        {
            failures.push(format!(
                "one-ring FD gradient: best error {err:.2e} (step {s:.0e}) > {:.1e}",
                tol.fd_gradient
            ));
        }
        if let Some((s, err)) = report.best_hessian()
            && !within(err, tol.fd_hessian)
        {
            failures.push(format!(
                "FD Hessian: best error {err:.2e} (step {s:.0e}) > {:.1e}",
                tol.fd_hessian
            ));
        }
        for a in &report.agreements {
            if !within(a.worst(), tol.exact) {
                failures.push(format!(
                    "{} disagrees with ad: value {:.2e}, gradient {:.2e}, Hessian {:.2e} > {:.1e}",
                    a.method, a.value, a.gradient, a.hessian, tol.exact
                ));
            }
        }
        if !within(report.ad_asymmetry, tol.symmetry) {
            failures.push(format!(
                "ad Hessian asymmetry {:.2e} > {:.1e}",
                report.ad_asymmetry, tol.symmetry
            ));
        }
        report.failures = failures;
        Ok(report)
    }
}

impl<E: ElementEnergy<N>, const N: usize> Checkable<E, N>
where
    Stencil<N>: SupportedStencil<N>,
{
    fn fd_vertices(&self) -> usize {
        self.fd.num_reference_vertices()
    }
}
