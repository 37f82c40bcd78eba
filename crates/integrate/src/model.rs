//! [`Model`]: lumped masses, the elastic potential, gravity, drag, external fields and pins.

use std::fmt;

use drape_forces::{EvalError, Potential, TermValue};
use nalgebra::Vector3;

use crate::error::{IntegrateError, non_negative};
use crate::field::ForceField;
use crate::linear::{FactorInfo, ReducedSystem};
use crate::pins::Pins;
use crate::state::State;

/// The energies of a state (J).
#[derive(Clone, Debug, PartialEq)]
pub struct Energies {
    /// Kinetic energy `sum 1/2 m_i |v_i|^2`.
    pub kinetic: f64,
    /// Each term of the potential, in term order.
    pub terms: Vec<TermValue>,
    /// The sum of the internal terms (those invariant under rigid motion, [`drape_forces::Energy::is_internal`]):
    /// the elastic energy.
    pub elastic: f64,
    /// The sum of the potential's external terms (a [`drape_energy::Gravity`] term, a user's external
    /// potential): energies of position that a rigid motion changes, so not elastic. 0 for most models.
    pub external: f64,
    /// Gravity's potential `-sum m_i g . x_i` (relative to the origin of coordinates), from
    /// [`Model::with_gravity`].
    pub gravity: f64,
    /// `kinetic + elastic + external + gravity`. Drag and fields are not potentials and are not included;
    /// with no drag, no fields and fixed pins an exact integrator conserves it.
    pub total: f64,
}

/// The explicit-run energy monitor: the reference state of the run, kept by the model.
#[derive(Clone, Debug)]
pub(crate) struct Monitor {
    pub x0: Vec<Vector3<f64>>,
    pub energy0: f64,
    pub scale: f64,
    pub critical_dt: Option<f64>,
}

/// What is simulated: per-vertex lumped masses `m_i` (kg), the elastic [`Potential`] `E(x)` (the sum of
/// the model's energy terms), uniform gravity `g` (m/s^2), linear air drag `a` (N s/m per vertex), external
/// force fields and pins.
///
/// The equations of motion are `M x'' = -grad E(x) + M g - a x' + f_fields(x, x', t)` on the free vertices;
/// pinned vertices follow their prescribed motion. Gravity is the model's own load, not a term of the
/// potential, so that a static solve can scale it ([`crate::solve_static_with_load_scale`]); its potential
/// `-sum m g . x` appears in [`Energies::gravity`].
///
/// Drag is **per vertex** (N s/m, the same convention as drape-springs): the force on vertex `i` is
/// `-a v_i`, whatever its mass. The implicit integrators treat it implicitly, as the dissipation
/// potential `a / (2h) |x - x_n|^2`.
///
/// The model also keeps what must be built once per model: the free-DOF pattern of the linear system
/// and its symbolic Cholesky analysis (built on the first implicit step), and a step counter used to
/// name the step in errors.
pub struct Model {
    masses: Vec<f64>,
    potential: Potential,
    gravity: Vector3<f64>,
    drag: f64,
    fields: Vec<Box<dyn ForceField>>,
    pins: Pins,
    system: Option<ReducedSystem>,
    /// `SolverKind::Auto`'s choice, fixed by the caller (`Some(true)`: Cholesky).
    auto_choice: Option<bool>,
    /// `SolverKind::Auto`'s own first choice, kept when the reduced system is rebuilt (a pin let go).
    auto_made: Option<bool>,
    steps: usize,
    pub(crate) monitor: Option<Monitor>,
}

impl fmt::Debug for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Model")
            .field("num_vertices", &self.masses.len())
            .field(
                "terms",
                &self
                    .potential
                    .terms()
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>(),
            )
            .field("gravity", &self.gravity)
            .field("drag", &self.drag)
            .field(
                "fields",
                &self.fields.iter().map(|t| t.name()).collect::<Vec<_>>(),
            )
            .field("pins", &self.pins.len())
            .finish()
    }
}

