//! From a validated [`SceneSpec`] to a mesh, its terms, its pins and a [`Model`].

use std::path::Path;
use std::sync::Arc;

use drape_energy::{
    BaraffWitkinMembrane, ClampedEdges, DsMembrane, HingeBending, MidedgeBending,
    NeoHookeanMembrane, QuadraticBending, SpringEnergy, StvkMembrane, constant_masses,
    lumped_masses,
};
use drape_forces::{
    Ad, BuildError, Checkable, CheckableTerm, Energy, OneRingFd, ReducedAd, SparseReducedAd,
};
use drape_integrate::{Components, Motion, Pin};
use drape_mesh::{Grid, NO_FACE, Plane, TriMesh};
use nalgebra::Vector3;

use crate::doc::Doc;
use crate::error::{SceneError, SceneErrorKind};
use crate::predicate::TOLERANCE;
use crate::spec::{
    BendingStiffness, DsConstants, EnergySpec, ForcesMethod, GridPlace, InitialPositions, MassSpec,
    MembraneConstants, MeshSource, MotionSpec, RandomStart, SceneSpec, SelectionSpec, Selector,
};

/// A built energy term, kept by its concrete type so it can be wrapped for forces and for checks.
#[derive(Clone)]
pub(crate) enum Term {
    Stvk(Arc<StvkMembrane>),
    NeoHookean(Arc<NeoHookeanMembrane>),
    DsMembrane(Arc<DsMembrane>),
    BaraffWitkin(Arc<BaraffWitkinMembrane>),
    Hinge(Arc<HingeBending>),
    QuadraticBending(Arc<QuadraticBending>),
    Midedge(Arc<MidedgeBending>),
    Springs(Arc<SpringEnergy>),
    Clamp(Arc<ClampedEdges>),
}

impl Term {
    /// The term's adapter: reduced AD where the term has a reduced form (plain AD for springs), or
    /// one-ring FD.
    pub fn energy(
        &self,
        method: ForcesMethod,
        rest: &[Vector3<f64>],
    ) -> Result<Box<dyn Energy>, BuildError> {
        macro_rules! wrap {
            ($t:expr, $n:literal, $r:literal) => {
                match method {
                    ForcesMethod::Ad => {
                        Box::new(ReducedAd::<_, $n, $r>::new(Arc::clone($t))) as Box<dyn Energy>
                    }
                    ForcesMethod::OneRingFd => {
                        Box::new(OneRingFd::<_, $n>::new(Arc::clone($t), rest)?)
                    }
                }
            };
        }
        Ok(match self {
            Term::Stvk(t) => wrap!(t, 3, 6),
            Term::NeoHookean(t) => wrap!(t, 3, 6),
            Term::DsMembrane(t) => wrap!(t, 3, 6),
            Term::BaraffWitkin(t) => wrap!(t, 3, 6),
            Term::Hinge(t) => wrap!(t, 4, 1),
            Term::QuadraticBending(t) => wrap!(t, 4, 3),
            Term::Clamp(t) => wrap!(t, 3, 1),
            Term::Springs(t) => match method {
                ForcesMethod::Ad => Box::new(Ad::<_, 2>::new(Arc::clone(t))),
                ForcesMethod::OneRingFd => Box::new(OneRingFd::<_, 2>::new(Arc::clone(t), rest)?),
            },
            // The director nodes follow the vertices; their rest value is 0.
            Term::Midedge(t) => match method {
                // AD in q = (II_0, II_1, II_2) with the map's sparse closed form (docs/bending.md)
                ForcesMethod::Ad => Box::new(SparseReducedAd::<_, 9, 3>::new(Arc::clone(t))),
                ForcesMethod::OneRingFd => {
                    Box::new(OneRingFd::<_, 9>::new(Arc::clone(t), &t.rest_nodes(rest))?)
                }
            },
        })
    }

