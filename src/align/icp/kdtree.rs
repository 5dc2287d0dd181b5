//! The k-d tree behind ICP's nearest-neighbour search: 3D, f64, exact, built once per target
//! and queried with a bound.
//!
//! Layout: the points are reordered so every leaf is a run of at most [`LEAF`] points in
//! three coordinate arrays (the leaf scan reads them in order), padded to a fixed number of
//! slots, a multiple of four, with infinitely far points; beside them the original index of
//! each. The tree is implicit and complete: node `i` has children `2i + 1`
//! and `2i + 2`, every leaf lies at the same depth, and a node splits its points at their
//! middle by the median along the widest axis of its box, so the halves differ by at most
//! one point and a node needs no child or range fields, only its axis and the gap along it:
//! the largest coordinate of the lower half and the smallest of the upper (as nanoflann's
//! `divlow` / `divhigh`, which bound the far side more tightly than the split plane would).
//!
//! The search keeps, per axis, the distance from the query to the box of the current node
//! (Arya & Mount's incremental distance, as nanoflann and kiddo do) and skips a subtree whose
//! box is not closer than the best distance found so far. The bound is exact: every point
//! of a skipped box is at least as far as the box (each axis difference is at least the box
//! offset, rounding is monotonic, and both sums are evaluated in the same order, unfused),
//! so the answer is the true nearest neighbour in f64, not an approximation.

/// Points per leaf at most. Measured on the icp-peers clouds (whole registrations, A/B in
/// one run, load average 7–11; docs/benchmarks.md, "ICP registration"): on autzen 64 took
/// 0.80 / 0.75 s (point-to-point / point-to-plane) where 16 took 1.29 / 0.92 and 8 took
/// 1.53 / 1.20; in another run 32 and 128 took 1.14 / 1.20 and 1.19 / 1.09 against 1.09 /
/// 1.04 for 64; about even on the small clouds. Callgrind counts about the same
/// instructions for 32 and 64: the larger leaves win on fewer mispredicted branches.
pub(super) const LEAF: usize = 64;

/// No point: the position returned when nothing lies within the bound.
pub(super) const NONE: u32 = u32::MAX;

/// A k-d tree over f64 points (see the module documentation).
pub(super) struct KdTree {
    /// Coordinates in tree order: leaf `l` (node `nodes.len() + l`) in the positions
    /// `l * slots..(l + 1) * slots`, its unused slots infinitely far.
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    /// `index[pos]`: the caller's index of the point at tree position `pos` ([`NONE`] for an
    /// unused slot).
    index: Vec<u32>,
    /// The inner nodes, `nodes[i]` for node i of the implicit layout: 2^depth − 1 of them.
    nodes: Vec<Node>,
    /// Slots per leaf: the largest leaf rounded up to a multiple of four.
    slots: usize,
    /// The number of points.
    len: usize,
}

/// An inner node: its split axis and the gap along it.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    /// The largest coordinate along `axis` in the lower half.
    low_max: f64,
    /// The smallest coordinate along `axis` in the upper half.
    high_min: f64,
    /// 0, 1 or 2.
    axis: usize,
}

/// A subtree still to search: its node and the per-axis distances from the query to its
/// box.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pending {
    node: usize,
    off: [f64; 3],
}

/// Search stack entries: at most one per level, and below 2³² points the tree has fewer
/// than 32 levels.
const STACK: usize = 32;

/// The scratch space of [`KdTree::nearest`].
pub(super) type Stack = [Pending; STACK];

/// A fresh [`Stack`].
pub(super) fn stack() -> Stack {
    [Pending { node: 0, off: [0.0; 3] }; STACK]
}

/// The best point found so far: its squared distance and tree position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Best {
    pub(super) d2: f64,
    pub(super) pos: u32,
}

/// The squared distance, always evaluated as (dx² + dy²) + dz², the order the pruning bound
/// relies on.
#[inline(always)]
fn dist2(dx: f64, dy: f64, dz: f64) -> f64 {
    dx * dx + dy * dy + dz * dz
}