impl Model {
    /// A model with masses `masses` (kg, one per vertex, each finite and `> 0`) and the potential
    /// `potential`; no gravity, no drag, no fields, no pins.
    ///
    /// **Nodes beyond the vertices.** The potential's unknowns are *nodes* of three DOFs each. The first
    /// `masses.len()` are the mesh vertices; a potential with more nodes than masses (a midedge shell, whose
    /// director nodes follow the vertices, see docs/architecture.md) makes the extra nodes **director
    /// nodes**: massless, without drag or loads, their component `x` the director angle (rad) and their
    /// components `y`, `z` unused, held by structural pins ([`crate::Components::YZ`]) so that every linear
    /// system eliminates them. The model's states then carry one entry per node ([`Model::state`]).
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] when there are more masses than the potential has nodes,
    /// [`IntegrateError::InvalidParameter`] for a mass that is not finite and positive.
    pub fn new(masses: Vec<f64>, potential: Potential) -> Result<Model, IntegrateError> {
        if masses.len() > potential.num_vertices() || masses.is_empty() {
            return Err(IntegrateError::SizeMismatch {
                what: "masses",
                found: masses.len(),
                expected: potential.num_vertices(),
                fix: "give one mass per vertex of the mesh the potential was built on",
            });
        }
        if let Some(&m) = masses.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
            return Err(IntegrateError::InvalidParameter {
                parameter: "vertex mass",
                value: m,
                allowed: "finite and > 0 kg (a pinned vertex still needs a mass)",
            });
        }
        let n = masses.len();
        let mut model = Model {
            masses,
            potential,
            gravity: Vector3::zeros(),
            drag: 0.0,
            fields: Vec::new(),
            pins: Pins::none(n),
            system: None,
            auto_choice: None,
            auto_made: None,
            steps: 0,
            monitor: None,
        };
        model.pins = model.with_structural_pins(Pins::none(n))?;
        Ok(model)
    }

    /// `pins` (on the vertices or on every node) extended to every node, with the director nodes' unused
    /// components held. A pin the caller put on a director node (a clamped edge) gains `y` and `z`.
    fn with_structural_pins(&self, pins: Pins) -> Result<Pins, IntegrateError> {
        let (n, nodes) = (self.masses.len(), self.num_nodes());
        if nodes == n && pins.num_vertices() == n {
            return Ok(pins); // no director nodes: the pins as given, anchors included
        }
        pins.extended(nodes, n)
    }

    /// A state at rest at the vertex positions `x` (one per vertex), with every director at 0, at
    /// `t = 0`: the start of a run on this model.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] unless `x` has one position per vertex (or per node).
    pub fn state(&self, x: Vec<Vector3<f64>>) -> Result<State, IntegrateError> {
        let (n, nodes) = (self.masses.len(), self.num_nodes());
        if x.len() != n && x.len() != nodes {
            return Err(IntegrateError::SizeMismatch {
                what: "positions",
                found: x.len(),
                expected: n,
                fix: "give one position per vertex of the mesh the model was built on",
            });
        }
        let mut x = x;
        x.resize(nodes, Vector3::zeros());
        Ok(State::new(x))
    }

    /// The number of nodes: the vertices, then the director nodes (if any).
    pub fn num_nodes(&self) -> usize {
        self.potential.num_vertices()
    }

    /// Whether the model has unknowns beyond vertex positions (massless director nodes).
    pub fn has_directors(&self) -> bool {
        self.num_nodes() > self.masses.len()
    }

    /// The mass of node `i` (kg): the vertex's lumped mass, 0 for a director node.
    #[inline]
    pub fn node_mass(&self, i: usize) -> f64 {
        self.masses.get(i).copied().unwrap_or(0.0)
    }

    /// The drag coefficient of node `i` (N s/m): the model's drag on a vertex, 0 on a director node.
    #[inline]
    pub fn node_drag(&self, i: usize) -> f64 {
        if i < self.masses.len() {
            self.drag
        } else {
            0.0
        }
    }

    /// The same model under uniform gravity `g` (m/s^2): the load `m_i g` on every vertex.
    ///
    /// This is one of two ways to apply gravity; the other is a [`drape_energy::Gravity`] term in the
    /// potential. Use one: a model with both is refused by its first step or static solve
    /// ([`IntegrateError::GravityTwice`]). The model's own gravity is the one a static solve can ramp
    /// ([`crate::solve_static_with_load_scale`]) and is reported apart from the elastic energy
    /// ([`Energies::gravity`]).
    pub fn with_gravity(mut self, g: Vector3<f64>) -> Self {
        self.gravity = g;
        self
    }

    /// The same model with air drag `-a v_i` (N) on every vertex, `a` in N s/m.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidParameter`] unless `a` is finite and `>= 0`.
    pub fn with_drag(mut self, a: f64) -> Result<Self, IntegrateError> {
        self.drag = non_negative("drag", a)?;
        Ok(self)
    }

    /// The same model with one more external force field.
    pub fn with_field(mut self, field: Box<dyn ForceField>) -> Self {
        self.fields.push(field);
        self
    }

    /// The same model with these pins (replacing any earlier ones). Pins are built on the mesh's vertex
    /// count (or on the model's node count, to hold a director node: a clamped edge); the director nodes'
    /// structural pins are added here.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] when the pins were built for another vertex count.
    pub fn with_pins(mut self, pins: Pins) -> Result<Self, IntegrateError> {
        self.pins = self.with_structural_pins(pins)?;
        self.system = None;
        Ok(self)
    }

    /// The number of vertices (the nodes that carry mass; see [`Model::num_nodes`]).
    pub fn num_vertices(&self) -> usize {
        self.masses.len()
    }

    /// The lumped masses (kg).
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }

    /// The elastic potential.
    pub fn potential(&self) -> &Potential {
        &self.potential
    }

    /// The elastic potential, mutably (its evaluation buffers).
    pub fn potential_mut(&mut self) -> &mut Potential {
        &mut self.potential
    }

    /// Gravity (m/s^2).
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Drag (N s/m per vertex).
    pub fn drag(&self) -> f64 {
        self.drag
    }

    /// The external fields.
    pub fn fields(&self) -> &[Box<dyn ForceField>] {
        &self.fields
    }

    /// The pins.
    pub fn pins(&self) -> &Pins {
        &self.pins
    }

    /// The pins, mutably (to set their anchors explicitly).
    pub fn pins_mut(&mut self) -> &mut Pins {
        &mut self.pins
    }

    /// The number of steps taken since the model was built or [`Model::reset_run`] was called; the
    /// index of the next step, used to name the step in errors.
    pub fn steps_taken(&self) -> usize {
        self.steps
    }

    /// Starts a new run: the step counter, the explicit energy monitor and the pins' anchors are reset
    /// (the next step sets the anchors from its state). The symbolic factorisation is kept.
    pub fn reset_run(&mut self) {
        self.steps = 0;
        self.monitor = None;
        let restarted = self.pins.restarted();
        if restarted.free_dofs() != self.pins.free_dofs() {
            // a pin released during the last run holds again: the free set changed
            self.drop_system();
        }
        self.pins = restarted;
    }

    /// The size of the reduced (free-DOF) linear system: the number of free DOFs.
    pub fn free_dofs(&self) -> usize {
        self.pins.free_dofs().len()
    }

    /// The reduced (free-DOF) linear system's dimension and stored upper-triangle entries, building its
    /// pattern if it has not been built yet.
    pub fn linear_system_size(&mut self) -> (usize, usize) {
        let (system, ..) = self.system_and_potential();
        (system.dim(), system.nnz())
    }

    /// The time the ordering and symbolic Cholesky analysis took, once it has run (on the first
    /// implicit step with the Cholesky solver).
    pub fn symbolic_time(&self) -> Option<std::time::Duration> {
        self.factor_info().map(|i| i.analysis_time)
    }

    /// The last Cholesky analysis's ordering, sizes and time, once one has run.
    pub fn factor_info(&self) -> Option<FactorInfo> {
        self.system.as_ref().and_then(|s| s.info())
    }

    /// Drops the reduced system (the free set changed; the next implicit step rebuilds it). What
    /// [`crate::SolverKind::Auto`] picked survives: it is chosen once per model.
    fn drop_system(&mut self) {
        if let Some(picked) = self.system.as_ref().and_then(ReducedSystem::auto_picked) {
            self.auto_made = Some(picked);
        }
        self.system = None;
    }

    /// Fixes what [`crate::SolverKind::Auto`] picks on this model (`true`: Cholesky, `false`: PCG),
    /// whatever the memory: a resumed run keeps the choice of the run it continues (the memory
    /// available may differ), so that it repeats it bit for bit. The prediction is still made and
    /// reported, with [`crate::AutoInfo::kept`] set.
    pub fn set_auto_choice(&mut self, cholesky: bool) {
        self.auto_choice = Some(cholesky);
        if let Some(s) = self.system.as_mut() {
            s.force_auto(cholesky, true);
        }
    }

    /// Forgets the held Cholesky factor (the symbolic analysis stays), so that the next implicit solve
    /// factors afresh. With [`crate::SolverKind::ReusedCholesky`] a step depends on the factor it
    /// inherits; a driver that checkpoints calls this at every checkpoint, so that a run resumed there
    /// (with no factor) repeats the uninterrupted run bit for bit.
    pub fn drop_factor(&mut self) {
        if let Some(s) = self.system.as_mut() {
            s.drop_factor();
        }
    }

    /// The energies of `state`.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] for a state of another size, [`IntegrateError::Eval`] when a term
    /// cannot be evaluated.
    pub fn energies(&mut self, state: &State) -> Result<Energies, IntegrateError> {
        self.check_state(state)?;
        let terms = self.potential.term_values(&state.x)?;
        let (mut elastic, mut external) = (0.0, 0.0);
        for (value, term) in terms.iter().zip(self.potential.terms()) {
            if term.is_internal() {
                elastic += value.energy;
            } else {
                external += value.energy;
            }
        }
        let kinetic = self.kinetic_energy(&state.v);
        let gravity = self.gravity_energy(&state.x);
        Ok(Energies {
            kinetic,
            terms,
            elastic,
            external,
            gravity,
            total: kinetic + elastic + external + gravity,
        })
    }

    /// The index and name of a term of the potential that is itself gravity (a
    /// [`drape_energy::Gravity`] wrapped in any adapter: an external term named `"gravity"`).
    pub fn gravity_term(&self) -> Option<(usize, &'static str)> {
        self.potential
            .terms()
            .iter()
            .position(|t| !t.is_internal() && t.name() == "gravity")
            .map(|i| (i, self.potential.terms()[i].name()))
    }

    /// Refuses a model that applies gravity twice: through [`Model::with_gravity`] and through a
    /// `Gravity` term of its potential. Each alone is a complete load; both would double the weight.
    pub(crate) fn check_loads(&self) -> Result<(), IntegrateError> {
        match self.gravity_term() {
            Some((term, _)) if self.gravity != Vector3::zeros() => {
                Err(IntegrateError::GravityTwice {
                    term,
                    g: [self.gravity.x, self.gravity.y, self.gravity.z],
                })
            }
            _ => Ok(()),
        }
    }

    /// `sum 1/2 m_i |v_i|^2` (J).
    pub fn kinetic_energy(&self, v: &[Vector3<f64>]) -> f64 {
        v.iter()
            .zip(&self.masses)
            .map(|(v, m)| 0.5 * m * v.norm_squared())
            .sum()
    }

    /// `-sum m_i g . x_i` (J).
    pub fn gravity_energy(&self, x: &[Vector3<f64>]) -> f64 {
        -x.iter()
            .zip(&self.masses)
            .map(|(x, m)| m * self.gravity.dot(x))
            .sum::<f64>()
    }

    pub(crate) fn check_state(&self, state: &State) -> Result<(), IntegrateError> {
        let n = self.num_nodes();
        for (what, found) in [
            ("state positions", state.x.len()),
            ("state velocities", state.v.len()),
        ] {
            if found != n {
                return Err(IntegrateError::SizeMismatch {
                    what,
                    found,
                    expected: n,
                    fix: "use a state of the mesh the model was built on (Model::state builds one)",
                });
            }
        }
        Ok(())
    }

    /// Checks the state, releases the pins due at `state.t` and sets the anchors of the others before a
    /// step; returns the step index.
    ///
    /// A release changes the free set: the reduced system (pattern, `src` map, symbolic Cholesky) is
    /// dropped here and rebuilt by the next implicit step; everything else that depends on the free set
    /// (Newton's buffers, the explicit loop, the Baraff-Witkin right-hand side) reads it afresh each step.
    pub(crate) fn begin_step(&mut self, state: &State, dt: f64) -> Result<usize, IntegrateError> {
        crate::error::positive("dt", dt)?;
        self.check_state(state)?;
        self.check_loads()?;
        state.check_finite(Some(self.steps))?;
        if self.pins.release_due(state.t, dt) {
            self.drop_system();
        }
        self.pins.ensure_anchors(&state.x, state.t)?;
        Ok(self.steps)
    }

    /// Counts a completed step.
    pub(crate) fn end_step(&mut self) {
        self.steps += 1;
    }

    /// `f = scale (M g + fields(x, v, t))` (N), `3 nodes` entries, overwritten (zero on director nodes).
    pub(crate) fn external_force(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        t: f64,
        scale: f64,
        f: &mut [f64],
    ) {
        f.fill(0.0);
        for (i, m) in self.masses.iter().enumerate() {
            for k in 0..3 {
                f[3 * i + k] = m * self.gravity[k];
            }
        }
        let n = self.masses.len();
        for field in &self.fields {
            field.add_force(&x[..n], &v[..n], t, &mut f[..3 * n]);
        }
        if scale != 1.0 {
            f.iter_mut().for_each(|v| *v *= scale);
        }
    }

    /// The first non-finite entry of a field's force, as an error naming the field.
    pub(crate) fn check_external(
        &self,
        f: &[f64],
        step: Option<usize>,
    ) -> Result<(), IntegrateError> {
        if let Some(k) = f.iter().position(|v| !v.is_finite()) {
            let names: Vec<_> = self.fields.iter().map(|f| f.name()).collect();
            return Err(IntegrateError::NonFinite {
                step,
                vertex: k / 3,
                term: if names.is_empty() {
                    "gravity".into()
                } else {
                    format!("external fields ({})", names.join(", "))
                },
            });
        }
        Ok(())
    }

    /// The reduced system, built on first use; with the potential borrowed alongside.
    pub(crate) fn system_and_potential(
        &mut self,
    ) -> (&mut ReducedSystem, &mut Potential, &Pins, &[f64]) {
        if self.system.is_none() {
            let mut system = ReducedSystem::new(self.potential.pattern(), &self.pins);
            if let Some(c) = self.auto_choice {
                system.force_auto(c, true);
            } else if let Some(c) = self.auto_made {
                system.force_auto(c, false);
            }
            self.system = Some(system);
        }
        (
            self.system.as_mut().expect("built above"),
            &mut self.potential,
            &self.pins,
            &self.masses,
        )
    }
}

/// An evaluation error met during step `step`, as an [`IntegrateError`]: a non-finite element becomes
/// [`IntegrateError::NonFinite`] naming the element's first vertex and the term.
pub(crate) fn eval_error(e: EvalError, step: Option<usize>) -> IntegrateError {
    match e {
        EvalError::NonFinite {
            term,
            element,
            vertices,
            what,
        } => IntegrateError::NonFinite {
            step,
            vertex: vertices.first().copied().unwrap_or(0) as usize,
            term: format!("{term} (element {element}, vertices {vertices:?}, non-finite {what})"),
        },
        EvalError::Inadmissible { term, reason, .. } => IntegrateError::Inadmissible {
            step,
            reason: format!("{term}: {reason}"),
        },
        other => IntegrateError::Eval(other),
    }
}
