//! Fill-reducing orderings of the free-DOF system: METIS nested dissection on the node graph, or AMD.
//!
//! The Cholesky factor's size, and the numeric factorisation's time with it, are set by the order in
//! which the unknowns are eliminated. Two orderings are offered:
//!
//! - **METIS** (`METIS_NodeND`, Karypis and Kumar 1998, "A fast and high quality multilevel scheme for
//!   partitioning irregular graphs"): nested dissection of the *node* graph, one node per vertex (3 DOFs)
//!   or midedge director (1 DOF), two nodes adjacent when the Hessian couples them. Each node's free DOFs
//!   are then numbered consecutively, in the node's place. The graph is 3-9x smaller than the scalar
//!   pattern, and the node weights are the nodes' free-DOF counts, so separators balance unknowns, not
//!   nodes. On 2D meshes nested dissection is asymptotically optimal (`O(n log n)` fill, `O(n^1.5)`
//!   flops), where minimum degree is not.
//! - **AMD** (faer's approximate minimum degree on the scalar pattern): no separator search, cheaper to
//!   compute, and as good as METIS on small systems.
//!
//! `Auto` picks by size ([`Ordering::resolve`]); the threshold is measured (docs/performance.md).
//!
//! METIS keeps its random-number state in process globals (GKlib), so calls are serialised by a lock:
//! the permutation of a given pattern is then the same in every run and for any number of threads, which
//! the bit-for-bit resume of a checkpointed run needs.

use std::sync::Mutex;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;

use crate::error::IntegrateError;

/// The fill-reducing ordering of the Cholesky factor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Ordering {
    /// METIS for systems with at least [`Ordering::AUTO_METIS_MIN_DOFS`] unknowns, AMD below.
    #[default]
    Auto,
    /// METIS nested dissection of the node graph.
    Metis,
    /// Approximate minimum degree on the scalar pattern.
    Amd,
}

impl Ordering {
    /// The system size from which `Auto` picks METIS. Below it the two orderings' factorisations take
    /// about the same time, and AMD costs less to compute (docs/performance.md, "Orderings").
    pub const AUTO_METIS_MIN_DOFS: usize = 10_000;

    /// The ordering `Auto` stands for on a system of `dim` unknowns (`Metis` and `Amd` are returned as
    /// they are).
    pub fn resolve(self, dim: usize) -> Ordering {
        match self {
            Ordering::Auto if dim >= Self::AUTO_METIS_MIN_DOFS => Ordering::Metis,
            Ordering::Auto => Ordering::Amd,
            o => o,
        }
    }

    /// The names a scene's `[solve] ordering` takes, in the order of the variants.
    pub const NAMES: [&'static str; 3] = ["auto", "metis", "amd"];

    /// The ordering of a name of [`Ordering::NAMES`], `None` for any other.
    pub fn from_name(name: &str) -> Option<Ordering> {
        match name {
            "auto" => Some(Ordering::Auto),
            "metis" => Some(Ordering::Metis),
            "amd" => Some(Ordering::Amd),
            _ => None,
        }
    }

    /// The name the scene file and summary.json use.
    pub fn name(self) -> &'static str {
        match self {
            Ordering::Auto => "auto",
            Ordering::Metis => "metis",
            Ordering::Amd => "amd",
        }
    }
}

/// A permutation of `0..n`: `fwd[new] = old`, `inv[old] = new`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Permutation {
    pub fwd: Vec<u32>,
    pub inv: Vec<u32>,
}

impl Permutation {
    /// The permutation `fwd` (`fwd[new] = old`) with its inverse.
    pub(crate) fn from_fwd(fwd: Vec<u32>) -> Permutation {
        let mut inv = vec![u32::MAX; fwd.len()];
        for (new, &old) in fwd.iter().enumerate() {
            debug_assert_eq!(inv[old as usize], u32::MAX, "not a permutation");
            inv[old as usize] = new as u32;
        }
        Permutation { fwd, inv }
    }
}

/// The fill-reducing permutation of the symmetric matrix whose upper triangle is stored in CSC form
/// (`col_ptr`, `row_idx`, rows sorted, the diagonal present) under `ordering` (`Metis` or `Amd`).
/// `node[j]` is the node of unknown `j`: non-decreasing, the unknowns of one node consecutive.
pub(crate) fn permutation(
    ordering: Ordering,
    col_ptr: &[u32],
    row_idx: &[u32],
    node: &[u32],
) -> Result<Permutation, IntegrateError> {
    let dim = col_ptr.len() - 1;
    let fwd = match ordering {
        Ordering::Amd | Ordering::Auto => amd_order(col_ptr, row_idx)?,
        Ordering::Metis => {
            let mut graph = NodeGraph::new(col_ptr, row_idx, node);
            let node_order = graph.nested_dissection()?;
            // expand: each node's unknowns, consecutively, in the node's new place
            let mut fwd = Vec::with_capacity(dim);
            for &n in &node_order {
                let (a, b) = (graph.first[n as usize], graph.first[n as usize + 1]);
                fwd.extend(a..b);
            }
            fwd
        }
    };
    debug_assert_eq!(fwd.len(), dim);
    Ok(Permutation::from_fwd(fwd))
}

