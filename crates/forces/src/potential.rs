//! [`Potential`]: the sum of a model's terms, with its Hessian pattern built once.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::energy::{Energy, Method};
use crate::error::{BuildError, EvalError};
use crate::pattern::{ElementBlocks, HessianPattern, SparseHessian};
use crate::projection::Projection;
use crate::state_dependent::{ActiveSetStats, StepStart};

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

    // --- the state-dependent terms (crate::StateDependent), asked together; the integrators call these
    // and never a term by name.

    /// Whether any term's elements depend on the state (a contact barrier).
    pub fn has_state_dependent(&self) -> bool {
        self.terms.iter().any(|t| t.state_dependent().is_some())
    }

    /// The names of the state-dependent terms, in term order.
    pub fn state_dependent_names(&self) -> Vec<&'static str> {
        self.terms
            .iter()
            .filter(|t| t.state_dependent().is_some())
            .map(|t| t.name())
            .collect()
    }

    /// [`StateDependent::begin_step`](crate::StateDependent::begin_step) of every state-dependent term, in
    /// term order.
    ///
    /// # Errors
    /// The first term's error.
    pub fn begin_step(&mut self, start: &StepStart<'_>) -> Result<(), EvalError> {
        self.check(start.x)?;
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                s.begin_step(start)?;
            }
        }
        Ok(())
    }

    /// Sets the automatic stiffness of every state-dependent term at the step's first iterate `x`:
    /// `extra` is the gradient (N, `3n` entries) of what the step minimises besides the potential
    /// (inertia and external load), `free` the free DOFs (ascending). The rest of the gradient each term
    /// is balanced against (`extra` plus every term that is not state-dependent, zeroed on held DOFs) is
    /// computed only when a term asks for it.
    ///
    /// # Errors
    /// An evaluation error of any term.
    pub fn init_stiffness(
        &mut self,
        x: &[Vector3<f64>],
        extra: &[f64],
        free: &[u32],
    ) -> Result<(), EvalError> {
        self.check(x)?;
        let wants = self
            .terms
            .iter()
            .filter_map(|t| t.state_dependent())
            .any(|s| s.wants_rest_gradient(x));
        let mut rest = Vec::new();
        if wants {
            let mut g = extra.to_vec();
            for t in self.terms.iter().filter(|t| t.state_dependent().is_none()) {
                t.add_gradient(x, &mut g)?;
            }
            rest = vec![0.0; g.len()];
            for &d in free {
                rest[d as usize] = g[d as usize];
            }
        }
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                s.init_stiffness(x, &rest, free)?;
            }
        }
        Ok(())
    }

    /// The largest share of its scripted motion any state-dependent term still has to make in this step.
    pub fn motion_remaining(&self) -> f64 {
        self.terms
            .iter()
            .filter_map(|t| t.state_dependent())
            .map(|s| s.motion_remaining())
            .fold(0.0, f64::max)
    }

    /// Aims every state-dependent term's remaining motion at `share` of what is left
    /// ([`StateDependent::set_motion_target`](crate::StateDependent::set_motion_target)).
    pub fn set_motion_target(&mut self, share: f64) {
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                s.set_motion_target(share);
            }
        }
    }

    /// Adds every state-dependent term's motion gradient (see
    /// [`StateDependent::add_motion_gradient`](crate::StateDependent::add_motion_gradient)) into `g`.
    ///
    /// # Errors
    /// The first term's error.
    pub fn add_motion_gradient(&self, x: &[Vector3<f64>], g: &mut [f64]) -> Result<(), EvalError> {
        self.check(x)?;
        for s in self.terms.iter().filter_map(|t| t.state_dependent()) {
            if s.motion_remaining() > 0.0 {
                s.add_motion_gradient(x, g)?;
            }
        }
        Ok(())
    }

    /// The largest fraction of the step `dx` (one entry per node) every state-dependent term admits, their
    /// geometry `moving` along or not
    /// ([`StateDependent::max_step`](crate::StateDependent::max_step)); 1 without such terms.
    ///
    /// # Errors
    /// The first term's error.
    pub fn max_step(
        &self,
        x: &[Vector3<f64>],
        dx: &[Vector3<f64>],
        moving: bool,
    ) -> Result<f64, EvalError> {
        self.check(x)?;
        let mut t = 1.0f64;
        for s in self.terms.iter().filter_map(|t| t.state_dependent()) {
            t = t.min(s.max_step(x, dx, moving)?);
        }
        Ok(t)
    }

    /// Every state-dependent term's carried initial guess in turn
    /// ([`StateDependent::carry`](crate::StateDependent::carry)); whether every term with motion left
    /// admits the path to it.
    ///
    /// # Errors
    /// The first term's error.
    pub fn carry(
        &self,
        x_n: &[Vector3<f64>],
        guess: &mut [Vector3<f64>],
        free: &[bool],
    ) -> Result<bool, EvalError> {
        let mut admitted = true;
        for s in self.terms.iter().filter_map(|t| t.state_dependent()) {
            if s.motion_remaining() > 0.0 {
                admitted &= s.carry(x_n, guess, free)?;
            }
        }
        Ok(admitted)
    }

    /// Places every state-dependent term's geometry at the trial fraction `alpha` of the current step.
    pub fn set_trial(&mut self, alpha: f64) {
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                s.set_trial(alpha);
            }
        }
    }

    /// Commits the accepted fraction `alpha`, the new iterate being `x`.
    ///
    /// # Errors
    /// The first term's error.
    pub fn accept(&mut self, alpha: f64, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                s.accept(alpha, x)?;
            }
        }
        Ok(())
    }

    /// Re-lags every state-dependent term at the converged `x`; whether any did (solve again).
    ///
    /// # Errors
    /// The first term's error.
    pub fn relag(&mut self, x: &[Vector3<f64>]) -> Result<bool, EvalError> {
        let mut any = false;
        for t in &mut self.terms {
            if let Some(s) = t.state_dependent_mut() {
                any |= s.relag(x)?;
            }
        }
        Ok(any)
    }

    /// The state-dependent terms' statistics taken together; `None` without such terms.
    pub fn active_stats(&self) -> Option<ActiveSetStats> {
        self.terms
            .iter()
            .filter_map(|t| t.state_dependent())
            .map(|s| s.stats())
            .reduce(ActiveSetStats::merge)
    }

    /// [`StateDependent::persistent`](crate::StateDependent::persistent) of every state-dependent term, in
    /// term order, each preceded by its length: `[len_0, data_0.., len_1, data_1..]`; empty for a
    /// potential without state-dependent terms.
    pub fn persistent_state(&self) -> Vec<f64> {
        let mut out = Vec::new();
        for s in self.terms.iter().filter_map(|t| t.state_dependent()) {
            let d = s.persistent();
            out.push(d.len() as f64);
            out.extend(d);
        }
        out
    }

    /// Restores what [`Potential::persistent_state`] returned. An empty slice leaves every term as it is
    /// (a checkpoint written before terms stored anything).
    ///
    /// # Errors
    /// [`EvalError::LengthMismatch`] if `data` does not split into one block per state-dependent term.
    pub fn restore_persistent_state(&mut self, data: &[f64]) -> Result<(), EvalError> {
        if data.is_empty() {
            return Ok(());
        }
        let mut rest = data;
        for t in &mut self.terms {
            let name = t.name();
            let Some(s) = t.state_dependent_mut() else {
                continue;
            };
            let bad = |found: usize, expected: usize| EvalError::LengthMismatch {
                term: name,
                what: "persistent state",
                found,
                expected,
            };
            let len = rest
                .first()
                .filter(|l| l.fract() == 0.0 && **l >= 0.0 && **l <= rest.len() as f64 - 1.0)
                .map(|&l| l as usize)
                .ok_or_else(|| bad(rest.len(), 1))?;
            s.restore_persistent(&rest[1..1 + len])?;
            rest = &rest[1 + len..];
        }
        if rest.is_empty() {
            Ok(())
        } else {
            Err(EvalError::LengthMismatch {
                term: "potential",
                what: "persistent state",
                found: data.len(),
                expected: data.len() - rest.len(),
            })
        }
    }

    /// Whether `x` is admissible for every state-dependent term.
    ///
    /// # Errors
    /// The first term's [`EvalError::Inadmissible`].
    pub fn check_admissible(&self, x: &[Vector3<f64>]) -> Result<(), EvalError> {
        self.check(x)?;
        for s in self.terms.iter().filter_map(|t| t.state_dependent()) {
            s.check_admissible(x)?;
        }
        Ok(())
    }
}
