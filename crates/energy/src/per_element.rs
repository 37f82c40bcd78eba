//! [`PerElement`]: a term written as one generic function of an element's vertex positions and its rest
//! data, for the common case of a new energy.
//!
//! A full [`ElementEnergy`] asks for a struct holding the stencils and the rest data, a constructor that
//! walks the mesh, and four trait methods. Most new terms differ only in two functions: the rest data of
//! one element from its rest positions, and the element energy from the current positions and that rest
//! data. [`ElementKernel`] is those two functions; [`PerElement`] does the rest (stencils in the mesh's
//! order, rest data once, validation naming the element) and *is* an [`ElementEnergy`], so every
//! differentiator of drape-forces (plain AD, one-ring finite differences, the derivative check) reads the
//! one definition the kernel gives.

use nalgebra::Vector3;

use drape_mesh::TriMesh;

use crate::element::ElementEnergy;
use crate::error::EnergyError;
use crate::scalar::Scalar;

/// The two functions that define a per-element energy: rest data of an element from its rest positions,
/// and the element's energy (J) from its current positions and that rest data, generic over [`Scalar`].
///
/// `x[k]` is the position of local vertex `k` in the stencil order of the [`PerElement`] constructor
/// used: triangles in the mesh's counter-clockwise order, edges `[v0, v1]` with `v0 < v1`, hinges in
/// [`drape_mesh::Hinge`]'s order, vertices alone. The same generic function can serve both methods (a
/// rest area computed by the area function the energy uses), so the rest state is exactly the state of
/// zero strain.
///
/// ```
/// # mod drape { pub use {drape_energy as energy, drape_mesh as mesh, nalgebra}; }
/// use drape::energy::{ElementKernel, PerElement, Scalar};
/// use drape::nalgebra::Vector3;
///
/// /// Length preservation: `E_e = k/2 L_rest (L / L_rest - 1)^2` per edge, `k` in N.
/// struct Inextensible { k: f64 }
///
/// impl ElementKernel<2> for Inextensible {
///     type Rest = f64; // the rest length (m)
///     fn name(&self) -> &'static str { "inextensible" }
///     fn rest(&self, x: &[Vector3<f64>; 2]) -> Result<f64, String> { Ok((x[1] - x[0]).norm()) }
///     fn energy<T: Scalar>(&self, l0: &f64, x: &[Vector3<T>; 2]) -> T {
///         let d = x[1] - x[0];
///         let s = d.dot(&d).sqrt() / *l0 - 1.0;
///         s * s * (0.5 * self.k * l0)
///     }
/// }
///
/// let mesh = drape::mesh::Grid::new([2, 2], [1.0, 1.0]).build()?;
/// let term = PerElement::edges(&mesh, Inextensible { k: 10.0 })?;
/// assert_eq!(term.rest_data().len(), mesh.edges().len());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait ElementKernel<const N: usize>: Send + Sync {
    /// What each element keeps from the rest state (a rest area, a rest length, an inverse edge matrix).
    type Rest: Send + Sync;

    /// The term's kind, used in reports and errors (`"area-penalty"`).
    fn name(&self) -> &'static str;

    /// The rest data of one element from its rest positions (local order), or why the element has none
    /// (a zero rest length the energy would divide by): the constructor turns the reason into
    /// [`EnergyError::InvalidRest`] naming the element.
    fn rest(&self, x: &[Vector3<f64>; N]) -> Result<Self::Rest, String>;

    /// The energy of one element at `x` (local order), J. Return `+inf` (never NaN) for a state without
    /// a valid energy, branching only on [`crate::scalar::re`].
    fn energy<T: Scalar>(&self, rest: &Self::Rest, x: &[Vector3<T>; N]) -> T;

    /// Whether the energy is invariant under rigid motions (its forces sum to zero); `false` for an
    /// external potential. Default `true`.
    fn is_internal(&self) -> bool {
        true
    }
}

/// A term built from an [`ElementKernel`]: the kernel, each element's vertices and each element's rest
/// data. It implements [`ElementEnergy<N>`], with `element_energy(e, x) = kernel.energy(&rest[e], x)`.
#[derive(Clone, Debug)]
pub struct PerElement<K: ElementKernel<N>, const N: usize> {
    kernel: K,
    elements: Vec<[u32; N]>,
    rest: Vec<K::Rest>,
}

