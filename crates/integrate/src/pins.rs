//! [`Pins`]: Dirichlet conditions, fixed or with a prescribed motion.

pub use drape_mesh::Motion;
use nalgebra::Vector3;

use crate::error::IntegrateError;

/// Which of a vertex's three coordinates a pin holds: any non-empty subset of `x`, `y`, `z`.
///
/// A pin with fewer than three components is a roller or a symmetry condition: only its components are
/// eliminated from the linear systems (DOF by DOF) and follow the pin's motion; the others are free.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Components(u8);

impl Components {
    /// `x`, `y` and `z`: the whole vertex.
    pub const ALL: Components = Components(0b111);
    /// `y` and `z` only (used for the unused slots of a director node).
    pub const YZ: Components = Components(0b110);

    /// The components whose flags are set (`[x, y, z]`), `None` for the empty set.
    pub fn new(x: bool, y: bool, z: bool) -> Option<Components> {
        let bits = x as u8 | (y as u8) << 1 | (z as u8) << 2;
        (bits != 0).then_some(Components(bits))
    }

    /// Whether coordinate `c` (0, 1, 2 for x, y, z) is held.
    #[inline]
    pub fn contains(self, c: usize) -> bool {
        c < 3 && self.0 & (1 << c) != 0
    }

    /// Both sets together.
    pub fn union(self, other: Components) -> Components {
        Components(self.0 | other.0)
    }

    /// Whether all three coordinates are held.
    pub fn is_all(self) -> bool {
        self.0 == 0b111
    }

    /// The held coordinates as `"xyz"`, `"xz"`, ...
    pub fn names(self) -> String {
        (0..3)
            .filter(|&c| self.contains(c))
            .map(|c| ['x', 'y', 'z'][c])
            .collect()
    }
}

impl Default for Components {
    fn default() -> Self {
        Components::ALL
    }
}

/// One pinned vertex: which of its coordinates are held, and how they move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pin {
    /// The vertex (a node of the model: a mesh vertex, or a director node of a midedge shell).
    pub vertex: u32,
    /// The coordinates held ([`Components::ALL`] for an ordinary pin).
    pub components: Components,
    /// Its prescribed motion; a partial pin follows only its own components of it.
    pub motion: Motion,
}

impl Pin {
    /// A vertex held where it is, in all three coordinates.
    pub fn fixed(vertex: u32) -> Pin {
        Pin {
            vertex,
            components: Components::ALL,
            motion: Motion::Fixed,
        }
    }

    /// A vertex held where it is in `components` only.
    pub fn fixed_components(vertex: u32, components: Components) -> Pin {
        Pin {
            vertex,
            components,
            motion: Motion::Fixed,
        }
    }

    /// Whether the pin holds global DOF `3 vertex + c`.
    #[inline]
    pub fn holds(&self, c: usize) -> bool {
        self.components.contains(c)
    }
}

/// The Dirichlet conditions of a model: which vertices are pinned, and how they move.
///
/// Pinned degrees of freedom are **eliminated** from every linear system (the solvers work on the free
/// DOFs only), not penalised: a pinned coordinate is exactly at its prescribed value at every step. A pin
/// may hold only some coordinates of its vertex ([`Components`]); elimination is DOF by DOF, so the free
/// set is a list of global DOFs ([`Pins::free_dofs`]), not of vertices.
/// The anchors `p0` (positions at `t = 0`) are taken from the first state a model is stepped from, by
/// inverting the motion at that state's time (so a run restarted at `t > 0` keeps the same trajectory),
/// or set explicitly with [`Pins::set_anchors`].
///
/// **Pins that let go.** A pin may carry a release time `T` ([`Pins::with_release_times`]): it holds its
/// vertex with its motion on every step that *starts* before `T`, and the first step starting at
/// `t_n >= T` (within `1e-9 dt` of round-off) begins with the vertex free, at the position and with the
/// velocity the motion gave it at `t_n` (so a vertex pulled at speed `u` flies on at `u`). A step that
/// straddles `T` keeps the pin to its end: the release happens on the time grid, never inside a step.
/// Releasing changes the free set, so the model drops its reduced linear system (pattern and symbolic
/// Cholesky analysis) and rebuilds it on the next implicit step; [`Pins::pins`],
/// [`Pins::free_dofs`] and [`Pins::is_pinned`] always describe the pins still holding.
#[derive(Clone, Debug, PartialEq)]
pub struct Pins {
    num_vertices: usize,
    pins: Vec<Pin>,
    /// `release[k]` = the release time of `pins[k]` (s), if it has one.
    release: Vec<Option<f64>>,
    /// The pins as first given, with their release times, for [`Pins::restarted`].
    original: Vec<(Pin, Option<f64>)>,
    /// `slot[v]` = index into `pins`, or `u32::MAX` for a free vertex.
    slot: Vec<u32>,
    /// `free[k]` = the `k`-th free global DOF (`3 v + c`), ascending.
    free: Vec<u32>,
    anchors: Option<Vec<Vector3<f64>>>,
}

