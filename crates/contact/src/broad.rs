//! The broad phase: which cloth primitives are near which obstacle triangles, before any distance is
//! computed.
//!
//! An obstacle mesh (2 to about 10^5 triangles) is fixed during a time step, while the cloth (10^3 to
//! 10^6 vertices) is queried against it many times (every Newton iteration rebuilds the contact set and
//! bounds its step). So the obstacle's primitive boxes go into a bounding volume hierarchy built once,
//! and the cloth's boxes (a vertex's position, or its swept segment, inflated by the activation
//! distance) are the queries. A query costs about the depth of the tree, `O(log n)`, whatever the size
//! of the cloth; queries are independent and run in parallel in fixed chunks whose results are joined in
//! order, so the pairs come out sorted and identical for any number of threads. Measured, the cost per
//! vertex does not grow with the cloth (10^6 vertices cost what 10^3 do, about 100 ns on one thread) but
//! peaks, 1.5 to 2.6 times higher, where the cloth's spacing is the obstacle's triangle size (10^4
//! vertices in the benchmark): there consecutive queries walk different paths of the tree, so branches
//! mispredict and nodes miss the cache (on a ground of 3,200 triangles the peak is gone).
//!
//! The tree is a binary BVH over the boxes, split at the median of the box centres along the widest axis
//! (balanced, so its depth is at most `log2(n / 4) + 2`, and deterministic: ties broken by index), with
//! up to four boxes in a leaf, stored depth-first in one array (a node's first child follows it) with the
//! leaves' boxes copied next to each other in tree order.
//!
//! Why not a crate: rstar 0.13.1 (an R*-tree; the version that fits the workspace's Rust 1.89, bvh 0.13
//! needing 1.90) was measured against this tree on the scenes of `benches/broad_phase.rs` (the same
//! queries, the same chunked `query_all`, interleaved runs on this 2-core machine, best of 9 or more, ns
//! per cloth vertex on 1 thread for cloths of 1e3 / 1e4 / 1e5 / 1e6 vertices): ground of 20,000
//! triangles, this tree 84 / 143 / 93 / 99, rstar 477 / 457 / 261 / 210; sphere of 19,800 triangles,
//! this tree 70 / 217 / 139 / 117, rstar 323 / 378 / 256 / 233. rstar was 1.7 to 5.7 times slower
//! (its builds were alike, 3 to 9 ms), well outside the 20% within which the workspace takes a crate
//! over its own code, so the tree stays. (A 4-wide tree tested in `f32` was flatter across cloth sizes
//! but slower, 135 to 200 ns, with the vectorisation safe Rust gets.)
//!
//! Boxes are closed (`[lo, hi]` per axis; touching boxes intersect) and in m. A box with a coordinate
//! that is not a number intersects nothing.

use nalgebra::Vector3;
use rayon::prelude::*;

/// An axis-aligned box `[lo.x, hi.x] x [lo.y, hi.y] x [lo.z, hi.z]` (m), closed. The empty box has `lo =
/// +inf`, `hi = -inf`: it intersects nothing, is contained in every box, and is the identity of
/// [`Aabb::union`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The lower corner (m).
    pub lo: Vector3<f64>,
    /// The upper corner (m).
    pub hi: Vector3<f64>,
}

impl Aabb {
    /// The empty box (`lo = +inf`, `hi = -inf`).
    #[inline]
    pub fn empty() -> Aabb {
        Aabb {
            lo: Vector3::repeat(f64::INFINITY),
            hi: Vector3::repeat(f64::NEG_INFINITY),
        }
    }

    /// The box of one point, `lo = hi = p`.
    #[inline]
    pub fn point(p: &Vector3<f64>) -> Aabb {
        Aabb { lo: *p, hi: *p }
    }