/// The elimination tree of the upper-CSC pattern: `parent[j]`, or `-1` for a root (faer's simplicial
/// symbolic pre-factorisation).
fn elimination_tree(col_ptr: &[u32], row_idx: &[u32]) -> Vec<i32> {
    let n = col_ptr.len() - 1;
    let mut parent = vec![0i32; n];
    let mut counts = vec![0u32; n];
    let a = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
    let mut mem = MemBuffer::new(
        faer::sparse::linalg::cholesky::simplicial::prefactorize_symbolic_cholesky_scratch::<u32>(
            n,
            row_idx.len(),
        ),
    );
    faer::sparse::linalg::cholesky::simplicial::prefactorize_symbolic_cholesky(
        &mut parent,
        &mut counts,
        a,
        MemStack::new(&mut mem),
    );
    parent
}

/// A postorder of the elimination tree of the upper-CSC pattern (`post[new] = old`): each subtree's
/// columns consecutive, children before their parent, in increasing order. Reordering by it leaves the
/// fill unchanged and makes every chain of the tree a run of consecutive columns, which is what faer's
/// supernode detection looks for; faer composes no postorder with a custom or identity ordering, and
/// METIS's order (separators last, leaves by minimum degree) is not one.
pub(crate) fn postorder(col_ptr: &[u32], row_idx: &[u32]) -> Vec<u32> {
    let n = col_ptr.len() - 1;
    let parent = elimination_tree(col_ptr, row_idx);
    // children lists in increasing order (CSR by parent)
    let mut first = vec![0u32; n + 1];
    for &p in &parent {
        if p >= 0 {
            first[p as usize + 1] += 1;
        }
    }
    for j in 0..n {
        first[j + 1] += first[j];
    }
    let mut next = first[..n].to_vec();
    let mut child = vec![0u32; first[n] as usize];
    for (j, &p) in parent.iter().enumerate() {
        if p >= 0 {
            child[next[p as usize] as usize] = j as u32;
            next[p as usize] += 1;
        }
    }
    let mut post = Vec::with_capacity(n);
    let mut stack: Vec<(u32, u32)> = Vec::new();
    for root in (0..n).filter(|&j| parent[j] < 0) {
        stack.push((root as u32, first[root]));
        while let Some(&mut (v, ref mut k)) = stack.last_mut() {
            if *k < first[v as usize + 1] {
                let c = child[*k as usize];
                *k += 1;
                stack.push((c, first[c as usize]));
            } else {
                post.push(v);
                stack.pop();
            }
        }
    }
    debug_assert_eq!(post.len(), n);
    post
}

fn amd_order(col_ptr: &[u32], row_idx: &[u32]) -> Result<Vec<u32>, IntegrateError> {
    let dim = col_ptr.len() - 1;
    let fail = |what: String| IntegrateError::Solver {
        solver: "cholesky",
        step: None,
        reason: format!("the AMD ordering failed ({what}): the system is too large for memory"),
    };
    let mut fwd = vec![0u32; dim];
    let mut inv = vec![0u32; dim];
    let a = SymbolicSparseColMatRef::new_checked(dim, dim, col_ptr, None, row_idx);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<u32>(dim, row_idx.len()))
        .map_err(|e| fail(format!("{e:?}")))?;
    amd::order(
        &mut fwd,
        &mut inv,
        a,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| fail(format!("{e:?}")))?;
    Ok(fwd)
}

/// The node adjacency graph in METIS's CSR form, and each node's range of unknowns.
struct NodeGraph {
    /// `first[n]..first[n + 1]`: the unknowns of node `n` (renumbered `0..nodes`).
    first: Vec<u32>,
    xadj: Vec<metis_sys::idx_t>,
    adjncy: Vec<metis_sys::idx_t>,
    /// Free DOFs per node.
    weight: Vec<metis_sys::idx_t>,
}

