//! [`ContactCheck`]: the derivative check of the contact barrier, with finite-difference steps scaled to
//! each pair's gap.
//!
//! drape-forces' check steps each vertex by a share of its one-ring's size. That scale means nothing to
//! a barrier: its curvature changes over the gap to the obstacle (`d^2` against `d_hat^2`), and a gap is
//! typically micrometres while an edge is centimetres, so a mesh-scaled step would jump across the
//! barrier's whole range or into the obstacle. This check steps each vertex by a share `s` of the
//! smallest gap among its collisions instead, sweeps `s` over the same decades as drape-forces' check and
//! reads the same V-shaped error curve ([`CheckReport`]): the AD gradient against central differences
//! of the energy, and the AD Hessian (unprojected) against central differences of the AD gradient.
//!
//! At a state with no collision (a cloth resting away from every obstacle, the usual rest state) there is
//! nothing to check and the report says so (zero elements, no failure). [`CheckableTerm::perturbed`]
//! gives the state `drape check` checks at: the cloth moved rigidly toward the nearest obstacle until its
//! closest vertex is at `xi + d_hat / 2`, then every vertex moved by a seeded offset of up to a quarter
//! of `d_hat`, so that many pairs of many kinds are active.

// `!(e <= tol)` on purpose: a NaN error fails the check
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::collections::BTreeMap;

use drape_forces::{
    CheckOptions, CheckReport, CheckableTerm, Energy, EvalError, SplitMix64, StepErrors,
};
use drape_mesh::TriMesh;
use nalgebra::Vector3;

use crate::error::ContactError;
use crate::obstacle::{Obstacle, Shape};
use crate::term::{CONTACT, ContactBarrier, ContactParams, contact_terms};

/// The contact barrier of a scene, wrapped for the derivative check.
pub struct ContactCheck {
    term: ContactBarrier,
}

impl std::fmt::Debug for ContactCheck {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactCheck")
            .field("term", &self.term)
            .finish()
    }
}

impl ContactCheck {
    /// The barrier of `mesh` against `obstacles` (where they are at `t = 0`), at its current automatic
    /// stiffness (`kappa_min` before any step) or the fixed one.
    ///
    /// # Errors
    /// As [`contact_terms`].
    pub fn new(
        mesh: &TriMesh,
        masses: &[f64],
        obstacles: Vec<Obstacle>,
        params: ContactParams,
    ) -> Result<ContactCheck, ContactError> {
        let (term, _) = contact_terms(mesh, masses, obstacles, params)?;
        Ok(ContactCheck { term })
    }

    /// Every vertex in a collision at `x`, with its smallest collision distance above the thickness (the
    /// scale of its finite-difference steps).
    fn collision_vertices(&self, x: &[Vector3<f64>]) -> Result<BTreeMap<u32, f64>, EvalError> {
        let xi = self.term.params().barrier.thickness;
        let mut gaps: BTreeMap<u32, f64> = BTreeMap::new();
        for (_, _, cloth, d2) in self.term.collisions_at(x)? {
            let gap = d2.sqrt() - xi;
            for v in cloth {
                let g = gaps.entry(v).or_insert(f64::INFINITY);
                *g = g.min(gap);
            }
        }
        Ok(gaps)
    }
}