    /// The term with every method it offers, for `drape check`.
    pub fn checkable(&self, rest: &[Vector3<f64>]) -> Result<Box<dyn CheckableTerm>, BuildError> {
        Ok(match self {
            Term::Stvk(t) => Box::new(Checkable::new(Arc::clone(t), rest)?.with_reduced::<6>()),
            Term::NeoHookean(t) => {
                Box::new(Checkable::new(Arc::clone(t), rest)?.with_reduced::<6>())
            }
            Term::DsMembrane(t) => {
                Box::new(Checkable::new(Arc::clone(t), rest)?.with_reduced::<6>())
            }
            Term::BaraffWitkin(t) => {
                Box::new(Checkable::new(Arc::clone(t), rest)?.with_reduced::<6>())
            }
            Term::Hinge(t) => Box::new(
                Checkable::new(Arc::clone(t), rest)?
                    .with_reduced::<1>()
                    .with_hand(),
            ),
            Term::QuadraticBending(t) => Box::new(
                Checkable::new(Arc::clone(t), rest)?
                    .with_reduced::<3>()
                    .with_hand(),
            ),
            Term::Clamp(t) => Box::new(
                Checkable::new(Arc::clone(t), rest)?
                    .with_reduced::<1>()
                    .with_hand(),
            ),
            Term::Springs(t) => Box::new(Checkable::new(Arc::clone(t), rest)?.with_hand()),
            Term::Midedge(t) => {
                Box::new(Checkable::new(Arc::clone(t), &t.rest_nodes(rest))?.with_reduced::<7>())
            }
        })
    }

    /// The number of nodes the term's stencils reach: the vertices, plus one director node per edge for
    /// a midedge shell.
    pub fn num_nodes(&self, num_vertices: usize) -> usize {
        match self {
            Term::Midedge(t) => t.num_nodes(),
            _ => num_vertices,
        }
    }
}

/// What an OBJ mesh's file says about its triangles, for errors found while building terms on it.
pub(crate) struct MeshFile {
    path: std::path::PathBuf,
    /// The 1-based `f` line of every triangle.
    triangle_lines: Vec<usize>,
    /// Faces without `vt` in a file where others have them (the mesh was read without UV).
    missing_uv: Option<drape_mesh::io::MissingUv>,
}

impl MeshFile {
    /// `message` with what the file says about it: the OBJ line of the triangle a membrane's rest error
    /// names, or the faces without `vt` when the error is missing UV.
    fn explain(&self, e: &drape_energy::EnergyError, membrane: bool) -> String {
        use drape_energy::EnergyError as E;
        let line = |t: usize| self.triangle_lines.get(t).copied();
        match e {
            E::InvalidRest { element, .. } if membrane => match line(*element) {
                Some(l) => format!(
                    "{e} [triangle {element} is the face on line {l} of {}]",
                    self.path.display()
                ),
                None => e.to_string(),
            },
            E::MissingData { .. } => match &self.missing_uv {
                Some(m) => format!("{e} [{}: {m}]", self.path.display()),
                None => format!(
                    "{e} [{}: no face gives texture coordinates (`f v/vt ...`)]",
                    self.path.display()
                ),
            },
            _ => e.to_string(),
        }
    }
}

/// The mesh the scene names, and for an OBJ file what errors on its triangles need.
pub(crate) fn build_mesh(
    doc: &Doc<'_>,
    spec: &SceneSpec,
) -> Result<(TriMesh, Option<MeshFile>), SceneError> {
    let at = |key: &str| doc.text.find(key).unwrap_or(0);
    let generated = |key: &str, r: Result<TriMesh, drape_mesh::GeneratorError>| {
        r.map_err(|e| {
            doc.error_at(
                Some(at(key)),
                SceneErrorKind::Mesh {
                    key: format!("mesh.{key}"),
                    message: e.to_string(),
                },
            )
        })
    };
    let (mesh, file) = match &spec.mesh {
        MeshSource::Grid(g) => generated("grid", g.build()).map(|m| (m, None)),
        MeshSource::Cylinder(c) => generated("cylinder", c.build()).map(|m| (m, None)),
        MeshSource::Sphere(s) => generated("sphere", s.build()).map(|m| (m, None)),
        MeshSource::Obj(path, span) => read_obj(doc, path, span.start),
    }?;
    let s = spec.uv_scale;
    if s == 1.0 || !mesh.has_uv() {
        return Ok((mesh, file));
    }
    // u' = s u (m per UV unit); a valid map scaled by a finite s > 0 stays valid unless it overflows
    let scaled = mesh.uv_map().map(|m| m.map_coords(|c| c * s));
    let mesh = mesh.with_uv_map(scaled).map_err(|e| {
        doc.error_at(
            Some(at("uv_scale")),
            SceneErrorKind::Mesh {
                key: "mesh.uv_scale".into(),
                message: format!("{e} (after scaling the UV by uv_scale = {s})"),
            },
        )
    })?;
    Ok((mesh, file))
}

