//! SPH particle approximations of fields and their derivatives, for analysis
//! and tests. With V_j = m_j/ρ_j the particle volume, W_ij = W(|r_i − r_j|),
//! F_ij = −W′(r_ij)/r_ij ≥ 0 (so ∇_i W_ij = −F_ij r_ij), e = r_ij/r_ij and
//! A_ji = A_j − A_i:
//!
//! * interpolation: A(r) ≈ Σ_j V_j A_j W(|r − r_j|)
//! * gradient (difference form, exact for constants): ∇A_i ≈ −Σ_j V_j A_ji F_ij r_ij
//! * divergence: ∇·A_i ≈ −Σ_j V_j F_ij A_ji · r_ij
//! * curl (3-D): ∇×A_i ≈ Σ_j V_j F_ij A_ji × r_ij
//! * Laplacian (Brookshaw 1985; Español & Revenga 2003): ∇²A_i ≈ 2 Σ_j V_j F_ij A_ji
//! * gradient of the divergence (Español & Revenga 2003):
//!   ∇(∇·A)_i ≈ Σ_j V_j F_ij [(D+2)(e·A_ji) e − A_ji]
//!
//! The last two follow from expanding A_ji to second order and the moments
//! ∫ F s² dV = D, ⟨ŝ_a ŝ_b ŝ_c ŝ_d⟩ = (δ_ab δ_cd + δ_ac δ_bd + δ_ad δ_bc)/(D(D+2))
//! of a normalised kernel (derived here). All are O(h²) kernel estimates plus a
//! particle (quadrature) error that depends on the arrangement and vanishes for
//! the zeroth and first moments only where Σ_j V_j W_ij = 1 and
//! Σ_j V_j r_ji W_ij = 0 ([`ParticleSet::consistency`], seed eq. 69). On
//! disordered particles these sums have a random error ∝ (Δ/h)^{D/2+1}
//! (Δ the spacing) that does not shrink at fixed h/Δ; the tests measure the
//! orders that follow (see `disordered_particles_converge_at_the_predicted_orders`).
//! These functions loop over all particles (O(N) per point): they are for
//! analysis and tests, not for the force loop.

use crate::geom::Vector;
use crate::kernel::{Kernel, Smoothing};
use crate::system::SimBox;

/// Particles carrying field values: positions, volumes V_j = m_j/ρ_j, and
/// an optional periodic box (separations then use the minimum image).
#[derive(Clone, Copy, Debug)]
pub struct ParticleSet<'a, const D: usize> {
    pub x: &'a [Vector<D>],
    pub volume: &'a [f64],
    pub sim_box: Option<SimBox<D>>,
}