impl NodeGraph {
    fn new(col_ptr: &[u32], row_idx: &[u32], node: &[u32]) -> NodeGraph {
        let dim = col_ptr.len() - 1;
        // renumber the nodes 0..nodes in order of their first unknown
        let mut local = vec![0u32; dim];
        let mut first = Vec::new();
        for j in 0..dim {
            if j == 0 || node[j] != node[j - 1] {
                debug_assert!(
                    j == 0 || node[j] > node[j - 1],
                    "a node's unknowns are consecutive"
                );
                first.push(j as u32);
            }
            local[j] = first.len() as u32 - 1;
        }
        let nodes = first.len();
        first.push(dim as u32);
        // the upper pairs (a < b), each once: column j's rows are nodes <= local[j]
        let mut upper: Vec<Vec<u32>> = vec![Vec::new(); nodes];
        let mut seen = vec![u32::MAX; nodes];
        for j in 0..dim {
            let b = local[j];
            for &i in &row_idx[col_ptr[j] as usize..col_ptr[j + 1] as usize] {
                let a = local[i as usize];
                if a != b && seen[a as usize] != b {
                    seen[a as usize] = b;
                    upper[b as usize].push(a);
                }
            }
        }
        let mut degree = vec![0usize; nodes];
        for (b, list) in upper.iter().enumerate() {
            degree[b] += list.len();
            for &a in list {
                degree[a as usize] += 1;
            }
        }
        let mut xadj = Vec::with_capacity(nodes + 1);
        xadj.push(0);
        for d in &degree {
            xadj.push(xadj.last().copied().unwrap_or(0) + *d as metis_sys::idx_t);
        }
        let mut fill: Vec<usize> = xadj[..nodes].iter().map(|&x| x as usize).collect();
        let mut adjncy = vec![0; xadj[nodes] as usize];
        for (b, list) in upper.iter().enumerate() {
            for &a in list {
                adjncy[fill[b]] = a as metis_sys::idx_t;
                fill[b] += 1;
                adjncy[fill[a as usize]] = b as metis_sys::idx_t;
                fill[a as usize] += 1;
            }
        }
        let weight = first
            .windows(2)
            .map(|w| (w[1] - w[0]) as metis_sys::idx_t)
            .collect();
        NodeGraph {
            first,
            xadj,
            adjncy,
            weight,
        }
    }

    fn nodes(&self) -> usize {
        self.first.len() - 1
    }

    /// METIS's nested-dissection order of the nodes (`order[new] = old`).
    fn nested_dissection(&mut self) -> Result<Vec<u32>, IntegrateError> {
        static METIS: Mutex<()> = Mutex::new(());
        let n = self.nodes();
        if self.adjncy.is_empty() {
            // no coupling, no fill: any order is optimal
            return Ok((0..n as u32).collect());
        }
        let too_large = || IntegrateError::Solver {
            solver: "cholesky",
            step: None,
            reason: format!(
                "the node graph ({n} nodes) is too large for METIS's 32-bit indices: use ordering = \"amd\""
            ),
        };
        let mut nvtxs = metis_sys::idx_t::try_from(n).map_err(|_| too_large())?;
        if self.adjncy.len() > metis_sys::idx_t::MAX as usize {
            return Err(too_large());
        }
        let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
        let mut perm = vec![0 as metis_sys::idx_t; n];
        let mut iperm = vec![0 as metis_sys::idx_t; n];
        let uniform = self.weight.iter().all(|&w| w == self.weight[0]);
        let status = {
            let _guard = METIS.lock().unwrap_or_else(|p| p.into_inner());
            // SAFETY: the arrays have the sizes METIS_NodeND reads and writes (xadj n + 1, adjncy
            // xadj[n], vwgt and both permutations n, options METIS_NOPTIONS); METIS keeps no pointer
            // past the call; the lock serialises its global random state.
            unsafe {
                metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
                options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
                options[metis_sys::moptions_et_METIS_OPTION_SEED as usize] = 1;
                metis_sys::METIS_NodeND(
                    &mut nvtxs,
                    self.xadj.as_mut_ptr(),
                    self.adjncy.as_mut_ptr(),
                    if uniform {
                        std::ptr::null_mut()
                    } else {
                        self.weight.as_mut_ptr()
                    },
                    options.as_mut_ptr(),
                    perm.as_mut_ptr(),
                    iperm.as_mut_ptr(),
                )
            }
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            let what = match status {
                metis_sys::rstatus_et_METIS_ERROR_MEMORY => "out of memory",
                metis_sys::rstatus_et_METIS_ERROR_INPUT => "invalid input graph",
                _ => "internal error",
            };
            return Err(IntegrateError::Solver {
                solver: "cholesky",
                step: None,
                reason: format!(
                    "METIS nested dissection failed ({what}, status {status}) on a {n}-node graph: use \
                     ordering = \"amd\""
                ),
            });
        }
        // METIS's perm is new -> old
        let order: Vec<u32> = perm.iter().map(|&p| p as u32).collect();
        let mut seen = vec![false; n];
        for &o in &order {
            if (o as usize) >= n || std::mem::replace(&mut seen[o as usize], true) {
                return Err(IntegrateError::Solver {
                    solver: "cholesky",
                    step: None,
                    reason:
                        "METIS returned an order that is not a permutation: use ordering = \"amd\""
                            .into(),
                });
            }
        }
        Ok(order)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The upper CSC pattern of a path of `nodes` nodes with `width` unknowns each (full blocks).
    fn path(nodes: usize, width: usize) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
        let dim = nodes * width;
        let mut col_ptr = vec![0u32];
        let mut row_idx = Vec::new();
        let node: Vec<u32> = (0..dim).map(|j| (j / width) as u32).collect();
        for j in 0..dim {
            let n = j / width;
            let lo = n.saturating_sub(1) * width;
            row_idx.extend((lo..=j).map(|i| i as u32));
            col_ptr.push(row_idx.len() as u32);
        }
        (col_ptr, row_idx, node)
    }