impl<K: ElementKernel<N>, const N: usize> PerElement<K, N> {
    /// The term over `elements` (global vertex ids, in the order the kernel reads them), with rest data
    /// from the positions `rest_positions` (m).
    ///
    /// # Errors
    /// [`EnergyError::InvalidRest`] naming the first element that references a vertex beyond
    /// `rest_positions`, or whose rest data the kernel refuses (with the kernel's reason).
    pub fn new(
        kernel: K,
        elements: Vec<[u32; N]>,
        rest_positions: &[Vector3<f64>],
    ) -> Result<PerElement<K, N>, EnergyError> {
        let mut rest = Vec::with_capacity(elements.len());
        for (e, vertices) in elements.iter().enumerate() {
            if let Some(&v) = vertices
                .iter()
                .find(|&&v| v as usize >= rest_positions.len())
            {
                return Err(EnergyError::InvalidRest {
                    term: kernel.name(),
                    element: e,
                    why: format!(
                        "vertex {v} is out of range: {} rest positions were given; build the term on the \
                         mesh whose positions are passed",
                        rest_positions.len()
                    ),
                });
            }
            let x = vertices.map(|v| rest_positions[v as usize]);
            let data = kernel.rest(&x).map_err(|why| EnergyError::InvalidRest {
                term: kernel.name(),
                element: e,
                why,
            })?;
            rest.push(data);
        }
        Ok(PerElement {
            kernel,
            elements,
            rest,
        })
    }

    /// The kernel.
    pub fn kernel(&self) -> &K {
        &self.kernel
    }

    /// Each element's global vertex ids, in the kernel's order.
    pub fn elements(&self) -> &[[u32; N]] {
        &self.elements
    }

    /// Each element's rest data, in element order.
    pub fn rest_data(&self) -> &[K::Rest] {
        &self.rest
    }
}

impl<K: ElementKernel<1>> PerElement<K, 1> {
    /// One element per vertex of `mesh`, rest data from the mesh's positions.
    ///
    /// # Errors
    /// As [`PerElement::new`].
    pub fn vertices(mesh: &TriMesh, kernel: K) -> Result<Self, EnergyError> {
        let elements = (0..mesh.num_vertices() as u32).map(|v| [v]).collect();
        PerElement::new(kernel, elements, mesh.positions())
    }
}

impl<K: ElementKernel<2>> PerElement<K, 2> {
    /// One element per edge of `mesh` (`[v0, v1]`, `v0 < v1`, in the mesh's edge order), rest data from
    /// the mesh's positions.
    ///
    /// # Errors
    /// As [`PerElement::new`].
    pub fn edges(mesh: &TriMesh, kernel: K) -> Result<Self, EnergyError> {
        PerElement::new(kernel, mesh.edges().vertices().to_vec(), mesh.positions())
    }
}

impl<K: ElementKernel<3>> PerElement<K, 3> {
    /// One element per triangle of `mesh` (its counter-clockwise vertex order), rest data from the mesh's
    /// positions.
    ///
    /// # Errors
    /// As [`PerElement::new`].
    pub fn triangles(mesh: &TriMesh, kernel: K) -> Result<Self, EnergyError> {
        PerElement::new(kernel, mesh.triangles().to_vec(), mesh.positions())
    }
}

impl<K: ElementKernel<4>> PerElement<K, 4> {
    /// One element per interior edge of `mesh`, as the hinge `[x0, x1, x2, x3]` of
    /// [`drape_mesh::Hinge`] (edge `x0 x1`, wings `x2` and `x3`), rest data from the mesh's positions.
    ///
    /// # Errors
    /// As [`PerElement::new`].
    pub fn hinges(mesh: &TriMesh, kernel: K) -> Result<Self, EnergyError> {
        let elements = mesh
            .hinges()
            .as_slice()
            .iter()
            .map(|h| h.vertices)
            .collect();
        PerElement::new(kernel, elements, mesh.positions())
    }
}

impl<K: ElementKernel<N>, const N: usize> ElementEnergy<N> for PerElement<K, N> {
    fn name(&self) -> &'static str {
        self.kernel.name()
    }

    fn num_elements(&self) -> usize {
        self.elements.len()
    }

    fn element_vertices(&self, e: usize) -> [u32; N] {
        self.elements[e]
    }

    #[inline]
    fn element_energy<T: Scalar>(&self, e: usize, x: &[Vector3<T>; N]) -> T {
        self.kernel.energy(&self.rest[e], x)
    }

    fn is_internal(&self) -> bool {
        self.kernel.is_internal()
    }
}
