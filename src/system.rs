//! Particle storage and the periodic orthorhombic box.
//!
//! Storage order is an implementation detail (it changes when the neighbour
//! list re-sorts particles by cell for memory locality); everything physical is
//! keyed by the stable `tag`, and every output is written in tag order.

use crate::geom::Vector;

/// Periodic orthorhombic box [0, L_1) × … × [0, L_D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimBox<const D: usize> {
    pub l: Vector<D>,
    half: Vector<D>,
}

impl<const D: usize> SimBox<D> {
    pub fn new(l: Vector<D>) -> Self {
        SimBox { l, half: l * 0.5 }
    }
    pub fn volume(&self) -> f64 {
        self.l.iter().product()
    }
    /// Minimum image of a difference of two wrapped positions (|d_k| < L_k).
    /// Exactly odd: `min_image(-d) == -min_image(d)` bit for bit.
    #[inline(always)]
    pub fn min_image(&self, mut d: Vector<D>) -> Vector<D> {
        for k in 0..D {
            if d[k] > self.half[k] {
                d[k] -= self.l[k];
            } else if d[k] < -self.half[k] {
                d[k] += self.l[k];
            }
        }
        d
    }
    /// Wraps x into [0, L) and counts the box crossings in `img`, in O(1) for
    /// any finite coordinate. A coordinate within one edge of the box (every
    /// step the integrator accepts) takes the subtraction path, bit for bit
    /// x ± L; a farther one is first reduced by the exact remainder x mod L
    /// (the crossings, ⌊x/L⌋, saturate at the i32 range). A non-finite
    /// coordinate is left as it is (the step is refused before any use).
    #[inline(always)]
    pub fn wrap(&self, x: &mut Vector<D>, img: &mut [i32; D]) {
        for k in 0..D {
            let l = self.l[k];
            if !x[k].is_finite() {
                continue;
            }
            if x[k] >= 2.0 * l || x[k] < -l {
                let n = (x[k] / l).floor();
                x[k] = x[k].rem_euclid(l);
                img[k] = img[k].saturating_add(n.clamp(i32::MIN as f64, i32::MAX as f64) as i32);
            }
            // At most two passes: x slightly below 0 becomes exactly L after
            // the addition, which then wraps to 0 (`rem_euclid` may round to
            // exactly L in the same way).
            loop {
                if x[k] >= l {
                    x[k] -= l;
                    img[k] = img[k].saturating_add(1);
                } else if x[k] < 0.0 {
                    x[k] += l;
                    img[k] = img[k].saturating_sub(1);
                } else {
                    break;
                }
            }
        }
    }
}

/// `v` reordered by `perm` (new index k holds old index perm[k]), gathered in
/// parallel (an exact copy: the order of the work does not matter).
pub fn permuted<T: Copy + Send + Sync>(v: &[T], perm: &[u32]) -> Vec<T> {
    use rayon::prelude::*;
    perm.par_iter().with_min_len(4096).map(|&p| v[p as usize]).collect()
}

/// Degrees of freedom of `n` free particles in `dim` dimensions with their
/// total momentum fixed: dim (n − 1) ([`Particles::dof`]).
pub fn dof(dim: usize, n: usize) -> f64 {
    dim as f64 * (n as f64 - 1.0)
}

/// Σ m v² of `n` free particles at `kt`: kT times [`dof`], evaluated as
/// (kT D)(n − 1), the order the initial velocities of 0.1.0 were scaled in
/// (kept so that trajectories stay bit for bit).
pub fn equipartition_mv2(kt: f64, dim: usize, n: usize) -> f64 {
    kt * dim as f64 * (n as f64 - 1.0)
}

/// Per-particle arrays in storage order.
#[derive(Clone, Debug)]
pub struct Particles<const D: usize> {
    pub x: Vec<Vector<D>>,
    pub v: Vec<Vector<D>>,
    /// Force at the current step (needed to continue velocity-Verlet exactly).
    pub f: Vec<Vector<D>>,
    pub img: Vec<[i32; D]>,
    pub tag: Vec<u32>,
    pub species: Vec<u16>,
    pub mass: Vec<f64>,
    /// 1/m, kept beside `mass` (and permuted with it) for the integrator.
    pub inv_mass: Vec<f64>,
    /// The rigid body each particle is a site of ([`crate::body::NO_BODY`]
    /// for a mobile particle); empty when the simulation has no bodies.
    pub body: Vec<u32>,
}