impl KdTree {
    /// Builds the tree over `points` (finite, fewer than `u32::MAX` of them: the caller
    /// checks both).
    pub(super) fn new(points: &[[f64; 3]]) -> Self {
        let n = points.len();
        debug_assert!(n < NONE as usize);
        // The fewest levels that bring every leaf to LEAF points or fewer: a node at depth
        // d holds ⌊n / 2^d⌋ or ⌈n / 2^d⌉ points.
        let mut depth = 0;
        while n.div_ceil(1 << depth) > LEAF {
            depth += 1;
        }
        let leaves = 1usize << depth;
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = vec![Node::default(); leaves - 1];
        let mut start = vec![0u32; leaves + 1];
        if n > 0 {
            let mut lo = points[0];
            let mut hi = points[0];
            for p in points {
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
            let mut b = Build { points, nodes: &mut nodes, start: &mut start };
            b.split(&mut order, 0, 0, [lo, hi]);
        }
        start[leaves] = n as u32;
        let slots = n.div_ceil(leaves).div_ceil(4).max(1) * 4;
        let mut index = vec![NONE; leaves * slots];
        let mut coords = [(); 3].map(|_| vec![f64::INFINITY; leaves * slots]);
        for l in 0..leaves {
            let run = &order[start[l] as usize..start[l + 1] as usize];
            for (k, &i) in run.iter().enumerate() {
                index[l * slots + k] = i;
                for a in 0..3 {
                    coords[a][l * slots + k] = points[i as usize][a];
                }
            }
        }
        let [x, y, z] = coords;
        Self { x, y, z, index, nodes, slots, len: n }
    }

    /// The number of points.
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// The caller's index of the point at tree position `pos`.
    #[inline]
    pub(super) fn index(&self, pos: u32) -> u32 {
        self.index[pos as usize]
    }

    /// The squared distance from `q` to the point at tree position `pos`.
    #[inline(always)]
    pub(super) fn dist2_to(&self, q: [f64; 3], pos: u32) -> f64 {
        let p = pos as usize;
        dist2(q[0] - self.x[p], q[1] - self.y[p], q[2] - self.z[p])
    }

    /// One step down from inner node `node` towards `q`: the near child, and the far child
    /// with its box offsets (`off` with the axis of the split replaced by the distance to
    /// the far half).
    #[inline(always)]
    fn step(&self, node: usize, q: &[f64; 3], off: [f64; 3]) -> (usize, Pending) {
        let Node { low_max, high_min, axis } = self.nodes[node];
        let qa = q[axis];
        let right = qa >= high_min;
        let gap = if right { qa - low_max } else { high_min - qa };
        let near = 2 * node + 1 + usize::from(right);
        let far = 2 * node + 2 - usize::from(right);
        let off = [
            if axis == 0 { gap } else { off[0] },
            if axis == 1 { gap } else { off[1] },
            if axis == 2 { gap } else { off[2] },
        ];
        (near, Pending { node: far, off })
    }

    /// Replaces `best` by the point nearest to `q` if one is strictly closer than `best.d2`;
    /// `best` is unchanged otherwise. Start from `Best { d2: r², pos: NONE }` for the
    /// nearest point within r (exclusive), or from a known point and its distance to bound
    /// the search by it. Among equally near points the result depends on the tree only, so
    /// it is the same for every caller, thread and SIMD tier.
    ///
    /// Depth first with an explicit stack (no recursion, so the whole search inlines into
    /// the caller and is compiled for its SIMD tier): the near child first, the far child
    /// pushed with its box offsets when its box is closer than the best so far, and
    /// checked again when popped, as the best may have improved since. `stack` is scratch
    /// space, reused across calls.
    #[inline(always)]
    pub(super) fn nearest(&self, q: [f64; 3], best: &mut Best, stack: &mut Stack) {
        if self.len == 0 {
            return;
        }
        let inner = self.nodes.len();
        stack[0] = Pending { node: 0, off: [0.0; 3] };
        let mut depth = 1;
        while depth > 0 {
            depth -= 1;
            let Pending { mut node, off } = stack[depth];
            if dist2(off[0], off[1], off[2]) >= best.d2 {
                continue;
            }
            while node < inner {
                let (near, far) = self.step(node, &q, off);
                if dist2(far.off[0], far.off[1], far.off[2]) < best.d2 {
                    stack[depth] = far;
                    depth += 1;
                }
                node = near;
            }
            self.scan(node - inner, &q, best);
        }
    }

    /// The slots of leaf `leaf`, four at a time (the lanes compile to one vector each on
    /// AVX2); unused slots are infinitely far and never chosen.
    #[inline(always)]
    fn scan(&self, leaf: usize, q: &[f64; 3], best: &mut Best) {
        let lo = leaf * self.slots;
        let end = lo + self.slots;
        let (x, y, z) = (&self.x[lo..end], &self.y[lo..end], &self.z[lo..end]);
        let mut m = [best.d2; 4];
        for ((x, y), z) in x.chunks_exact(4).zip(y.chunks_exact(4)).zip(z.chunks_exact(4)) {
            for l in 0..4 {
                let d2 = dist2(q[0] - x[l], q[1] - y[l], q[2] - z[l]);
                m[l] = if d2 < m[l] { d2 } else { m[l] };
            }
        }
        let least = m.iter().fold(best.d2, |a, &b| if b < a { b } else { a });
        if least < best.d2 {
            // Found a closer point (rare after the first leaf): which one it was.
            let k = (0..x.len())
                .find(|&k| dist2(q[0] - x[k], q[1] - y[k], q[2] - z[k]) == least)
                .expect("the least distance came from one of these points");
            *best = Best { d2: least, pos: (lo + k) as u32 };
        }
    }

    /// The `k` points nearest to `q`, nearest first, as (tree position, squared distance);
    /// all points when there are fewer than `k`. Not on ICP's hot path (normal estimation,
    /// tests), so recursive and plain.
    pub(super) fn nearest_k(&self, q: [f64; 3], k: usize) -> Vec<(u32, f64)> {
        let mut found = Vec::with_capacity(k.min(self.len()) + 1);
        if k > 0 && self.len > 0 {
            self.search_k(0, &q, [0.0; 3], k, &mut found);
        }
        found
    }

    /// k-nearest search below `node`: `found` is sorted by distance and never longer than
    /// `k`.
    fn search_k(
        &self,
        node: usize,
        q: &[f64; 3],
        off: [f64; 3],
        k: usize,
        found: &mut Vec<(u32, f64)>,
    ) {
        let inner = self.nodes.len();
        if node >= inner {
            let leaf = node - inner;
            for pos in leaf * self.slots..(leaf + 1) * self.slots {
                if self.index[pos] == NONE {
                    continue;
                }
                let d2 = self.dist2_to(*q, pos as u32);
                if found.len() == k && d2 >= found[k - 1].1 {
                    continue;
                }
                let at = found.partition_point(|e| e.1 <= d2);
                found.insert(at, (pos as u32, d2));
                found.truncate(k);
            }
            return;
        }
        let (near, far) = self.step(node, q, off);
        self.search_k(near, q, off, k, found);
        let bound = if found.len() == k { found[k - 1].1 } else { f64::INFINITY };
        if dist2(far.off[0], far.off[1], far.off[2]) < bound {
            self.search_k(far.node, q, far.off, k, found);
        }
    }
}

/// The state of a build: the points and the node and leaf tables being filled.
struct Build<'a> {
    points: &'a [[f64; 3]],
    nodes: &'a mut [Node],
    start: &'a mut [u32],
}