const NONE: u32 = u32::MAX;

impl Pins {
    /// Pins on a mesh of `num_vertices` vertices.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidPin`] for a vertex out of range, a vertex pinned twice, a non-finite
    /// motion or a rotation about a zero axis.
    pub fn new(num_vertices: usize, pins: Vec<Pin>) -> Result<Pins, IntegrateError> {
        let mut slot = vec![NONE; num_vertices];
        for (index, pin) in pins.iter().enumerate() {
            let bad = |reason: String| IntegrateError::InvalidPin {
                index,
                vertex: pin.vertex,
                reason,
            };
            let v = pin.vertex as usize;
            if v >= num_vertices {
                return Err(bad(format!(
                    "the mesh has {num_vertices} vertices (0..{}): use a vertex of this mesh",
                    num_vertices.saturating_sub(1)
                )));
            }
            if slot[v] != NONE {
                return Err(bad(format!(
                    "vertex already pinned by pin {}: pin each vertex once",
                    slot[v]
                )));
            }
            let finite = |w: &Vector3<f64>| w.iter().all(|c| c.is_finite());
            match pin.motion {
                Motion::Fixed => {}
                Motion::Translate { velocity } => {
                    if !finite(&velocity) {
                        return Err(bad("the translation velocity is not finite".into()));
                    }
                }
                Motion::Rotate {
                    centre,
                    axis,
                    angular_velocity,
                } => {
                    if !finite(&centre) || !finite(&axis) || !angular_velocity.is_finite() {
                        return Err(bad(
                            "the rotation's centre, axis or angular velocity is not finite".into(),
                        ));
                    }
                    if axis.norm() == 0.0 || !axis.norm().is_normal() {
                        return Err(bad(
                            "the rotation axis has zero length: give a direction".into()
                        ));
                    }
                }
            }
            slot[v] = index as u32;
        }
        let mut p = Pins {
            num_vertices,
            release: vec![None; pins.len()],
            original: pins.iter().map(|&p| (p, None)).collect(),
            pins,
            slot,
            free: Vec::new(),
            anchors: None,
        };
        p.rebuild_free();
        Ok(p)
    }

    /// Recomputes the free DOFs from `slot` and `pins`.
    fn rebuild_free(&mut self) {
        self.free.clear();
        for v in 0..self.num_vertices {
            let s = self.slot[v];
            for c in 0..3 {
                if s == NONE || !self.pins[s as usize].holds(c) {
                    self.free.push((3 * v + c) as u32);
                }
            }
        }
    }

    /// The same pins with release times: `release_at[k]` (s, finite and `>= 0`) lets pin `k` go at that
    /// time, `None` keeps it for the whole run. See the type's documentation for the exact timing.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] unless there is one entry per pin, [`IntegrateError::InvalidPin`]
    /// for a release time that is negative or not finite.
    pub fn with_release_times(
        mut self,
        release_at: Vec<Option<f64>>,
    ) -> Result<Pins, IntegrateError> {
        if release_at.len() != self.pins.len() {
            return Err(IntegrateError::SizeMismatch {
                what: "release times",
                found: release_at.len(),
                expected: self.pins.len(),
                fix: "give one release time (or None) per pin, in pin order",
            });
        }
        for (index, (pin, r)) in self.pins.iter().zip(&release_at).enumerate() {
            if let Some(t) = *r
                && !(t.is_finite() && t >= 0.0)
            {
                return Err(IntegrateError::InvalidPin {
                    index,
                    vertex: pin.vertex,
                    reason: format!("release time {t} s: give a finite time >= 0"),
                });
            }
        }
        self.original = self
            .pins
            .iter()
            .copied()
            .zip(release_at.iter().copied())
            .collect();
        self.release = release_at;
        Ok(self)
    }