/// Reads the OBJ file. Its UVs (seams, degenerate UV triangles) never fail here: only a term that
/// takes its rest shape from UV can refuse them, in [`terms`].
fn read_obj(
    doc: &Doc<'_>,
    path: &Path,
    offset: usize,
) -> Result<(TriMesh, Option<MeshFile>), SceneError> {
    if let Err(e) = std::fs::metadata(path) {
        return Err(doc.error_at(
            Some(offset),
            SceneErrorKind::MeshFile {
                key: "mesh.obj".into(),
                path: path.to_path_buf(),
                message: e.to_string(),
            },
        ));
    }
    drape_mesh::io::read_obj(path)
        .map(|o| {
            let file = MeshFile {
                path: path.to_path_buf(),
                triangle_lines: o.triangle_lines,
                missing_uv: o.missing_uv,
            };
            (o.mesh, Some(file))
        })
        .map_err(|e| doc.error_at(Some(offset), SceneErrorKind::Obj(e)))
}

pub(crate) fn masses(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
) -> Result<Vec<f64>, SceneError> {
    match spec.mass {
        MassSpec::Density(d) => lumped_masses(mesh, d),
        MassSpec::PerVertex(m) => constant_masses(mesh.num_vertices(), m),
    }
    .map_err(|e| {
        doc.error_at(
            doc.text.find("[mass]"),
            SceneErrorKind::Term {
                key: "mass".into(),
                message: e.to_string(),
            },
        )
    })
}

/// The energy terms of `[[energy]]`, in order.
pub(crate) fn terms(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    file: Option<&MeshFile>,
) -> Result<Vec<Term>, SceneError> {
    let mut out = Vec::new();
    for (i, e) in spec.energies.iter().enumerate() {
        let membrane = matches!(
            e,
            EnergySpec::Stvk { .. }
                | EnergySpec::NeoHookean { .. }
                | EnergySpec::DsMembrane { .. }
                | EnergySpec::BaraffWitkin { .. }
        );
        // an energy error, with the OBJ line of the triangle it names
        let said = |err: drape_energy::EnergyError| match file {
            Some(f) => f.explain(&err, membrane),
            None => err.to_string(),
        };
        let fail = |message: String| {
            doc.error_at(
                nth_energy_offset(doc, i),
                SceneErrorKind::Term {
                    key: format!("energy[{i}] ({})", e.kind()),
                    message,
                },
            )
        };
        let t = match e {
            EnergySpec::Stvk { constants, rest } => Term::Stvk(Arc::new(
                match *constants {
                    MembraneConstants::Plate(p) => StvkMembrane::new(mesh, p, *rest),
                    MembraneConstants::Lame { lambda, mu } => {
                        StvkMembrane::from_lame(mesh, lambda, mu, *rest)
                    }
                }
                .map_err(|e| fail(said(e)))?,
            )),
            EnergySpec::NeoHookean { constants, rest } => Term::NeoHookean(Arc::new(
                match *constants {
                    MembraneConstants::Plate(p) => NeoHookeanMembrane::new(mesh, p, *rest),
                    MembraneConstants::Lame { lambda, mu } => {
                        NeoHookeanMembrane::from_lame(mesh, lambda, mu, *rest)
                    }
                }
                .map_err(|e| fail(said(e)))?,
            )),
            EnergySpec::DsMembrane { constants, rest } => Term::DsMembrane(Arc::new(
                match *constants {
                    DsConstants::Plate(p) => DsMembrane::new(mesh, p, *rest),
                    DsConstants::Explicit { k_length, k_area } => {
                        DsMembrane::from_constants(mesh, k_length, k_area, *rest)
                    }
                }
                .map_err(|e| fail(said(e)))?,
            )),
            EnergySpec::BaraffWitkin { law } => Term::BaraffWitkin(Arc::new(
                BaraffWitkinMembrane::from_constants(mesh, *law).map_err(|e| fail(said(e)))?,
            )),
            EnergySpec::Hinge { stiffness } => Term::Hinge(Arc::new(
                match *stiffness {
                    BendingStiffness::Plate(p) => HingeBending::new(mesh, p),
                    BendingStiffness::Explicit(k) => HingeBending::with_stiffness(mesh, k),
                }
                .map_err(|e| fail(e.to_string()))?,
            )),
            EnergySpec::QuadraticBending { stiffness } => Term::QuadraticBending(Arc::new(
                match *stiffness {
                    BendingStiffness::Plate(p) => QuadraticBending::new(mesh, p),
                    BendingStiffness::Explicit(k) => QuadraticBending::with_stiffness(mesh, k),
                }
                .map_err(|e| fail(e.to_string()))?,
            )),
            EnergySpec::MidedgeBending {
                material,
                formulation,
            } => Term::Midedge(Arc::new(
                MidedgeBending::new(mesh, *material, *formulation)
                    .map_err(|e| fail(e.to_string()))?,
            )),
            EnergySpec::Springs { params } => {
                let springs =
                    baseline_springs(spec, mesh, params).map_err(|e| fail(e.to_string()))?;
                let list = springs
                    .as_slice()
                    .iter()
                    .map(|s| drape_energy::Spring {
                        vertices: s.vertices,
                        rest_length: s.rest_length,
                        stiffness: s.stiffness,
                    })
                    .collect();
                Term::Springs(Arc::new(
                    SpringEnergy::new(mesh.num_vertices(), list)
                        .map_err(|e| fail(e.to_string()))?,
                ))
            }
        };
        out.push(t);
    }
    Ok(out)
}