impl Build<'_> {
    /// Node `node` holds `order` (its points, from position `first` on) within `bounds`
    /// (lower and upper corner): a leaf records where it starts; an inner node splits at
    /// the middle by the median along the box's widest axis and recurses into both halves.
    fn split(&mut self, order: &mut [u32], node: usize, first: usize, bounds: [[f64; 3]; 2]) {
        let inner = self.nodes.len();
        if node >= inner {
            self.start[node - inner] = first as u32;
            return;
        }
        let [lo, hi] = bounds;
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
            0
        } else if ext[1] >= ext[2] {
            1
        } else {
            2
        };
        let mid = order.len() / 2;
        let points = self.points;
        let key = |i: &u32| points[*i as usize][axis];
        order.select_nth_unstable_by(mid, |i, j| key(i).total_cmp(&key(j)));
        let high_min = key(&order[mid]);
        // An inner node holds at least LEAF points, so the lower half is not empty.
        let low_max = order[..mid].iter().map(key).fold(f64::NEG_INFINITY, f64::max);
        self.nodes[node] = Node { low_max, high_min, axis };
        let (left, right) = order.split_at_mut(mid);
        let mut left_hi = hi;
        left_hi[axis] = low_max;
        let mut right_lo = lo;
        right_lo[axis] = high_min;
        self.split(left, 2 * node + 1, first, [lo, left_hi]);
        self.split(right, 2 * node + 2, first + mid, [right_lo, hi]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic points with clusters, duplicates and a flat patch.
    fn cloud(n: usize) -> Vec<[f64; 3]> {
        let mut s = 0x2545_F491_4F6C_DD1D_u64;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|i| match i % 5 {
                0 => [r() * 10.0, r() * 10.0, 0.0],
                1 => [3.0 + r() * 0.01, 4.0 + r() * 0.01, 5.0],
                2 => [1.0, 1.0, 1.0],
                _ => [r() * 10.0 - 2.0, r() * 8.0, r() * 3.0],
            })
            .collect()
    }

    fn brute(points: &[[f64; 3]], q: [f64; 3]) -> f64 {
        points
            .iter()
            .map(|p| dist2(q[0] - p[0], q[1] - p[1], q[2] - p[2]))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn leaves_are_small_and_cover_every_point_once() {
        for n in [1, 2, 15, 16, 17, 33, 100, 1000, 4099] {
            let pts = cloud(n);
            let tree = KdTree::new(&pts);
            assert_eq!(tree.len(), n);
            let leaves = tree.nodes.len() + 1;
            assert!(tree.slots.is_multiple_of(4) && tree.slots <= LEAF.div_ceil(4) * 4, "n = {n}");
            assert_eq!(tree.index.len(), leaves * tree.slots);
            let mut seen: Vec<u32> = tree.index.iter().copied().filter(|&i| i != NONE).collect();
            seen.sort_unstable();
            assert!(seen.iter().enumerate().all(|(i, &v)| v == i as u32), "n = {n}");
            for (pos, &i) in tree.index.iter().enumerate() {
                let stored = [tree.x[pos], tree.y[pos], tree.z[pos]];
                if i == NONE {
                    assert!(stored.iter().all(|c| *c == f64::INFINITY));
                } else {
                    assert_eq!(stored, pts[i as usize]);
                }
            }
        }
    }

    #[test]
    fn nearest_matches_brute_force() {
        for n in [1, 2, 15, 16, 17, 33, 100, 1000, 4099] {
            let pts = cloud(n);
            let tree = KdTree::new(&pts);
            let st = &mut stack();
            for q in cloud(300).iter().map(|p| [p[0] * 1.3 - 1.0, p[1] - 0.5, p[2] * 2.0]) {
                let want = brute(&pts, q);
                let mut best = Best { d2: f64::INFINITY, pos: NONE };
                tree.nearest(q, &mut best, st);
                assert_eq!(best.d2, want, "n = {n}, q = {q:?}");
                let j = tree.index(best.pos) as usize;
                assert_eq!(best.d2, dist2(q[0] - pts[j][0], q[1] - pts[j][1], q[2] - pts[j][2]));
                // Bounded: nothing strictly inside the nearest distance, the same answer
                // from any looser bound, and a known point as bound is kept or beaten.
                let mut tight = Best { d2: want, pos: NONE };
                tree.nearest(q, &mut tight, st);
                assert_eq!(tight.pos, NONE);
                let mut loose = Best { d2: want * 1.5 + 1e-3, pos: NONE };
                tree.nearest(q, &mut loose, st);
                assert_eq!(loose, best);
                let hint = (n / 2) as u32;
                let mut from = Best { d2: tree.dist2_to(q, hint), pos: hint };
                tree.nearest(q, &mut from, st);
                assert_eq!(from.d2, want);
            }
        }
    }

    #[test]
    fn nearest_k_matches_brute_force() {
        let pts = cloud(2000);
        let tree = KdTree::new(&pts);
        for q in cloud(50) {
            let mut all: Vec<f64> =
                pts.iter().map(|p| dist2(q[0] - p[0], q[1] - p[1], q[2] - p[2])).collect();
            all.sort_by(f64::total_cmp);
            for k in [1, 5, 30] {
                let got = tree.nearest_k(q, k);
                let d: Vec<f64> = got.iter().map(|e| e.1).collect();
                assert_eq!(d, all[..k], "k = {k}");
            }
        }
        assert_eq!(KdTree::new(&pts[..3]).nearest_k([0.0; 3], 10).len(), 3);
        assert!(tree.nearest_k([0.0; 3], 0).is_empty());
    }
}