impl<const D: usize> Particles<D> {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Reorders every array by `perm` (new index k holds old index perm[k]).
    pub fn permute(&mut self, perm: &[u32]) {
        fn apply<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32]) {
            *v = permuted(v, perm);
        }
        apply(&mut self.x, perm);
        apply(&mut self.v, perm);
        apply(&mut self.f, perm);
        apply(&mut self.img, perm);
        apply(&mut self.tag, perm);
        apply(&mut self.species, perm);
        apply(&mut self.mass, perm);
        apply(&mut self.inv_mass, perm);
        if !self.body.is_empty() {
            apply(&mut self.body, perm);
        }
    }
    /// Whether particle `i` (storage index) is mobile: not a body site.
    #[inline(always)]
    pub fn mobile(&self, i: usize) -> bool {
        self.body.is_empty() || self.body[i] == crate::body::NO_BODY
    }
    /// Mobile particles (not body sites).
    pub fn mobile_count(&self) -> usize {
        if self.body.is_empty() { self.len() } else { self.body.iter().filter(|&&b| b == crate::body::NO_BODY).count() }
    }
    /// Degrees of freedom of the kinetic temperature of the mobile
    /// particles, D (N − 1) with the total momentum conserved (and zero at
    /// the start). Rigid bodies add theirs ([`crate::body::Bodies::dof`];
    /// the simulation's `dof` combines the two).
    pub fn dof(&self) -> f64 {
        dof(D, self.len())
    }
    /// Storage index of each tag (tags are 0..N).
    pub fn index_of_tags(&self) -> Vec<u32> {
        let mut idx = vec![0u32; self.len()];
        for (i, &t) in self.tag.iter().enumerate() {
            idx[t as usize] = i as u32;
        }
        idx
    }
    /// Total momentum Σ m v, summed in tag order (independent of storage order).
    pub fn momentum(&self) -> Vector<D> {
        let mut p = Vector::<D>::zeros();
        for i in self.index_of_tags() {
            let i = i as usize;
            p += self.v[i] * self.mass[i];
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_immediate_for_any_displacement_and_exact_near_the_box() {
        let b = SimBox::<3>::new(Vector::<3>::new(10.0, 7.5, 3.0));
        for x0 in [1e300, -1e300, 1e30, -7.3e12, 123.456, -0.5 * f64::MAX, f64::MAX] {
            let mut x = Vector::<3>::new(x0, x0, x0);
            let mut img = [0; 3];
            b.wrap(&mut x, &mut img);
            for k in 0..3 {
                assert!((0.0..b.l[k]).contains(&x[k]), "{x0} -> {}", x[k]);
                assert_eq!(img[k].signum(), x0.signum() as i32);
            }
        }
        // Within one edge: exactly x ± L, and the crossings counted.
        let mut x = Vector::<3>::new(10.25, -0.125, 2.0);
        let mut img = [0, 5, 0];
        b.wrap(&mut x, &mut img);
        assert_eq!(x, Vector::<3>::new(10.25 - 10.0, -0.125 + 7.5, 2.0));
        assert_eq!(img, [1, 4, 0]);
        // x slightly below 0 rounds to L and wraps on to 0.
        let mut x = Vector::<3>::new(-1e-17, 0.0, 0.0);
        let mut img = [0; 3];
        b.wrap(&mut x, &mut img);
        assert_eq!((x[0], img[0]), (0.0, 0));
        // Non-finite coordinates are left for the caller's check.
        let mut x = Vector::<3>::new(f64::INFINITY, f64::NAN, f64::NEG_INFINITY);
        b.wrap(&mut x, &mut [0; 3]);
        assert!(x[0].is_infinite() && x[1].is_nan() && x[2].is_infinite());
    }
}
