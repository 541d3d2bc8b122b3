//! Distance to the nearest demonstration: a k-d tree (Bentley 1975) over
//! points of `D` coordinates, exact Euclidean nearest-neighbour distance.
//!
//! The distribution-shift study asks how far each driven state is from the
//! demonstrations in the normalised feature space the network sees; with
//! ~30 000 demonstration rows and ~10⁶ queries brute force would cost
//! 3·10¹⁰ distances. The tree is built once (median splits, `O(n log n)`)
//! and answers a query by descending to the query's leaf and visiting a far
//! side only when the splitting plane is closer than the best point so far.
//!
//! ```
//! use ualfd_studies::nearest::KdTree;
//! let tree = KdTree::new(vec![[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]]);
//! assert_eq!(tree.nearest_distance(&[3.0, 3.0]), Some(1.0));
//! assert_eq!(KdTree::<2>::new(Vec::new()).nearest_distance(&[0.0, 0.0]), None);
//! ```

/// Points below this many in a subtree are searched linearly.
const LEAF: usize = 8;

/// An exact nearest-neighbour index over `D`-dimensional points.
#[derive(Clone, Debug)]
pub struct KdTree<const D: usize> {
    /// The points, reordered so that every subtree is a contiguous range
    /// with its splitting point in the middle.
    points: Vec<[f32; D]>,
}

impl<const D: usize> KdTree<D> {
    /// Builds the tree; points with a non-finite coordinate are dropped (they
    /// have no distance to anything).
    pub fn new(mut points: Vec<[f32; D]>) -> Self {
        points.retain(|p| p.iter().all(|v| v.is_finite()));
        build(&mut points, 0);
        KdTree { points }
    }

    /// Points held.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// No points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The Euclidean distance from `q` to the nearest point; `None` if the
    /// tree is empty or `q` is not finite.
    pub fn nearest_distance(&self, q: &[f32; D]) -> Option<f32> {
        if self.points.is_empty() || !q.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut best = f32::INFINITY;
        search(&self.points, 0, q, &mut best);
        Some(best.sqrt())
    }
}

fn squared(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn build<const D: usize>(points: &mut [[f32; D]], depth: usize) {
    if points.len() <= LEAF || D == 0 {
        return;
    }
    let axis = depth % D;
    let mid = points.len() / 2;
    points.select_nth_unstable_by(mid, |a, b| a[axis].total_cmp(&b[axis]));
    let (left, right) = points.split_at_mut(mid);
    build(left, depth + 1);
    build(&mut right[1..], depth + 1);
}

fn search<const D: usize>(points: &[[f32; D]], depth: usize, q: &[f32; D], best: &mut f32) {
    if points.len() <= LEAF || D == 0 {
        for p in points {
            *best = best.min(squared(p, q));
        }
        return;
    }
    let axis = depth % D;
    let mid = points.len() / 2;
    let split = &points[mid];
    *best = best.min(squared(split, q));
    let diff = q[axis] - split[axis];
    let (near, far) =
        if diff < 0.0 { (&points[..mid], &points[mid + 1..]) } else { (&points[mid + 1..], &points[..mid]) };
    search(near, depth + 1, q, best);
    if diff * diff < *best {
        search(far, depth + 1, q, best);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn brute<const D: usize>(points: &[[f32; D]], q: &[f32; D]) -> f32 {
        points.iter().map(|p| squared(p, q)).fold(f32::INFINITY, f32::min).sqrt()
    }

    #[test]
    fn hand_built_set() {
        // A unit cube's corners in 3-D and one far point.
        let mut pts: Vec<[f32; 3]> =
            (0..8).map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32]).collect();
        pts.push([10.0, 10.0, 10.0]);
        let t = KdTree::new(pts);
        assert_eq!(t.len(), 9);
        assert_eq!(t.nearest_distance(&[0.0, 0.0, 0.0]), Some(0.0), "a point of the set");
        assert_eq!(t.nearest_distance(&[0.5, 0.5, 0.5]), Some(0.75f32.sqrt()), "the centre");
        assert_eq!(t.nearest_distance(&[1.0, 1.0, 4.0]), Some(3.0), "above a corner");
        assert_eq!(t.nearest_distance(&[10.0, 10.0, 12.0]), Some(2.0), "beside the far point");
        assert_eq!(t.nearest_distance(&[f32::NAN, 0.0, 0.0]), None);
        let with_nan = KdTree::new(vec![[f32::NAN, 0.0], [1.0, 1.0]]);
        assert_eq!((with_nan.len(), with_nan.nearest_distance(&[1.0, 2.0])), (1, Some(1.0)));
    }

    #[test]
    fn matches_brute_force_on_random_points_with_duplicates() {
        let mut rng = StdRng::seed_from_u64(7);
        for n in [1usize, 2, 9, 100, 3000] {
            let mut pts: Vec<[f32; 7]> =
                (0..n).map(|_| core::array::from_fn(|_| rng.random_range(-3.0..3.0))).collect();
            // Duplicates and points on the splitting planes.
            pts.extend_from_within(..n / 3);
            let tree = KdTree::new(pts.clone());
            for _ in 0..200 {
                let q: [f32; 7] = core::array::from_fn(|_| rng.random_range(-5.0..5.0));
                assert_eq!(tree.nearest_distance(&q), Some(brute(&pts, &q)), "n = {n}, q = {q:?}");
            }
        }
    }
}