/// The springs of drape-springs for this mesh: with the grid's quads (shear springs) on a grid mesh.
pub(crate) fn baseline_springs(
    spec: &SceneSpec,
    mesh: &TriMesh,
    params: &drape_springs::SpringParams,
) -> Result<drape_springs::Springs, drape_springs::SpringError> {
    match &spec.mesh {
        MeshSource::Grid(g) => drape_springs::Springs::from_quads(mesh, &g.quads(), params),
        _ => drape_springs::Springs::from_mesh(mesh, params),
    }
}

/// Byte offset of the `i`-th `[[energy]]` header, for errors found while building.
fn nth_energy_offset(doc: &Doc<'_>, i: usize) -> Option<usize> {
    doc.text.match_indices("[[energy]]").nth(i).map(|(o, _)| o)
}

/// The bounding-box diagonal of the rest positions.
pub(crate) fn diagonal(x: &[Vector3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).norm()
}

/// The vertices a selection picks, ascending, or an error if it picks none.
pub(crate) fn select(
    doc: &Doc<'_>,
    sel: &SelectionSpec,
    mesh: &TriMesh,
    grid: Option<&Grid>,
) -> Result<Vec<u32>, SceneError> {
    let n = mesh.num_vertices();
    let err = |kind| doc.error(&sel.span, kind);
    let mut picked = vec![false; n];
    match &sel.selector {
        Selector::Where(p) => {
            let tol = TOLERANCE * diagonal(mesh.positions());
            for (v, x) in mesh.positions().iter().enumerate() {
                picked[v] = p.holds(x, tol);
            }
        }
        Selector::Vertices(ids) => {
            for &v in ids {
                if v as usize >= n {
                    return Err(err(SceneErrorKind::OutOfRange {
                        key: sel.key.clone(),
                        value: v.to_string(),
                        allowed: format!("vertex ids 0..{n} (the mesh has {n} vertices)"),
                    }));
                }
                picked[v as usize] = true;
            }
        }
        Selector::Grid(places) => {
            let Some(g) = grid else {
                return Err(err(SceneErrorKind::Unsupported {
                    key: sel.key.clone(),
                    why: "named corners and edges exist only on a `mesh.grid`; select with `where` or \
                          `vertices` instead"
                        .into(),
                }));
            };
            let (a, b) = match g.plane {
                Plane::XY => (0, 1),
                Plane::XZ => (0, 2),
                Plane::YZ => (1, 2),
            };
            let letters = ["x", "y", "z"];
            let plane = format!("{}{}", letters[a], letters[b]);
            let [nx, ny] = g.cells;
            let end = |high: bool, n: usize| if high { n } else { 0 };
            for place in places {
                match *place {
                    GridPlace::Corner { axes, high } => {
                        let (hi_i, hi_j) = if axes == [a, b] {
                            (high[0], high[1])
                        } else if axes == [b, a] {
                            (high[1], high[0])
                        } else {
                            return Err(err(SceneErrorKind::Unsupported {
                                key: sel.key.clone(),
                                why: format!(
                                    "this grid lies in the {plane} plane: name its corners \
                                     {0}0{1}0, {0}1{1}0, {0}0{1}1, {0}1{1}1",
                                    letters[a], letters[b]
                                ),
                            }));
                        };
                        picked[g.vertex(end(hi_i, nx), end(hi_j, ny)) as usize] = true;
                    }
                    GridPlace::Side { axis, high } => {
                        if axis == a {
                            for j in 0..=ny {
                                picked[g.vertex(end(high, nx), j) as usize] = true;
                            }
                        } else if axis == b {
                            for i in 0..=nx {
                                picked[g.vertex(i, end(high, ny)) as usize] = true;
                            }
                        } else {
                            return Err(err(SceneErrorKind::Unsupported {
                                key: sel.key.clone(),
                                why: format!(
                                    "this grid lies in the {plane} plane: name its edges {0}0, {0}1, \
                                     {1}0, {1}1",
                                    letters[a], letters[b]
                                ),
                            }));
                        }
                    }
                }
            }
        }
    }
    let ids: Vec<u32> = (0..n as u32).filter(|&v| picked[v as usize]).collect();
    if ids.is_empty() {
        let bbox = bounding_box(mesh.positions());
        return Err(err(SceneErrorKind::EmptySelection {
            key: sel.key.clone(),
            what: "vertex",
            hint: format!(
                "no vertex of the mesh satisfies it; the mesh spans x in [{:.6}, {:.6}], y in [{:.6}, \
                 {:.6}], z in [{:.6}, {:.6}]",
                bbox.0.x, bbox.1.x, bbox.0.y, bbox.1.y, bbox.0.z, bbox.1.z
            ),
        }));
    }
    Ok(ids)
}

