//! Terms whose elements depend on the state: the one notion of contact that the integrators know.
//!
//! Every other term of drape has a fixed element set, read once when the Hessian pattern is built. A
//! contact barrier does not: which pairs of primitives are close changes with every Newton iterate, and
//! its energy is infinite past a surface, so a line search that merely backtracks on the energy could
//! still step *through* an obstacle between two trial points. Such a term therefore says two more things
//! about itself, through [`StateDependent`], and the integrators ask them of every term alike (they never
//! name a term):
//!
//! * **how its element set is rebuilt from the state.** Its elements (collisions) are found afresh from
//!   the positions at every evaluation, so `value`, `add_gradient` and `add_hessian` stay pure functions
//!   of `x`, whoever calls them (Newton, a derivative check, a notebook). What the term may couple is
//!   fixed, though, so the Hessian pattern stays fixed: its [`Energy::num_elements`] and
//!   [`Energy::element_vertices`] are its *coupling stencils* (the cloth's triangles or vertices), and
//!   each collision is written into the blocks of one stencil that holds all of its nodes;
//! * **how far a step may go.** [`StateDependent::max_step`] is the line-search filter: the largest
//!   fraction of a Newton step along which every state stays admissible (continuous collision detection),
//!   inside which the backtracking line search then runs.
//!
//! A state-dependent term may also carry what is frozen over a step (lagged friction) and geometry of its
//! own that moves on a script within the step (an obstacle). Both are told through
//! [`StateDependent::begin_step`]; the motion is a homotopy parameter `s` from 0 (the geometry's pose at
//! the step's start) to 1 (its pose at the step's end) that Newton advances with its line search, so that a
//! moving obstacle is checked along its path too and never jumps through the cloth (see
//! docs/architecture.md, "State-dependent terms").

use std::fmt;

use nalgebra::Vector3;

use crate::error::EvalError;

/// The start of a time step or of a static load increment, as a state-dependent term is told it.
#[derive(Clone, Copy)]
pub struct StepStart<'a> {
    /// The nodes at the start (m): an admissible state (the previous step's end, or a checked start).
    pub x: &'a [Vector3<f64>],
    /// The time at the start (s).
    pub t: f64,
    /// The time step (s); `None` for a static increment.
    pub h: Option<f64>,
    /// The scheme's end velocity as a function of the end positions, `v(x) = (x - z) / tau`: `z` (m,
    /// one per node) is the combination of earlier states the scheme subtracts, `x_n` for backward Euler and
    /// `(4 x_n - x_{n-1}) / 3` for BDF2. Unused by a static increment (`z = x`).
    pub z: &'a [Vector3<f64>],
    /// `z` as weights on earlier times, `[(w_j, t_j)]` with `sum w_j = 1` (backward Euler `[(1, t_n)]`,
    /// BDF2 `[(4/3, t_n), (-1/3, t_{n-1})]`), so that a term forms the same combination of its own
    /// geometry's poses and measures slip against a moving obstacle with the cloth's own velocity formula.
    pub z_times: &'a [(f64, f64)],
    /// `tau` (s): `h` for backward Euler, `2h/3` for BDF2; 1 for a static increment.
    pub tau: f64,
    /// `alpha` (1/s^2), the weight of the mass term `alpha/2 |x - x_pred|_M^2` in the potential Newton
    /// minimises: `1/h^2` for backward Euler, `9/(4 h^2)` for BDF2, 0 for a static increment. drape's
    /// potential is IPC's divided by `h^2` (IPC weighs the mass term 1 and the elastic energy `h^2`), so a
    /// stiffness rule written for IPC's scaling multiplies its masses by `alpha`.
    pub inertia: f64,
}

impl fmt::Debug for StepStart<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("StepStart")
            .field("nodes", &self.x.len())
            .field("t", &self.t)
            .field("h", &self.h)
            .field("z_times", &self.z_times)
            .field("tau", &self.tau)
            .field("inertia", &self.inertia)
            .finish()
    }
}