    /// The smallest box holding every point (the empty box for none).
    pub fn from_points<'a>(ps: impl IntoIterator<Item = &'a Vector3<f64>>) -> Aabb {
        ps.into_iter()
            .fold(Aabb::empty(), |b, p| b.union(&Aabb::point(p)))
    }

    /// The smallest box holding both: `lo = min(lo_a, lo_b)`, `hi = max(hi_a, hi_b)` per axis.
    #[inline]
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            lo: self.lo.inf(&o.lo),
            hi: self.hi.sup(&o.hi),
        }
    }

    /// The box grown by `r` (m) on every side: `[lo - r, hi + r]` (the empty box stays empty; a negative
    /// `r` shrinks it).
    #[inline]
    pub fn inflated(&self, r: f64) -> Aabb {
        Aabb {
            lo: self.lo.add_scalar(-r),
            hi: self.hi.add_scalar(r),
        }
    }

    /// Whether the closed boxes share a point: on every axis `max(lo_a, lo_b) <= min(hi_a, hi_b)`, that is
    /// `lo_a <= hi_b`, `lo_b <= hi_a`, and neither box inverted (`lo <= hi`: the empty box shares no
    /// point even with the box of all space).
    #[inline]
    pub fn intersects(&self, o: &Aabb) -> bool {
        let axis = |k: usize| {
            (self.lo[k] <= o.hi[k])
                & (o.lo[k] <= self.hi[k])
                & (self.lo[k] <= self.hi[k])
                & (o.lo[k] <= o.hi[k])
        };
        axis(0) & axis(1) & axis(2)
    }

    /// Whether the box holds a point: `lo <= hi` on every axis (false for the empty box and for a
    /// coordinate that is not a number).
    #[inline]
    fn is_valid(&self) -> bool {
        (self.lo.x <= self.hi.x) & (self.lo.y <= self.hi.y) & (self.lo.z <= self.hi.z)
    }

    /// Whether `o` lies inside this box: `lo <= lo_o` and `hi_o <= hi` on every axis (true for an empty
    /// `o`).
    #[inline]
    pub fn contains(&self, o: &Aabb) -> bool {
        self.lo.x <= o.lo.x
            && self.lo.y <= o.lo.y
            && self.lo.z <= o.lo.z
            && o.hi.x <= self.hi.x
            && o.hi.y <= self.hi.y
            && o.hi.z <= self.hi.z
    }
}

/// At most this many boxes in a leaf.
const LEAF_SIZE: usize = 4;

/// Queries per parallel task of [`Bvh::query_all`]: large enough that a task's overhead is a small share
/// of its work, small enough that 10^3 queries still make two tasks (the split never depends on the
/// number of threads).
const QUERY_CHUNK: usize = 512;

/// One node of the tree: its bounds and either its second child (the first is the next node) or, in a
/// leaf, a range of the boxes in tree order. 56 bytes.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// An inner node: the index of its second child. A leaf: the first of its boxes in tree order.
    index: u32,
    /// 0 for an inner node; a leaf's number of boxes (1 to [`LEAF_SIZE`]).
    count: u32,
}

/// A box's centre and id: what the build sorts.
#[derive(Clone, Copy, Debug)]
struct Item {
    centre: Vector3<f64>,
    id: u32,
}

/// A bounding volume hierarchy over a fixed list of boxes (built once per time step over an obstacle's primitives).
///
/// Box `i` of the list given to [`Bvh::new`] has id `i`. A binary tree stored depth-first (a node's first
/// child follows it, so a descent mostly reads forwards), its leaves' boxes copied next to each other in
/// tree order. The structure depends on the boxes only (no randomness, no threads), so two builds from
/// the same boxes answer every query the same way. Memory: 52 bytes per box (its box and id) and about
/// one 56-byte node per box.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// The boxes in tree order (a leaf's are contiguous) ...
    boxes: Vec<Aabb>,
    /// ... and their ids.
    ids: Vec<u32>,
    /// The number of boxes given.
    len: usize,
}