impl<const D: usize> ParticleSet<'_, D> {
    #[inline]
    fn sep(&self, a: &Vector<D>, b: &Vector<D>) -> Vector<D> {
        match &self.sim_box {
            Some(bx) => bx.min_image(a - b),
            None => a - b,
        }
    }

    /// Σ_j V_j A_j W(|r − r_j|).
    pub fn interpolate<K: Kernel>(&self, k: &Smoothing<K, D>, a: &[f64], at: &Vector<D>) -> f64 {
        let mut s = 0.0;
        for j in 0..self.x.len() {
            s += self.volume[j] * a[j] * k.w(self.sep(at, &self.x[j]).norm());
        }
        s
    }

    /// The consistency sums of seed eq. 69 at particle i: Σ_j V_j W_ij (1
    /// for zeroth-order consistency, j = i included) and Σ_j V_j r_ji W_ij
    /// (0 for first order).
    pub fn consistency<K: Kernel>(&self, k: &Smoothing<K, D>, i: usize) -> (f64, Vector<D>) {
        let xi = self.x[i];
        let (mut m0, mut m1) = (0.0, Vector::<D>::zeros());
        for j in 0..self.x.len() {
            let rji = self.sep(&self.x[j], &xi);
            let w = self.volume[j] * k.w(rji.norm());
            m0 += w;
            m1 += rji * w;
        }
        (m0, m1)
    }

    /// Visits every j ≠ i inside the support with (j, r_ij, |r_ij|, V_j F_ij).
    fn neighbours<K: Kernel>(&self, k: &Smoothing<K, D>, i: usize, mut f: impl FnMut(usize, Vector<D>, f64, f64)) {
        let xi = self.x[i];
        for j in 0..self.x.len() {
            if j == i {
                continue;
            }
            let rij = self.sep(&xi, &self.x[j]);
            let r = rij.norm();
            if r < k.h && r > 0.0 {
                f(j, rij, r, self.volume[j] * k.f(r));
            }
        }
    }

    /// ∇A at particle i.
    pub fn gradient<K: Kernel>(&self, k: &Smoothing<K, D>, a: &[f64], i: usize) -> Vector<D> {
        let mut g = Vector::<D>::zeros();
        self.neighbours(k, i, |j, rij, _, vf| g -= rij * (vf * (a[j] - a[i])));
        g
    }

    /// ∇·A at particle i.
    pub fn divergence<K: Kernel>(&self, k: &Smoothing<K, D>, a: &[Vector<D>], i: usize) -> f64 {
        let mut d = 0.0;
        self.neighbours(k, i, |j, rij, _, vf| d -= vf * (a[j] - a[i]).dot(&rij));
        d
    }

    /// ∇²A at particle i.
    pub fn laplacian<K: Kernel>(&self, k: &Smoothing<K, D>, a: &[f64], i: usize) -> f64 {
        let mut l = 0.0;
        self.neighbours(k, i, |j, _, _, vf| l += 2.0 * vf * (a[j] - a[i]));
        l
    }

    /// ∇(∇·A) at particle i.
    pub fn grad_div<K: Kernel>(&self, k: &Smoothing<K, D>, a: &[Vector<D>], i: usize) -> Vector<D> {
        let mut g = Vector::<D>::zeros();
        self.neighbours(k, i, |j, rij, r, vf| {
            let e = rij / r;
            let aji = a[j] - a[i];
            g += (e * ((D as f64 + 2.0) * e.dot(&aji)) - aji) * vf;
        });
        g
    }
}