fn bounding_box(x: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    x.iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    )
}

/// The pins of `[[pin]]` and `[[clamp]]`, one per vertex, with their release times. A vertex selected
/// twice keeps its first pin, holding the union of both pins' components, if both have the same motion
/// and release time; otherwise it is an error.
#[allow(clippy::type_complexity)]
pub(crate) fn pins(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    grid: Option<&Grid>,
) -> Result<(Vec<Pin>, Vec<Option<f64>>, Vec<Vec<u32>>, Vec<Vec<u32>>), SceneError> {
    let n = mesh.num_vertices();
    // the first pin of each vertex: who, motion, release time, and its index in `out`
    let mut owner: Vec<Option<(usize, MotionSpec, Option<f64>, usize)>> = vec![None; n];
    let mut out: Vec<Pin> = Vec::new();
    let mut release = Vec::new();
    let mut add = |v: u32,
                   components: Components,
                   motion: MotionSpec,
                   release_at: Option<f64>,
                   who: usize,
                   sel: &SelectionSpec|
     -> Result<(), SceneError> {
        match owner[v as usize] {
            None => {
                owner[v as usize] = Some((who, motion, release_at, out.len()));
                release.push(release_at);
                out.push(Pin {
                    vertex: v,
                    components,
                    motion: match motion {
                        MotionSpec::Fixed => Motion::Fixed,
                        MotionSpec::Translate(velocity) => Motion::Translate { velocity },
                        MotionSpec::Rotate {
                            axis,
                            centre,
                            angular_velocity,
                        } => Motion::Rotate {
                            centre,
                            axis,
                            angular_velocity,
                        },
                    },
                });
                Ok(())
            }
            // the same motion: the pins combine their components
            Some((_, m, r, k)) if m == motion && r == release_at => {
                out[k].components = out[k].components.union(components);
                Ok(())
            }
            Some((first, ..)) => Err(doc.error(
                &sel.span,
                SceneErrorKind::Conflict {
                    key: sel.key.clone(),
                    other: if first < spec.pins.len() {
                        format!("pin[{first}]")
                    } else if first < spec.pins.len() + spec.clamps.len() {
                        format!("clamp[{}]", first - spec.pins.len())
                    } else {
                        format!("symmetry[{}]", first - spec.pins.len() - spec.clamps.len())
                    },
                    hint: format!(
                        "vertex {v} is selected by both with different motions or release times; a \
                         vertex has one motion"
                    ),
                },
            )),
        }
    };
    for (i, p) in spec.pins.iter().enumerate() {
        for v in select(doc, &p.selection, mesh, grid)? {
            add(v, p.components, p.motion, p.release_at, i, &p.selection)?;
        }
    }
    let mut clamped = Vec::new();
    for (i, c) in spec.clamps.iter().enumerate() {
        let ids = select(doc, c, mesh, grid)?;
        for &v in &ids {
            add(
                v,
                Components::ALL,
                MotionSpec::Fixed,
                None,
                spec.pins.len() + i,
                c,
            )?;
        }
        clamped.push(ids);
    }
    // A mirror plane holds its normal coordinate (at its rest value).
    let mut mirrored = Vec::new();
    for (i, m) in spec.symmetries.iter().enumerate() {
        let ids = select(doc, &m.selection, mesh, grid)?;
        let normal = Components::new(m.axis == 0, m.axis == 1, m.axis == 2).expect("one axis");
        for &v in &ids {
            add(
                v,
                normal,
                MotionSpec::Fixed,
                None,
                spec.pins.len() + spec.clamps.len() + i,
                &m.selection,
            )?;
        }
        mirrored.push(ids);
    }
    Ok((out, release, clamped, mirrored))
}