impl Bvh {
    /// The hierarchy over `boxes` (ids `0 .. boxes.len()`, which must fit in `u32`), built top-down: the
    /// boxes of a node are split at the median of their centres along the axis where the centres spread
    /// most (ties by id), until at most four remain (a leaf); bounds are joined bottom-up. The tree is
    /// balanced, at most `log2(n / 4) + 2` levels deep. Boxes that hold no point (empty,
    /// inverted, not a number) intersect nothing and are left out. `O(n log n)` time, `O(n)` memory.
    pub fn new(boxes: &[Aabb]) -> Bvh {
        let mut items: Vec<Item> = boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.is_valid())
            .map(|(i, b)| Item {
                centre: (b.lo + b.hi) * 0.5,
                id: i as u32,
            })
            .collect();
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * items.len().div_ceil(LEAF_SIZE)),
            boxes: Vec::with_capacity(items.len()),
            ids: Vec::with_capacity(items.len()),
            len: boxes.len(),
        };
        if !items.is_empty() {
            bvh.build(boxes, &mut items);
        }
        bvh
    }

    /// Appends the subtree over `items` (not empty) depth-first, returning its bounds.
    fn build(&mut self, boxes: &[Aabb], items: &mut [Item]) -> Aabb {
        let at = self.nodes.len();
        self.nodes.push(Node {
            bounds: Aabb::empty(),
            index: 0,
            count: 0,
        });
        let bounds = if items.len() <= LEAF_SIZE {
            self.nodes[at].index = self.ids.len() as u32;
            self.nodes[at].count = items.len() as u32;
            let mut bounds = Aabb::empty();
            for it in items.iter() {
                let b = boxes[it.id as usize];
                bounds = bounds.union(&b);
                self.boxes.push(b);
                self.ids.push(it.id);
            }
            bounds
        } else {
            let mid = split(items);
            let (first, second) = items.split_at_mut(mid);
            let b0 = self.build(boxes, first);
            self.nodes[at].index = self.nodes.len() as u32;
            let b1 = self.build(boxes, second);
            b0.union(&b1)
        };
        self.nodes[at].bounds = bounds;
        bounds
    }

    /// The number of boxes.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no boxes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends to `out` the ids of every box intersecting `b`, ascending, no duplicates.
    ///
    /// Depth-first descent through the nodes whose bounds intersect `b`, testing each box of a reached
    /// leaf; the ids found are sorted (they are few). The traversal stack lives on the call's stack:
    /// nothing is allocated beyond what `out` grows by.
    pub fn query(&self, b: &Aabb, out: &mut Vec<u32>) {
        // every box in the tree holds a point; a query that holds none meets nothing
        if self.nodes.is_empty() || !b.is_valid() {
            return;
        }
        let start = out.len();
        // second children waiting: at most one per level, and a balanced tree over fewer than 2^32
        // boxes has fewer than 33 levels
        let mut stack = [0u32; 64];
        let mut top = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if overlaps(&n.bounds, b) {
                if n.count == 0 {
                    if top < stack.len() {
                        stack[top] = n.index;
                        top += 1;
                    }
                    node += 1;
                    continue;
                }
                let first = n.index as usize;
                let range = first..first + n.count as usize;
                for (bx, &id) in self.boxes[range.clone()].iter().zip(&self.ids[range]) {
                    if overlaps(bx, b) {
                        out.push(id);
                    }
                }
            }
            if top == 0 {
                break;
            }
            top -= 1;
            node = stack[top] as usize;
        }
        out[start..].sort_unstable();
    }

    /// Every (query index, box id) pair with intersecting boxes, sorted by (query, box): the same result for any rayon thread count.
    ///
    /// The queries are cut into chunks of a fixed size, each answered by [`Bvh::query`] on rayon's pool,
    /// and the chunks' pairs are joined in chunk order. Query indices must fit in `u32`.
    pub fn query_all(&self, queries: &[Aabb]) -> Vec<(u32, u32)> {
        let parts: Vec<Vec<(u32, u32)>> = queries
            .par_chunks(QUERY_CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let mut pairs = Vec::with_capacity(chunk.len() * 4);
                let mut hits = Vec::new();
                for (k, q) in chunk.iter().enumerate() {
                    hits.clear();
                    self.query(q, &mut hits);
                    let qi = (c * QUERY_CHUNK + k) as u32;
                    pairs.extend(hits.iter().map(|&id| (qi, id)));
                }
                pairs
            })
            .collect();
        let mut all = Vec::with_capacity(parts.iter().map(Vec::len).sum());
        for p in &parts {
            all.extend_from_slice(p);
        }
        all
    }
}

/// [`Aabb::intersects`] for two boxes known to hold a point: `lo_a <= hi_b` and `lo_b <= hi_a` on every
/// axis, stopping at the first axis that separates them (in a tree walk, usually the first).
#[inline(always)]
fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    a.lo.x <= b.hi.x
        && b.lo.x <= a.hi.x
        && a.lo.y <= b.hi.y
        && b.lo.y <= a.hi.y
        && a.lo.z <= b.hi.z
        && b.lo.z <= a.hi.z
}

/// Reorders `items` (more than [`LEAF_SIZE`]) about the median of their centres along the axis where
/// they spread most (a spread that is not a number counts as none; ties by id), returning where the
/// second half starts.
fn split(items: &mut [Item]) -> usize {
    let spread = items
        .iter()
        .fold(Aabb::empty(), |b, it| b.union(&Aabb::point(&it.centre)));
    let extent = spread.hi - spread.lo;
    let mut axis = 0;
    for k in 1..3 {
        if extent[k] > extent[axis] {
            axis = k;
        }
    }
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        a.centre[axis]
            .total_cmp(&b.centre[axis])
            .then(a.id.cmp(&b.id))
    });
    mid
}