    /// The release time of the `k`-th pin still holding (s), if it has one.
    pub fn release_time(&self, k: usize) -> Option<f64> {
        self.release.get(k).copied().flatten()
    }

    /// The pins as first given (before any release), anchors unset: the pins of a new run.
    pub fn restarted(&self) -> Pins {
        let (pins, release): (Vec<Pin>, Vec<Option<f64>>) = self.original.iter().copied().unzip();
        Pins::new(self.num_vertices, pins)
            .and_then(|p| p.with_release_times(release))
            .expect("the pins were valid")
    }

    /// Lets go every pin whose release time is due at the start of a step from `t` of length `dt`
    /// (`T <= t + 1e-9 dt`); the anchors of the others are kept. Returns whether any pin was released
    /// (the free set changed).
    pub(crate) fn release_due(&mut self, t: f64, dt: f64) -> bool {
        let due = |r: &Option<f64>| r.is_some_and(|r| r <= t + 1e-9 * dt);
        if !self.release.iter().any(due) {
            return false;
        }
        let keep: Vec<bool> = self.release.iter().map(|r| !due(r)).collect();
        fn filter<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        filter(&mut self.pins, &keep);
        filter(&mut self.release, &keep);
        if let Some(a) = self.anchors.as_mut() {
            filter(a, &keep);
        }
        self.slot.iter_mut().for_each(|s| *s = NONE);
        for (k, pin) in self.pins.iter().enumerate() {
            self.slot[pin.vertex as usize] = k as u32;
        }
        self.rebuild_free();
        true
    }

    /// These pins on a model of `nodes` nodes whose first `vertices` are mesh vertices and the rest
    /// director nodes: every director node's unused coordinates `y`, `z` are held (a pin already on a
    /// director node, a clamped edge, gains them). Idempotent; release times are kept; anchors are unset.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] unless the pins were built on `vertices` or `nodes` nodes.
    pub fn extended(&self, nodes: usize, vertices: usize) -> Result<Pins, IntegrateError> {
        if self.num_vertices != vertices && self.num_vertices != nodes {
            return Err(IntegrateError::SizeMismatch {
                what: "pins' mesh",
                found: self.num_vertices,
                expected: vertices,
                fix: "build the pins with the model's vertex count",
            });
        }
        let (mut list, mut release): (Vec<Pin>, Vec<Option<f64>>) =
            self.original.iter().copied().unzip();
        let mut held = vec![false; nodes - vertices];
        for pin in &mut list {
            let v = pin.vertex as usize;
            if v >= vertices {
                pin.components = pin.components.union(Components::YZ);
                held[v - vertices] = true;
            }
        }
        for (k, h) in held.iter().enumerate() {
            if !h {
                list.push(Pin::fixed_components((vertices + k) as u32, Components::YZ));
                release.push(None);
            }
        }
        Pins::new(nodes, list)?.with_release_times(release)
    }

    /// No pins.
    pub fn none(num_vertices: usize) -> Pins {
        Pins::new(num_vertices, Vec::new()).expect("no pins are always valid")
    }

    /// Every vertex in `vertices` held fixed.
    ///
    /// # Errors
    /// As [`Pins::new`].
    pub fn fixed(num_vertices: usize, vertices: &[u32]) -> Result<Pins, IntegrateError> {
        Pins::new(
            num_vertices,
            vertices.iter().map(|&v| Pin::fixed(v)).collect(),
        )
    }

    /// The number of vertices of the mesh.
    pub fn num_vertices(&self) -> usize {
        self.num_vertices
    }

    /// Whether vertex `v` is pinned in any coordinate (`false` for a vertex out of range).
    pub fn is_pinned(&self, v: usize) -> bool {
        self.slot.get(v).is_some_and(|&s| s != NONE)
    }

    /// The coordinates of vertex `v` that are held, `None` for a free vertex (or one out of range).
    pub fn held_components(&self, v: usize) -> Option<Components> {
        self.slot
            .get(v)
            .and_then(|&s| (s != NONE).then(|| self.pins[s as usize].components))
    }