/// The positions at `t = 0` of `[initial]`: the rest mesh, an OBJ file's vertices (same vertex count and
/// triangles as the mesh), or a seeded random start on the free vertices (`pinned[v]` true for a pinned
/// vertex, which stays at its rest position).
pub(crate) fn initial_positions(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    pinned: &dyn Fn(usize) -> bool,
) -> Result<Vec<Vector3<f64>>, SceneError> {
    let rest = mesh.positions();
    match &spec.initial_positions {
        InitialPositions::Rest => Ok(rest.to_vec()),
        InitialPositions::File { path, span } => {
            let bad = |message: String| {
                doc.error(
                    span,
                    SceneErrorKind::Mesh {
                        key: "initial.positions".into(),
                        message,
                    },
                )
            };
            if let Err(e) = std::fs::metadata(path) {
                return Err(bad(format!(
                    "cannot open {}: {e} (a relative path is taken from the scene file's folder, or from the base folder a scene given as text was read with)",
                    path.display()
                )));
            }
            // drape-mesh's message speaks of a rest mesh; here the file is a deformed state
            let obj = drape_mesh::io::read_obj(path).map_err(|e| {
                bad(format!(
                    "{e} [the initial positions must themselves form a valid mesh: no collapsed or \
                     repeated triangle]"
                ))
            })?;
            let m = &obj.mesh;
            if m.num_vertices() != mesh.num_vertices() {
                return Err(bad(format!(
                    "{} has {} vertices but the scene's mesh has {}: give the same mesh in another \
                     configuration (same vertices in the same order, same faces)",
                    path.display(),
                    m.num_vertices(),
                    mesh.num_vertices()
                )));
            }
            if m.num_triangles() != mesh.num_triangles() {
                return Err(bad(format!(
                    "{} has {} triangles but the scene's mesh has {}: give the same faces",
                    path.display(),
                    m.num_triangles(),
                    mesh.num_triangles()
                )));
            }
            if let Some((t, (a, b))) = m
                .triangles()
                .iter()
                .zip(mesh.triangles())
                .enumerate()
                .find(|(_, (a, b))| a != b)
            {
                return Err(bad(format!(
                    "triangle {t} of {} (line {}) is {:?} but the scene's mesh has {:?}: give the same \
                     faces in the same order",
                    path.display(),
                    obj.triangle_lines.get(t).copied().unwrap_or(0),
                    a,
                    b
                )));
            }
            Ok(m.positions().to_vec())
        }
        &InitialPositions::Random {
            kind,
            amplitude,
            seed,
        } => {
            let mut rng = drape_forces::SplitMix64::new(seed);
            let n = rest.len() as f64;
            let centroid = rest.iter().sum::<Vector3<f64>>() / n;
            Ok(rest
                .iter()
                .enumerate()
                .map(|(v, p)| {
                    // draw for every vertex so a vertex's position does not depend on which are pinned
                    let u = Vector3::new(rng.uniform(), rng.uniform(), rng.uniform());
                    if pinned(v) {
                        return *p;
                    }
                    match kind {
                        RandomStart::Perturb => p + (u * 2.0 - Vector3::repeat(1.0)) * amplitude,
                        RandomStart::Box => centroid + (u - Vector3::repeat(0.5)) * amplitude,
                    }
                })
                .collect())
        }
    }
}

