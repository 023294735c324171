//! Geometry types on the ground floor: every room (pair physics, neighbour
//! lists, the driver, integrators, observables) uses them, none owns them.

/// A D-vector of f64.
pub type Vector<const D: usize> = nalgebra::SVector<f64, D>;

/// A 3 × 3 tensor, row-major (index 3α + β); 2-D uses the upper-left 2 × 2.
pub type Tensor = [f64; 9];

/// Adds a_α b_β to `t`.
#[inline(always)]
pub fn add_outer<const D: usize>(t: &mut Tensor, a: &Vector<D>, b: &Vector<D>) {
    for al in 0..D {
        for be in 0..D {
            t[3 * al + be] += a[al] * b[be];
        }
    }
}

/// Half the shortest edge of a box: the largest range a minimum-image
/// distance can reach in every direction (the longest allowed cutoff plus
/// skin, the default range of g(r)).
pub fn half_shortest_edge(edges: &[f64]) -> f64 {
    0.5 * edges.iter().copied().fold(f64::INFINITY, f64::min)
}