    /// Whether global DOF `3 v + c` is held by a pin.
    pub fn is_held(&self, dof: usize) -> bool {
        self.held_components(dof / 3)
            .is_some_and(|k| k.contains(dof % 3))
    }

    /// The number of pinned vertices.
    pub fn len(&self) -> usize {
        self.pins.len()
    }

    /// Whether no vertex is pinned.
    pub fn is_empty(&self) -> bool {
        self.pins.is_empty()
    }

    /// The pins, in the order given.
    pub fn pins(&self) -> &[Pin] {
        &self.pins
    }

    /// The free global DOFs (`3 v + c`), ascending: the unknowns of every reduced linear system, in its
    /// order.
    pub fn free_dofs(&self) -> &[u32] {
        &self.free
    }

    /// The anchors `p0` (positions at `t = 0`) of the pins, in pin order, once set.
    pub fn anchors(&self) -> Option<&[Vector3<f64>]> {
        self.anchors.as_deref()
    }

    /// Sets the anchors from the positions `x` of the whole mesh at time `t`, inverting each motion.
    ///
    /// # Errors
    /// [`IntegrateError::SizeMismatch`] when `x` does not have one position per vertex.
    pub fn set_anchors(&mut self, x: &[Vector3<f64>], t: f64) -> Result<(), IntegrateError> {
        if x.len() != self.num_vertices {
            return Err(IntegrateError::SizeMismatch {
                what: "positions",
                found: x.len(),
                expected: self.num_vertices,
                fix: "give one position per vertex of the mesh the pins were built on",
            });
        }
        self.anchors = Some(
            self.pins
                .iter()
                .map(|p| p.motion.anchor(x[p.vertex as usize], t))
                .collect(),
        );
        Ok(())
    }

    /// Sets the anchors from `x` at `t` unless they are already set.
    pub(crate) fn ensure_anchors(
        &mut self,
        x: &[Vector3<f64>],
        t: f64,
    ) -> Result<(), IntegrateError> {
        if self.anchors.is_none() {
            self.set_anchors(x, t)?;
        }
        Ok(())
    }

    /// Writes the prescribed positions and velocities at time `t` of every pinned vertex into `x` and `v`
    /// (anchors must be set).
    pub(crate) fn apply(&self, x: &mut [Vector3<f64>], v: &mut [Vector3<f64>], t: f64) {
        let anchors = self
            .anchors
            .as_ref()
            .expect("anchors are set before a step");
        for (pin, &p0) in self.pins.iter().zip(anchors) {
            let i = pin.vertex as usize;
            let (p, w) = (pin.motion.position(p0, t), pin.motion.velocity(p0, t));
            for c in (0..3).filter(|&c| pin.holds(c)) {
                x[i][c] = p[c];
                v[i][c] = w[c];
            }
        }
    }

