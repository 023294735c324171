//! The radial distribution function g(r) of a periodic configuration,
//! accumulated over frames (issue "NVT statistics").
//!
//! g(r) = ⟨n(r)⟩ / (½ N (N − 1)/V · s_D(r) Δr), with n(r) the pairs at
//! separations in [r, r + Δr) (minimum image) and s_D the shell measure
//! (2πr in 2-D, 4πr² in 3-D; the exact shell volume of each bin is used).
//! All pairs are visited (O(N²) per frame): an analysis tool for frames a
//! few thousand particles large, r_max at most half the shortest edge.

use crate::geom::Vector;
use crate::system::SimBox;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Rdf {
    r_max: f64,
    counts: Vec<u64>,
    /// Σ over frames of ½ N (N − 1)/V.
    pair_density: f64,
    frames: u64,
}

impl Rdf {
    pub fn new(r_max: f64, bins: usize) -> Self {
        Rdf { r_max, counts: vec![0; bins.max(1)], pair_density: 0.0, frames: 0 }
    }

    /// Adds one configuration.
    pub fn add_frame<const D: usize>(&mut self, x: &[Vector<D>], sim_box: &SimBox<D>) {
        let nb = self.counts.len();
        let scale = nb as f64 / self.r_max;
        let r2max = self.r_max * self.r_max;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let r2 = sim_box.min_image(x[i] - x[j]).norm_squared();
                if r2 < r2max {
                    let b = ((r2.sqrt() * scale) as usize).min(nb - 1);
                    self.counts[b] += 1;
                }
            }
        }
        let n = x.len() as f64;
        self.pair_density += 0.5 * n * (n - 1.0) / sim_box.volume();
        self.frames += 1;
    }

    /// (bin centre, g) for every bin, in D dimensions.
    pub fn result(&self, dim: usize) -> Vec<(f64, f64)> {
        let nb = self.counts.len();
        let dr = self.r_max / nb as f64;
        let ball =
            |r: f64| if dim == 2 { std::f64::consts::PI * r * r } else { 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) };
        (0..nb)
            .map(|b| {
                let (lo, hi) = (b as f64 * dr, (b + 1) as f64 * dr);
                let expected = self.pair_density * (ball(hi) - ball(lo));
                (0.5 * (lo + hi), if expected > 0.0 { self.counts[b] as f64 / expected } else { 0.0 })
            })
            .collect()
    }

    /// Pairs counted in bin b over all frames (for error estimates: Poisson).
    pub fn count(&self, b: usize) -> u64 {
        self.counts[b]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Uniform random points (ideal gas) have g = 1: every bin within 5
    /// Poisson standard errors (√count/expected), 2-D and 3-D.
    fn ideal<const D: usize>() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(D as u64);
        let l = 6.0;
        let b = SimBox::new(Vector::<D>::repeat(l));
        let mut g = Rdf::new(3.0, 30);
        for _ in 0..20 {
            let x: Vec<Vector<D>> = (0..600).map(|_| Vector::<D>::from_fn(|_, _| l * rng.random::<f64>())).collect();
            g.add_frame(&x, &b);
        }
        for (k, (r, v)) in g.result(D).iter().enumerate() {
            let c = g.count(k) as f64;
            let se = if c > 0.0 { v / c.sqrt() } else { 1.0 };
            assert!((v - 1.0).abs() < 5.0 * se, "{D}-D r {r:.2}: g {v:.4} ± {se:.4}");
        }
    }

    #[test]
    fn ideal_gas_has_g_equal_to_one() {
        ideal::<2>();
        ideal::<3>();
    }

    /// A simple-cubic lattice of spacing 1: no pair below 1, and the first
    /// shell holds exactly 6 neighbours per particle ((N − 1)/V ∫ g dV over
    /// it: the density of the other particles).
    #[test]
    fn simple_cubic_lattice_has_six_first_neighbours() {
        let n = 6;
        let b = SimBox::new(Vector::<3>::repeat(n as f64));
        let x: Vec<Vector<3>> = (0..n * n * n)
            .map(|i| Vector::<3>::new((i % n) as f64, ((i / n) % n) as f64, (i / (n * n)) as f64))
            .collect();
        let mut g = Rdf::new(1.2, 12);
        g.add_frame(&x, &b);
        let res = g.result(3);
        let dr = 0.1;
        let rho = (n * n * n - 1) as f64 / (n * n * n) as f64;
        let mut shell = 0.0;
        for (k, (r, v)) in res.iter().enumerate() {
            if *r < 0.95 {
                assert_eq!(g.count(k), 0);
            }
            let (lo, hi) = (k as f64 * dr, (k + 1) as f64 * dr);
            shell += rho * v * 4.0 / 3.0 * std::f64::consts::PI * (hi.powi(3) - lo.powi(3));
        }
        ::approx::assert_relative_eq!(shell, 6.0, max_relative = 1e-12);
    }
}