/// The clamped-edge term of every `[[clamp]]`, with the stiffness of the scene's hinge term.
pub(crate) fn clamp_terms(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    terms: &[Term],
    clamped: &[Vec<u32>],
) -> Result<Vec<Term>, SceneError> {
    let hinge_k = terms.iter().find_map(|t| match t {
        Term::Hinge(h) => Some(h.stiffness()),
        _ => None,
    });
    let has_quadratic = terms.iter().any(|t| matches!(t, Term::QuadraticBending(_)))
        && !terms.iter().any(|t| matches!(t, Term::Midedge(_)));
    let mut out = Vec::new();
    for (c, ids) in spec.clamps.iter().zip(clamped) {
        // Every clamp must hold at least one boundary edge, whatever the energies.
        if boundary_edges_within(mesh, ids).is_empty() {
            return Err(doc.error(
                &c.span,
                SceneErrorKind::EmptySelection {
                    key: c.key.clone(),
                    what: "boundary edge",
                    hint: "a clamp holds the boundary edges whose two end vertices it selects; select a \
                           run of boundary vertices (for a single fixed vertex use [[pin]])"
                        .into(),
                },
            ));
        }
        match hinge_k {
            Some(k) => {
                let t = ClampedEdges::with_stiffness(mesh, k, ids).map_err(|e| {
                    doc.error(
                        &c.span,
                        SceneErrorKind::Term {
                            key: c.key.clone(),
                            message: e.to_string(),
                        },
                    )
                })?;
                out.push(Term::Clamp(Arc::new(t)));
            }
            None if has_quadratic => {
                return Err(doc.error(
                    &c.span,
                    SceneErrorKind::Unsupported {
                        key: c.key.clone(),
                        why: "clamped edges are implemented for `hinge` bending (ghost hinges); with \
                              `quadratic-bending` pin two rows of vertices instead, or use `hinge`"
                            .into(),
                    },
                ));
            }
            // No bending energy: nothing resists rotation, the clamp is its pins.
            None => {}
        }
    }
    Ok(out)
}

/// The boundary edges whose two end vertices are both in `selected`, ascending.
fn boundary_edges_within(mesh: &TriMesh, selected: &[u32]) -> Vec<u32> {
    let selected: std::collections::HashSet<u32> = selected.iter().copied().collect();
    mesh.edges()
        .vertices()
        .iter()
        .zip(mesh.edges().faces())
        .enumerate()
        .filter(|(_, (e, f))| {
            (f[0] == NO_FACE || f[1] == NO_FACE)
                && selected.contains(&e[0])
                && selected.contains(&e[1])
        })
        .map(|(k, _)| k as u32)
        .collect()
}