    /// Writes the prescribed positions at `t` into `x` only.
    pub(crate) fn apply_positions(&self, x: &mut [Vector3<f64>], t: f64) {
        let anchors = self
            .anchors
            .as_ref()
            .expect("anchors are set before a step");
        for (pin, &p0) in self.pins.iter().zip(anchors) {
            let p = pin.motion.position(p0, t);
            for c in (0..3).filter(|&c| pin.holds(c)) {
                x[pin.vertex as usize][c] = p[c];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn four_pins() -> Pins {
        Pins::fixed(6, &[0, 2, 4, 5])
            .unwrap()
            .with_release_times(vec![Some(0.5), None, Some(0.25), Some(0.5)])
            .unwrap()
    }

    #[test]
    fn release_times_are_validated_per_pin() {
        let p = Pins::fixed(3, &[0, 1]).unwrap();
        assert!(matches!(
            p.clone().with_release_times(vec![None]),
            Err(IntegrateError::SizeMismatch { .. })
        ));
        for bad in [-1.0, f64::NAN, f64::INFINITY] {
            let e = p
                .clone()
                .with_release_times(vec![None, Some(bad)])
                .unwrap_err();
            assert!(
                matches!(
                    e,
                    IntegrateError::InvalidPin {
                        index: 1,
                        vertex: 1,
                        ..
                    }
                ),
                "{e:?}"
            );
        }
    }

    #[test]
    fn a_due_release_frees_the_vertex_and_keeps_the_other_anchors() {
        let mut p = four_pins();
        let x: Vec<Vector3<f64>> = (0..6).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        p.set_anchors(&x, 0.0).unwrap();
        let dt = 0.1;
        // a step starting at 0.2 ends after 0.25 but the release waits for the grid
        assert!(!p.release_due(0.2, dt));
        // 0.25 minus round-off of a summed time still counts as 0.25
        assert!(p.release_due(0.25 - 1e-13, dt));
        assert_eq!(p.free_dofs(), &[3, 4, 5, 9, 10, 11, 12, 13, 14]);
        assert!(!p.is_pinned(4) && p.is_pinned(5));
        let kept: Vec<u32> = p.pins().iter().map(|q| q.vertex).collect();
        assert_eq!(kept, [0, 2, 5]);
        assert_eq!(
            p.anchors().unwrap(),
            &[x[0], x[2], x[5]],
            "the anchors follow their pins"
        );
        assert_eq!(p.release_time(2), Some(0.5));
        assert!(!p.release_due(0.3, dt), "nothing more is due");
        assert!(p.release_due(0.5, dt));
        assert_eq!(p.free_dofs().len(), 15);
        assert_eq!(p.pins()[0].vertex, 2);
        assert_eq!(p.len(), 1);
        // a new run holds every pin again
        let r = p.restarted();
        assert_eq!(r, {
            let mut q = four_pins();
            q.anchors = None;
            q
        });
    }

    #[test]
    fn a_partial_pin_frees_the_other_components_and_moves_only_its_own() {
        let roller = Pin {
            vertex: 1,
            components: Components::new(false, false, true).unwrap(),
            motion: Motion::Translate {
                velocity: Vector3::new(1.0, 2.0, 3.0),
            },
        };
        let mut p = Pins::new(3, vec![Pin::fixed(0), roller]).unwrap();
        assert_eq!(p.free_dofs(), &[3, 4, 6, 7, 8]);
        assert!(p.is_pinned(1) && p.is_held(5) && !p.is_held(4));
        assert_eq!(p.held_components(1).unwrap().names(), "z");
        let x0: Vec<Vector3<f64>> = (0..3).map(|i| Vector3::repeat(i as f64)).collect();
        p.set_anchors(&x0, 0.0).unwrap();
        let (mut x, mut v) = (x0.clone(), vec![Vector3::repeat(-1.0); 3]);
        p.apply(&mut x, &mut v, 0.5);
        assert_eq!(
            x[1],
            Vector3::new(1.0, 1.0, 2.5),
            "only z follows the motion"
        );
        assert_eq!(v[1], Vector3::new(-1.0, -1.0, 3.0));
        assert_eq!(x[0], x0[0]);
    }

    #[test]
    fn components_reject_the_empty_set_and_combine_by_union() {
        assert!(Components::new(false, false, false).is_none());
        let xz = Components::new(true, false, true).unwrap();
        assert_eq!(xz.names(), "xz");
        assert!(!xz.is_all() && xz.union(Components::YZ).is_all());
        assert!(!xz.contains(3), "no fourth coordinate");
    }

    #[test]
    fn extending_to_director_nodes_holds_their_unused_slots_and_is_idempotent() {
        // 3 vertices, 2 director nodes; node 4 (a clamped edge's director) pinned by the caller
        let p = Pins::new(5, vec![Pin::fixed(0), Pin::fixed(4)]).unwrap();
        let e = p.extended(5, 3).unwrap();
        assert_eq!(e.free_dofs(), &[3, 4, 5, 6, 7, 8, 9]);
        assert_eq!(e.held_components(3).unwrap(), Components::YZ);
        assert!(e.held_components(4).unwrap().is_all());
        assert_eq!(e.extended(5, 3).unwrap().free_dofs(), e.free_dofs());
        let from_vertices = Pins::fixed(3, &[0]).unwrap().extended(5, 3).unwrap();
        assert_eq!(from_vertices.free_dofs(), &[3, 4, 5, 6, 7, 8, 9, 12]);
        assert!(
            Pins::none(4).extended(5, 3).is_err(),
            "a pin set of another size"
        );
    }
}