/// What a state-dependent term reports about its element set (for summaries and progress bars).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveSetStats {
    /// Elements active at the last accepted state (collisions closer than the activation distance).
    pub active: usize,
    /// The largest number active at any accepted state since the step began.
    pub max_active: usize,
    /// The smallest distance (m) between a pair of primitives at any accepted state since the step began,
    /// counted from the surface (so `thickness` is the bound it must stay above); `inf` with no pair
    /// within reach.
    pub min_distance: f64,
    /// The term's stiffness at the end of the step (kappa, the barrier's weight; J per unit barrier).
    pub stiffness: f64,
    /// How many times the stiffness was raised since the step began (IPC's update when a distance
    /// becomes tiny).
    pub stiffness_updates: usize,
}

impl ActiveSetStats {
    /// The statistics of two terms taken together.
    pub fn merge(self, o: ActiveSetStats) -> ActiveSetStats {
        ActiveSetStats {
            active: self.active + o.active,
            max_active: self.max_active + o.max_active,
            min_distance: self.min_distance.min(o.min_distance),
            stiffness: self.stiffness.max(o.stiffness),
            stiffness_updates: self.stiffness_updates + o.stiffness_updates,
        }
    }
}

/// The notion of a term whose elements depend on the state (module documentation): what Newton asks
/// of it besides its energy. Every method has the caller's side of the contract in its documentation;
/// the integrators call them in this order per step:
///
/// 1. [`begin_step`](Self::begin_step) once, at the admissible start state;
/// 2. [`init_stiffness`](Self::init_stiffness) at the first Newton iterate of the step;
/// 3. per Newton iteration: the energy and derivatives at the iterate (with
///    [`add_motion_gradient`](Self::add_motion_gradient) while [`motion_remaining`](Self::motion_remaining)
///    is positive), [`max_step`](Self::max_step) for the direction, [`set_trial`](Self::set_trial)
///    before each trial energy of the line search, [`accept`](Self::accept) for the accepted fraction;
/// 4. [`relag`](Self::relag) after a converged solve, which may ask for another solve.
pub trait StateDependent: Send + Sync {
    /// Begins a step (or a static increment) at `start`: moves the term's own geometry to its pose at
    /// `start.t` (motion parameter `s = 0`) and aims it at the pose at `start.t + h`, freezes what is lagged
    /// over the step, and resets the step's statistics.
    ///
    /// # Errors
    /// [`EvalError::Inadmissible`] when `start.x` is not admissible (a vertex at or inside an obstacle),
    /// naming the primitives.
    fn begin_step(&mut self, start: &StepStart<'_>) -> Result<(), EvalError>;

    /// Whether [`init_stiffness`](Self::init_stiffness) wants the rest of the objective's gradient at
    /// `x` (an automatic stiffness with an active element): the caller computes that gradient only then.
    fn wants_rest_gradient(&self, _x: &[Vector3<f64>]) -> bool {
        false
    }

    /// Sets an automatic stiffness at the step's first iterate `x` from `rest`, the gradient (N, `3 nodes`
    /// entries) of everything else the step minimises, and the DOFs that are free (`free`, ascending),
    /// as IPC balances the barrier against the other forces. Called at the first iterate of every step,
    /// with `rest` empty when [`wants_rest_gradient`](Self::wants_rest_gradient) said no.
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated at `x`.
    fn init_stiffness(
        &mut self,
        _x: &[Vector3<f64>],
        _rest: &[f64],
        _free: &[u32],
    ) -> Result<(), EvalError> {
        Ok(())
    }

    /// The share of the step's scripted motion of the term's own geometry still to be made toward its
    /// current target (`1 - s` unless [`set_motion_target`](Self::set_motion_target) set a nearer one), in
    /// `[0, 1]`; 0 when it has none or has arrived. Newton does not declare a step converged while any
    /// term's motion remains.
    fn motion_remaining(&self) -> f64 {
        0.0
    }

    /// Aims the rest of the motion at a share of what is left: the geometry's target becomes `s + share
    /// (1 - s)` (1 with `share = 1`), and [`motion_remaining`](Self::motion_remaining), the step bound
    /// with `moving`, [`carry`](Self::carry) and [`set_trial`](Self::set_trial) all refer to that target,
    /// so an integrator can make the motion in increments with a converged solve after each. Default:
    /// nothing (a term without motion).
    fn set_motion_target(&mut self, _share: f64) {}

    /// Adds to `g` (`3 nodes` entries) the first-order change of the term's gradient if its geometry made
    /// the rest of its motion: `(d grad / d s) (1 - s)` at `x`. Newton solves `H dx = -(g + that)`, so the
    /// cloth's step already moves with an obstacle that pushes it.
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated at `x`.
    fn add_motion_gradient(&self, _x: &[Vector3<f64>], _g: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }

    /// Builds a step's initial guess for a term whose geometry moves: every free vertex (`free[v]`) that
    /// the geometry would sweep into on its way over the step (from `x_n`, the vertex moving toward its
    /// entry in `guess`) is carried along by the geometry from where it would be met, in `guess`; then
    /// says whether the whole path from `x_n` to the carried guess is admissible with the geometry making
    /// its motion. When it is (every term saying so), the caller takes the carried guess and makes the
    /// motion at once; otherwise Newton makes it by the homotopy from the uncarried guess. Default:
    /// nothing carried, `false`.
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated.
    fn carry(
        &self,
        _x_n: &[Vector3<f64>],
        _guess: &mut [Vector3<f64>],
        _free: &[bool],
    ) -> Result<bool, EvalError> {
        Ok(false)
    }

    /// The largest `t` in `(0, 1]` such that every state on the path `x + s dx`, `0 <= s <= t`, is
    /// admissible, with the term's conservative margin (continuous collision detection). With `moving`
    /// the geometry makes the rest of its motion along the path (at `s_now + s (1 - s_now)`: a Newton
    /// step); without, it stays where it is (building a step's initial guess). `dx` has one entry per node
    /// (zero on held DOFs). The term may keep what it found (candidates for the states on the path) for
    /// the evaluations that follow.
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated at `x`.
    fn max_step(
        &self,
        x: &[Vector3<f64>],
        dx: &[Vector3<f64>],
        moving: bool,
    ) -> Result<f64, EvalError>;

    /// Places the geometry for the evaluations that follow at the fraction `alpha` of the current
    /// Newton step (`s = s_now + alpha (1 - s_now)`); `alpha = 0` puts it back at `s_now`.
    fn set_trial(&mut self, _alpha: f64) {}

    /// Commits the accepted fraction `alpha` of the step (the geometry stays at its trial pose) and
    /// updates what follows the accepted iterate `x`: the statistics, and an adaptive stiffness (IPC doubles
    /// it while the smallest distance is tiny and still falling).
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated at `x`.
    fn accept(&mut self, alpha: f64, x: &[Vector3<f64>]) -> Result<(), EvalError>;

    /// After a converged solve at `x`: re-freezes what is lagged (friction's normal forces and tangent
    /// bases) from `x` if the term lags anything and its budget of re-lags for the step is not spent, and
    /// says whether it did (the caller then solves again from `x`).
    ///
    /// # Errors
    /// [`EvalError`] if the term cannot be evaluated at `x`.
    fn relag(&mut self, _x: &[Vector3<f64>]) -> Result<bool, EvalError> {
        Ok(false)
    }

    /// The statistics of the current step.
    fn stats(&self) -> ActiveSetStats;

    /// What the term carries from one step to the next that the state `(x, v)` does not determine (the
    /// barrier's stiffness once balanced, and its doublings), as numbers a checkpoint stores; empty by
    /// default. A run resumed from a checkpoint restores it with [`StateDependent::restore_persistent`], so
    /// that it repeats the uninterrupted run bit for bit.
    fn persistent(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Restores what [`StateDependent::persistent`] returned.
    ///
    /// # Errors
    /// [`EvalError::LengthMismatch`] if `data` is not what this term stores.
    fn restore_persistent(&mut self, data: &[f64]) -> Result<(), EvalError> {
        if data.is_empty() {
            Ok(())
        } else {
            Err(EvalError::LengthMismatch {
                term: "state-dependent term",
                what: "persistent state",
                found: data.len(),
                expected: 0,
            })
        }
    }

    /// Whether `x` is admissible at the term's current pose.
    ///
    /// # Errors
    /// [`EvalError::Inadmissible`] naming the first primitives (in a fixed order) that are not.
    fn check_admissible(&self, x: &[Vector3<f64>]) -> Result<(), EvalError>;
}