/// Clamps and mirror planes on a midedge shell: each `midedge-bending` term is rebuilt with the clamped
/// boundary edges (their angle measured against the fixed rest normal) and the symmetric ones (their angle
/// measured against the face's mirror image), drape-energy's `MidedgeBending::with_boundary_edges`; the
/// director nodes of those edges are returned, to be held in every coordinate (the director keeps its rest
/// value 0: the slope is held, or the surface continues as its mirror image).
///
/// With `hinge` or `quadratic-bending` a `[[symmetry]]` is refused: holding the normal coordinate alone
/// leaves the edge free to rotate, a hinge where the mirror image needs none.
pub(crate) fn midedge_boundaries(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    terms: &mut [Term],
    clamped: &[Vec<u32>],
    mirrored: &[Vec<u32>],
) -> Result<Vec<u32>, SceneError> {
    if let Some(m) = spec.symmetries.first()
        && terms
            .iter()
            .any(|t| matches!(t, Term::Hinge(_) | Term::QuadraticBending(_)))
    {
        return Err(doc.error(
            &m.selection.span,
            SceneErrorKind::Unsupported {
                key: m.selection.key.clone(),
                why: "a mirror plane with `hinge` or `quadratic-bending`: holding the normal coordinate \
                      leaves the boundary free to rotate (a hinge, where the mirror image has none); use \
                      midedge-bending, whose symmetric edges continue as their mirror image, or model the \
                      whole structure"
                    .into(),
            },
        ));
    }
    if spec.clamps.is_empty() && spec.symmetries.is_empty() {
        return Ok(Vec::new());
    }
    let all: Vec<u32> = clamped.iter().flatten().copied().collect();
    let clamped_edges = boundary_edges_within(mesh, &all);
    let mut symmetric: Vec<(u32, Vector3<f64>)> = Vec::new();
    for (m, ids) in spec.symmetries.iter().zip(mirrored) {
        let mut normal = Vector3::zeros();
        normal[m.axis] = 1.0;
        let edges = boundary_edges_within(mesh, ids);
        if edges.is_empty() && terms.iter().any(|t| matches!(t, Term::Midedge(_))) {
            return Err(doc.error(
                &m.selection.span,
                SceneErrorKind::EmptySelection {
                    key: m.selection.key.clone(),
                    what: "boundary edge",
                    hint: "a mirror plane holds the boundary edges whose two end vertices it selects; \
                           select the run of boundary vertices on the plane"
                        .into(),
                },
            ));
        }
        symmetric.extend(edges.into_iter().map(|e| (e, normal)));
    }
    let key_span = spec
        .symmetries
        .first()
        .map(|m| (&m.selection.key, &m.selection.span))
        .or_else(|| spec.clamps.first().map(|c| (&c.key, &c.span)))
        .expect("a clamp or a symmetry");
    let mut directors = Vec::new();
    let mut energies = spec.energies.iter().filter_map(|e| match e {
        EnergySpec::MidedgeBending {
            material,
            formulation,
        } => Some((*material, *formulation)),
        _ => None,
    });
    for t in terms.iter_mut() {
        if let Term::Midedge(m) = t {
            let (material, formulation) = energies.next().expect("one spec per midedge term");
            let rebuilt = MidedgeBending::with_boundary_edges(
                mesh,
                material,
                formulation,
                &clamped_edges,
                &symmetric,
            )
            .map_err(|e| {
                doc.error(
                    key_span.1,
                    SceneErrorKind::Term {
                        key: key_span.0.clone(),
                        message: e.to_string(),
                    },
                )
            })?;
            if directors.is_empty() {
                directors = clamped_edges
                    .iter()
                    .copied()
                    .chain(symmetric.iter().map(|&(e, _)| e))
                    .map(|e| m.director_node(e as usize))
                    .collect();
                directors.sort_unstable();
                directors.dedup();
            }
            *t = Term::Midedge(Arc::new(rebuilt));
        }
    }
    Ok(directors)
}

/// The point loads of every `[[force]]`: `(vertex, force)` per selected vertex, in entry order (a vertex
/// selected by two entries receives both forces).
pub(crate) fn point_loads(
    doc: &Doc<'_>,
    spec: &SceneSpec,
    mesh: &TriMesh,
    grid: Option<&Grid>,
) -> Result<Vec<(u32, Vector3<f64>)>, SceneError> {
    let mut out = Vec::new();
    for f in &spec.point_forces {
        for v in select(doc, &f.selection, mesh, grid)? {
            out.push((v, f.force));
        }
    }
    Ok(out)
}