impl ParticleSet<'_, 3> {
    /// ∇×A at particle i (3-D).
    pub fn curl<K: Kernel>(&self, k: &Smoothing<K, 3>, a: &[Vector<3>], i: usize) -> Vector<3> {
        let mut c = Vector::<3>::zeros();
        self.neighbours(k, i, |j, rij, _, vf| c += (a[j] - a[i]).cross(&rij) * vf);
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Lucy, WendlandC4};
    use rand::{RngExt, SeedableRng};
    use std::f64::consts::PI;

    /// A periodic n × n lattice on the unit square, each site moved by up to
    /// ±jitter·Δ per axis; volumes Δ² (the mean volume per particle).
    fn particles2(n: usize, jitter: f64) -> (Vec<Vector<2>>, Vec<f64>) {
        let dx = 1.0 / n as f64;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(n as u64);
        let x: Vec<Vector<2>> = (0..n * n)
            .map(|k| {
                let d = Vector::<2>::from_fn(|_, _| jitter * dx * (2.0 * rng.random::<f64>() - 1.0));
                (Vector::<2>::new((k % n) as f64 + 0.5, (k / n) as f64 + 0.5) * dx + d).map(|c| c.rem_euclid(1.0))
            })
            .collect();
        (x, vec![dx * dx; n * n])
    }

    /// Largest error over 256 sample particles of each operator (relative to
    /// the field's scale), for A = sin 2πx cos 2πy and
    /// 𝐀 = (sin 2πx cos 2πy, cos 2πx sin 2πy), plus the eq. 69 residuals.
    fn errors<K: Kernel>(n: usize, h: f64, jitter: f64) -> [f64; 7] {
        let k = Smoothing::<K, 2>::new(h);
        let (x, v) = particles2(n, jitter);
        let ps = ParticleSet { x: &x, volume: &v, sim_box: Some(SimBox::new(Vector::<2>::repeat(1.0))) };
        let w = 2.0 * PI;
        let a: Vec<f64> = x.iter().map(|p| (w * p[0]).sin() * (w * p[1]).cos()).collect();
        let av: Vec<Vector<2>> = x
            .iter()
            .map(|p| Vector::<2>::new((w * p[0]).sin() * (w * p[1]).cos(), (w * p[0]).cos() * (w * p[1]).sin()))
            .collect();
        let mut e = [0.0f64; 7];
        let mut cnt = 0.0;
        for i in (0..x.len()).step_by((x.len() / 256).max(1) + 1) {
            cnt += 1.0;
            let p = x[i];
            let (s0, c0, s1, c1) = ((w * p[0]).sin(), (w * p[0]).cos(), (w * p[1]).sin(), (w * p[1]).cos());
            let at = p + Vector::<2>::new(0.37, 0.61) / n as f64; // off the particles
            let exact_at = (w * at[0]).sin() * (w * at[1]).cos();
            e[0] += ((ps.interpolate(&k, &a, &at) - exact_at).abs()).powi(2);
            let g = ps.gradient(&k, &a, i);
            e[1] += ((g - Vector::<2>::new(w * c0 * c1, -w * s0 * s1)).norm() / w).powi(2);
            // ∇·𝐀 = 2w cos 2πx cos 2πy; ∇(∇·𝐀) = −2w² 𝐀; ∇²A = −2w² A.
            e[2] += ((ps.divergence(&k, &av, i) - 2.0 * w * c0 * c1).abs() / w).powi(2);
            e[3] += ((ps.laplacian(&k, &a, i) + 2.0 * w * w * s0 * c1).abs() / (w * w)).powi(2);
            e[4] += ((ps.grad_div(&k, &av, i) + av[i] * (2.0 * w * w)).norm() / (w * w)).powi(2);
            let (m0, m1) = ps.consistency(&k, i);
            e[5] += ((m0 - 1.0).abs()).powi(2);
            e[6] += (m1.norm() / h).powi(2);
        }
        e.map(|x| (x / cnt).sqrt())
    }

    const OPS: [&str; 7] =
        ["interpolation", "gradient", "divergence", "laplacian", "grad-div", "sum V W - 1", "|sum V r W|/h"];

    /// log–log slopes of the errors between (n1, κ1) and (n2, κ2), h = κ/n.
    fn slopes<K: Kernel>(n1: usize, k1: f64, n2: usize, k2: f64, jitter: f64) -> ([f64; 7], [f64; 7], [f64; 7]) {
        let (h1, h2) = (k1 / n1 as f64, k2 / n2 as f64);
        let (a, b) = (errors::<K>(n1, h1, jitter), errors::<K>(n2, h2, jitter));
        let s = std::array::from_fn(|o| (a[o] / b[o]).ln() / (h1 / h2).ln());
        for o in 0..7 {
            eprintln!(
                "{} n {n1}→{n2}, h/Δ {k1}→{k2}, jitter {jitter}: {} {:.3e} → {:.3e}, order {:.3}",
                K::NAME,
                OPS[o],
                a[o],
                b[o],
                s[o]
            );
        }
        (s, a, b)
    }

    /// Square lattice at fixed h/Δ = 6 (n = 32 → 64): interpolation,
    /// gradient, divergence and Laplacian converge as h² (orders within
    /// ±0.2 of 2). The grad-div estimate has a lattice-anisotropy error at
    /// fixed h/Δ (its fourth-moment tensor Σ V F r⁴ eeee is not isotropic
    /// on a square lattice; measured orders at h/Δ = 6: 1.85 Lucy, 1.51
    /// Wendland C4; at h/Δ = 8 from n = 64 to 128: 1.89, 1.62), so it is
    /// checked with h/Δ growing as Δ^{−1/2} (n = 32 → 128, h/Δ = 6 → 12),
    /// which shrinks the lattice term (measured 1.98, 2.11).
    /// The first-moment condition Σ V r_ji W_ij = 0 holds to round-off by
    /// symmetry; Σ V W − 1 is a fixed lattice error at fixed h/Δ.
    #[test]
    fn operators_converge_as_h_squared_on_a_lattice() {
        fn check<K: Kernel>() {
            let (s, a, b) = slopes::<K>(32, 6.0, 64, 6.0, 0.0);
            for o in 0..4 {
                assert!((s[o] - 2.0).abs() < 0.2, "{} {}: order {:.3}", K::NAME, OPS[o], s[o]);
            }
            assert!(a[6] < 1e-14 && b[6] < 1e-14, "first moment {:e} {:e}", a[6], b[6]);
            ::approx::assert_relative_eq!(a[5], b[5], max_relative = 1e-6);
            let (g, _, _) = slopes::<K>(32, 6.0, 128, 12.0, 0.0);
            assert!((g[4] - 2.0).abs() < 0.2, "{} grad-div: order {:.3}", K::NAME, g[4]);
        }
        check::<Lucy>();
        check::<WendlandC4>();
    }

    /// Disordered particles (a lattice jittered by up to ±0.2 Δ per axis,
    /// volumes Δ²). At fixed h/Δ the consistency sums of eq. 69 do not
    /// shrink with h, so no estimate converges; with h ∝ Δ^{1/2}
    /// (n = 32 → 128, h/Δ = 4 → 8) the random particle error is
    /// ε (Δ/h)^{D/2+1} for the consistency sums, the interpolation and the
    /// difference-form gradient and divergence, and ε (Δ/h)^{D/2+1}/h for
    /// the second-derivative stencils. In 2-D with Δ ∝ h²: the eq. 69 residuals and the
    /// interpolation, gradient and divergence errors as h², the Laplacian
    /// and grad-div errors as h (a random first-order term Σ V F r_ji · ∇A
    /// survives their second-order stencils) — derived here, and measured
    /// within ±0.2 of 2, 2, 2, 1, 1 (the residuals, themselves random sums,
    /// within ±0.3 of 2).
    #[test]
    fn disordered_particles_converge_at_the_predicted_orders() {
        fn check<K: Kernel>() {
            let (fixed, _, _) = slopes::<K>(32, 6.0, 64, 6.0, 0.2);
            for o in 5..7 {
                assert!(fixed[o].abs() < 0.4, "{} {} at fixed h/Δ: order {:.3}", K::NAME, OPS[o], fixed[o]);
            }
            let (s, _, _) = slopes::<K>(32, 4.0, 128, 8.0, 0.2);
            for (o, want) in [2.0, 2.0, 2.0, 1.0, 1.0].iter().enumerate() {
                assert!((s[o] - want).abs() < 0.2, "{} {}: order {:.3}, want {want}", K::NAME, OPS[o], s[o]);
            }
            for o in 5..7 {
                assert!((s[o] - 2.0).abs() < 0.3, "{} {}: order {:.3}", K::NAME, OPS[o], s[o]);
            }
        }
        check::<Lucy>();
        check::<WendlandC4>();
    }

    /// The curl on a periodic cubic lattice, 𝐀 = (sin ky, sin kz, sin kx):
    /// ∇×𝐀 = −k (cos kz, cos kx, cos ky); order within ±0.2 of 2 at h/Δ = 4.
    #[test]
    fn curl_converges_as_h_squared() {
        let err = |n: usize, kappa: f64| -> f64 {
            let dx = 1.0 / n as f64;
            let x: Vec<Vector<3>> = (0..n * n * n)
                .map(|i| {
                    Vector::<3>::new((i % n) as f64 + 0.5, ((i / n) % n) as f64 + 0.5, (i / (n * n)) as f64 + 0.5) * dx
                })
                .collect();
            let v = vec![dx * dx * dx; x.len()];
            let ps = ParticleSet { x: &x, volume: &v, sim_box: Some(SimBox::new(Vector::<3>::repeat(1.0))) };
            let k = Smoothing::<WendlandC4, 3>::new(kappa * dx);
            let w = 2.0 * PI;
            let a: Vec<Vector<3>> =
                x.iter().map(|p| Vector::<3>::new((w * p[1]).sin(), (w * p[2]).sin(), (w * p[0]).sin())).collect();
            let (mut e, mut cnt) = (0.0, 0.0);
            for i in (0..x.len()).step_by(x.len() / 256 + 1) {
                let p = x[i];
                let exact = -Vector::<3>::new((w * p[2]).cos(), (w * p[0]).cos(), (w * p[1]).cos()) * w;
                e += ((ps.curl(&k, &a, i) - exact).norm() / w).powi(2);
                cnt += 1.0;
            }
            (e / cnt).sqrt()
        };
        let (a, b) = (err(16, 4.0), err(32, 4.0));
        let order = (a / b).log2();
        eprintln!("curl: {a:.3e} → {b:.3e}, order {order:.3}");
        assert!((order - 2.0).abs() < 0.2, "curl order {order:.3}");
    }
}
