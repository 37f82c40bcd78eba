//! [`Potential`]: the sum of a model's terms, with its Hessian pattern built once.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::energy::{Energy, Method};
use crate::error::{BuildError, EvalError};
use crate::pattern::{ElementBlocks, HessianPattern, SparseHessian};
use crate::projection::Projection;

/// One term's share of an evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TermValue {
    /// The term's kind.
    pub name: &'static str,
    /// How it was differentiated.
    pub method: Method,
    /// Its energy (J).
    pub energy: f64,
}

/// The result of [`Potential::gradient_hessian`], borrowed from the potential's buffers.
#[derive(Debug)]
pub struct Evaluation<'a> {
    /// The total energy (J): the sum of the term energies in term order.
    pub energy: f64,
    /// The gradient (N), `3n` entries; minus the force.
    pub gradient: &'a [f64],
    /// The Hessian (N/m), upper triangle.
    pub hessian: &'a SparseHessian,
    /// How many element Hessians the projection changed, over all terms.
    pub projected: usize,
}

/// The total potential energy of a model: the sum of its terms, each with its own differentiation
/// method, over `n` vertices.
///
/// The Hessian pattern is the union of all terms' stencils, built once by [`Potential::new`]; each
/// evaluation refills the values in place and allocates nothing proportional to the mesh. Terms are
/// evaluated one after the other in the order given (each in parallel inside), and the energies are added
/// in that order, so totals are identical on any number of threads.
pub struct Potential {
    num_vertices: usize,
    terms: Vec<Box<dyn Energy>>,
    blocks: Vec<ElementBlocks>,
    hessian: SparseHessian,
    gradient: Vec<f64>,
    term_energies: Vec<f64>,
}

impl std::fmt::Debug for Potential {
    /// The size, each term's name and method, and the Hessian pattern's size (not the buffers).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Potential")
            .field("num_vertices", &self.num_vertices)
            .field(
                "terms",
                &self
                    .terms
                    .iter()
                    .map(|t| (t.name(), t.method()))
                    .collect::<Vec<_>>(),
            )
            .field("hessian_nnz", &self.hessian.pattern().nnz())
            .finish()
    }
}

impl Potential {
    /// The sum of `terms` on a mesh of `num_vertices` vertices.
    ///
    /// # Errors
    /// [`BuildError::VertexOutOfRange`] when a term references a vertex `>= num_vertices`;
    /// [`BuildError::PatternTooLarge`] for a pattern beyond `u32` indices.
    pub fn new(num_vertices: usize, terms: Vec<Box<dyn Energy>>) -> Result<Potential, BuildError> {
        let refs: Vec<&dyn Energy> = terms.iter().map(|t| t.as_ref()).collect();
        let (pattern, blocks) = HessianPattern::build(num_vertices, &refs)?;
        let hessian = SparseHessian::zeros(Arc::new(pattern));
        let term_energies = vec![0.0; terms.len()];
        Ok(Potential {
            num_vertices,
            terms,
            blocks,
            hessian,
            gradient: vec![0.0; 3 * num_vertices],
            term_energies,
        })
    }

    /// The number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// The terms, in evaluation order.
    pub fn terms(&self) -> &[Box<dyn Energy>] {
        &self.terms
    }

    /// The Hessian pattern.
    pub fn pattern(&self) -> &HessianPattern {
        self.hessian.pattern()
    }

    /// The shared Hessian pattern (for a solver's symbolic factorisation, done once).
    pub fn pattern_arc(&self) -> &Arc<HessianPattern> {
        self.hessian.pattern_arc()
    }

    fn check(&self, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        if x.len() != self.num_vertices {
            return Err(EvalError::LengthMismatch {
                term: "potential",
                what: "positions",
                expected: self.num_vertices,
                found: x.len(),
            });
        }
        Ok(())
    }

    /// The total energy.
    pub fn value(&self, x: &[Vector3<f64>]) -> Result<f64, EvalError> {
        self.check(x)?;
        let mut total = 0.0;
        for t in &self.terms {
            total += t.value(x)?;
        }
        Ok(total)
    }

    /// Each term's energy, in term order (diagnostics).
    pub fn term_values(&self, x: &[Vector3<f64>]) -> Result<Vec<TermValue>, EvalError> {
        self.check(x)?;
        self.terms
            .iter()
            .map(|t| {
                Ok(TermValue {
                    name: t.name(),
                    method: t.method(),
                    energy: t.value(x)?,
                })
            })
            .collect()
    }

    /// Adds the gradient into `gradient` (`3n` entries) and returns the total energy.
    pub fn add_gradient(&self, x: &[Vector3<f64>], gradient: &mut [f64]) -> Result<f64, EvalError> {
        self.check(x)?;
        let mut total = 0.0;
        for t in &self.terms {
            total += t.add_gradient(x, gradient)?;
        }
        Ok(total)
    }

    /// The total energy and the gradient, in the potential's own buffer.
    pub fn gradient(&mut self, x: &[Vector3<f64>]) -> Result<(f64, &[f64]), EvalError> {
        self.check(x)?;
        self.gradient.fill(0.0);
        let mut total = 0.0;
        for (t, e) in self.terms.iter().zip(&mut self.term_energies) {
            *e = t.add_gradient(x, &mut self.gradient)?;
            total += *e;
        }
        Ok((total, &self.gradient))
    }

    /// Energy, gradient and Hessian (each element Hessian projected as asked), refilled in place.
    pub fn gradient_hessian(
        &mut self,
        x: &[Vector3<f64>],
        projection: Projection,
    ) -> Result<Evaluation<'_>, EvalError> {
        self.check(x)?;
        self.gradient.fill(0.0);
        self.hessian.fill_zero();
        let mut total = 0.0;
        let mut projected = 0;
        for ((t, blocks), e) in self
            .terms
            .iter()
            .zip(&self.blocks)
            .zip(&mut self.term_energies)
        {
            let sink = self
                .hessian
                .sink(t.name(), blocks)
                .expect("the potential pairs each term with offsets on its own pattern");
            let stats = t.add_hessian(x, &mut self.gradient, sink, projection)?;
            *e = stats.energy;
            total += stats.energy;
            projected += stats.projected;
        }
        Ok(Evaluation {
            energy: total,
            gradient: &self.gradient,
            hessian: &self.hessian,
            projected,
        })
    }

    /// The term energies of the last [`Potential::gradient`] or [`Potential::gradient_hessian`] call.
    pub fn last_term_energies(&self) -> &[f64] {
        &self.term_energies
    }
}