impl CheckableTerm for ContactCheck {
    fn name(&self) -> &'static str {
        CONTACT
    }

    fn check(&self, x: &[Vector3<f64>], options: &CheckOptions) -> Result<CheckReport, EvalError> {
        let term = &self.term;
        let gaps = self.collision_vertices(x)?;
        let elements = term.collisions_at(x)?.len();
        let mut report = CheckReport {
            term: CONTACT,
            stencil_len: term.stencil_len(),
            elements,
            vertices_checked: 0,
            vertices_total: gaps.len(),
            steps: Vec::new(),
            agreements: Vec::new(),
            ad_asymmetry: 0.0,
            fd_asymmetry: 0.0,
            tolerances: options.tolerances,
            failures: Vec::new(),
        };
        if gaps.is_empty() {
            return Ok(report); // no collision at this state: nothing to check
        }
        // the vertices checked, evenly spread over those in a collision
        let all: Vec<(u32, f64)> = gaps.into_iter().collect();
        let keep = options
            .max_vertices
            .unwrap_or(all.len())
            .min(all.len())
            .max(1);
        let checked: Vec<(u32, f64)> = (0..keep).map(|i| all[i * all.len() / keep]).collect();
        report.vertices_checked = checked.len();
        let n = x.len();
        let mut g_ad = vec![0.0; 3 * n];
        term.add_gradient(x, &mut g_ad)?;
        // AD Hessian columns (unprojected), from the per-stencil derivatives of the hosts
        let columns = term.hessian_columns(x, &checked.iter().map(|c| c.0).collect::<Vec<_>>())?;
        report.ad_asymmetry = term.hessian_asymmetry(x)?;
        let mut ref_g = 0.0;
        let mut ref_h = 0.0;
        for &(v, _) in &checked {
            for k in 0..3 {
                ref_g += g_ad[3 * v as usize + k].powi(2);
                ref_h += columns[&(v, k)].iter().map(|(_, c)| c * c).sum::<f64>();
            }
        }
        let mut y = x.to_vec();
        let gradient_at = |y: &[Vector3<f64>]| -> Result<Vec<f64>, EvalError> {
            let mut g = vec![0.0; 3 * n];
            term.add_gradient(y, &mut g)?;
            Ok(g)
        };
        for &s in &options.steps {
            let (mut err_g, mut err_h) = (0.0, 0.0);
            for &(v, gap) in &checked {
                let h = s * gap;
                for k in 0..3 {
                    let i = v as usize;
                    y[i][k] = x[i][k] + h;
                    let (ep, gp) = (term.value(&y), gradient_at(&y));
                    y[i][k] = x[i][k] - h;
                    let (em, gm) = (term.value(&y), gradient_at(&y));
                    y[i][k] = x[i][k];
                    let (ep, em, gp, gm) = match (ep, em, gp, gm) {
                        (Ok(a), Ok(b), Ok(c), Ok(d)) => (a, b, c, d),
                        // a step past the thickness: this step is too large for this pair
                        _ => {
                            err_g = f64::INFINITY;
                            err_h = f64::INFINITY;
                            continue;
                        }
                    };
                    err_g += ((ep - em) / (2.0 * h) - g_ad[3 * i + k]).powi(2);
                    for &((u, c), ad) in &columns[&(v, k)] {
                        let fd = (gp[3 * u as usize + c as usize]
                            - gm[3 * u as usize + c as usize])
                            / (2.0 * h);
                        err_h += (fd - ad).powi(2);
                    }
                }
            }
            report.steps.push(StepErrors {
                step: s,
                gradient: (err_g / ref_g.max(f64::MIN_POSITIVE)).sqrt(),
                hessian: (err_h / ref_h.max(f64::MIN_POSITIVE)).sqrt(),
            });
        }
        let tol = options.tolerances;
        if let Some((s, e)) = report.best_gradient()
            && !(e <= tol.fd_gradient)
        {
            report.failures.push(format!(
                "gradient: best FD error {e:.2e} at gap-relative step {s:.0e} exceeds {:.1e}",
                tol.fd_gradient
            ));
        }
        if let Some((s, e)) = report.best_hessian()
            && !(e <= tol.fd_hessian)
        {
            report.failures.push(format!(
                "Hessian: best FD error {e:.2e} at gap-relative step {s:.0e} exceeds {:.1e}",
                tol.fd_hessian
            ));
        }
        if !(report.ad_asymmetry <= tol.symmetry) {
            report.failures.push(format!(
                "AD collision Hessians are asymmetric: {:.2e} exceeds {:.1e}",
                report.ad_asymmetry, tol.symmetry
            ));
        }
        Ok(report)
    }

    fn perturbed(&self, x: &[Vector3<f64>], amplitude: f64, seed: u64) -> Vec<Vector3<f64>> {
        let term = &self.term;
        let params = *term.params();
        let (xi, dhat) = (params.barrier.thickness, params.barrier.dhat);
        let n = x.len().min(term_vertices(term));
        // the closest (vertex, obstacle point) pair, over a sample of at most 2000 vertices
        let step = n.div_ceil(2000).max(1);
        let mut best: Option<(f64, Vector3<f64>)> = None;
        for v in (0..n).step_by(step) {
            for o in term.obstacles() {
                if let Some((d, dir)) = closest(o, &x[v]) {
                    if best.is_none_or(|(b, _)| d < b) {
                        best = Some((d, dir));
                    }
                }
            }
        }
        let Some((d, dir)) = best else {
            return x.to_vec();
        };
        // move the cloth so its closest vertex is at xi + dhat / 2, then jiggle by up to dhat / 4
        let shift = dir * (d - (xi + 0.5 * dhat));
        let moved: Vec<Vector3<f64>> = x
            .iter()
            .enumerate()
            .map(|(v, p)| if v < n { p + shift } else { *p })
            .collect();
        let mut rng = SplitMix64::new(seed);
        let scale = 0.25 * dhat * (amplitude / 0.05).min(1.0);
        let jiggled: Vec<Vector3<f64>> = moved
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let r = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric());
                if v < n { p + r * scale } else { *p }
            })
            .collect();
        if term.collisions_at(&jiggled).is_ok() {
            jiggled
        } else if term.collisions_at(&moved).is_ok() {
            moved
        } else {
            x.to_vec()
        }
    }
}

fn term_vertices(term: &ContactBarrier) -> usize {
    term.num_cloth_vertices()
}

/// The distance from `p` to an obstacle where it is now and the unit direction from `p` toward the
/// closest point (mesh obstacles: over every triangle).
fn closest(o: &Obstacle, p: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    match &o.shape {
        Shape::Plane { point, normal } => {
            let d = normal.dot(&(p - point));
            Some((d, -normal))
        }
        Shape::Sphere { centre, radius } => {
            let r = p - centre;
            let l = r.norm();
            (l > 0.0).then(|| (l - radius, -r / l))
        }
        Shape::Mesh(m) => {
            let pos = m.positions();
            let mut best: Option<(f64, Vector3<f64>)> = None;
            for t in m.triangles() {
                let q = closest_on_triangle(
                    p,
                    &pos[t[0] as usize],
                    &pos[t[1] as usize],
                    &pos[t[2] as usize],
                );
                let d = (q - p).norm();
                if d > 0.0 && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, (q - p) / d));
                }
            }
            best
        }
    }
}

/// The closest point of triangle `(a, b, c)` to `p` (Ericson, "Real-Time Collision Detection", 5.1.5).
fn closest_on_triangle(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> Vector3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}