    #[test]
    fn metis_expands_nodes_to_consecutive_unknowns_and_is_a_permutation() {
        let (col_ptr, row_idx, node) = path(50, 3);
        let p = permutation(Ordering::Metis, &col_ptr, &row_idx, &node).unwrap();
        assert_eq!(p.fwd.len(), 150);
        let mut sorted = p.fwd.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..150).collect::<Vec<u32>>());
        for (old, &new) in p.inv.iter().enumerate() {
            assert_eq!(p.fwd[new as usize] as usize, old);
        }
        // the three unknowns of a node stay together and in order
        for chunk in p.fwd.chunks(3) {
            assert_eq!(chunk[0] % 3, 0);
            assert_eq!(chunk[1], chunk[0] + 1);
            assert_eq!(chunk[2], chunk[0] + 2);
        }
        // nested dissection of a path does not eliminate it in its natural order
        assert_ne!(p.fwd, (0..150).collect::<Vec<u32>>());
    }

    #[test]
    fn metis_is_deterministic_and_handles_a_graph_without_edges() {
        let (col_ptr, row_idx, node) = path(40, 3);
        let a = permutation(Ordering::Metis, &col_ptr, &row_idx, &node).unwrap();
        let b = permutation(Ordering::Metis, &col_ptr, &row_idx, &node).unwrap();
        assert_eq!(a, b);
        // diagonal only
        let col_ptr: Vec<u32> = (0..=6).collect();
        let row_idx: Vec<u32> = (0..6).collect();
        let node = vec![0, 0, 0, 1, 1, 1];
        let p = permutation(Ordering::Metis, &col_ptr, &row_idx, &node).unwrap();
        assert_eq!(p.fwd, vec![0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn the_postorder_is_a_permutation_with_children_before_parents() {
        // a 2D-like pattern: unknown j couples to j + 1 and j + 7, numbered so the tree is not in order
        let n = 60;
        let mut col_ptr = vec![0u32];
        let mut row_idx = Vec::new();
        let scramble = |j: usize| (j * 37) % n;
        let mut cols: Vec<Vec<u32>> = vec![vec![]; n];
        for j in 0..n {
            for d in [1, 7] {
                if j + d < n {
                    let (a, b) = (scramble(j), scramble(j + d));
                    cols[a.max(b)].push(a.min(b) as u32);
                }
            }
        }
        for (j, mut c) in cols.into_iter().enumerate() {
            c.push(j as u32);
            c.sort_unstable();
            c.dedup();
            row_idx.extend(c);
            col_ptr.push(row_idx.len() as u32);
        }
        let post = postorder(&col_ptr, &row_idx);
        let mut sorted = post.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
        // parent of each column from faer, then: parent's position after the child's
        let parent = elimination_tree(&col_ptr, &row_idx);
        let mut at = vec![0usize; n];
        for (new, &old) in post.iter().enumerate() {
            at[old as usize] = new;
        }
        assert!(parent.iter().any(|&p| p >= 0));
        for (j, &p) in parent.iter().enumerate() {
            if p >= 0 {
                assert!(at[p as usize] > at[j], "column {j} after its parent {p}");
            }
        }
        // and each subtree is consecutive: a node's descendants sit right before it
        let mut size = vec![1usize; n];
        for &old in &post {
            let p = parent[old as usize];
            if p >= 0 {
                size[p as usize] += size[old as usize];
            }
        }
        for j in 0..n {
            let p = parent[j];
            if p >= 0 {
                let lo = at[p as usize] + 1 - size[p as usize];
                assert!(at[j] >= lo, "column {j} outside its parent's subtree");
            }
        }
    }

    #[test]
    fn auto_resolves_by_size() {
        assert_eq!(Ordering::Auto.resolve(10), Ordering::Amd);
        assert_eq!(
            Ordering::Auto.resolve(Ordering::AUTO_METIS_MIN_DOFS),
            Ordering::Metis
        );
        assert_eq!(Ordering::Amd.resolve(10_000_000), Ordering::Amd);
        assert_eq!(Ordering::Metis.resolve(3), Ordering::Metis);
    }
}
