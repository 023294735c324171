//! SPH smoothing kernels (docs/physics.md, "Kernels"): W(r) = C_D f(r/h) on the
//! support r < h, zero beyond, normalised so that ∫ W dV = 1 in D dimensions.
//!
//! Each kernel is a zero-sized type with associated functions for its shape
//! f(q), f′(q) and its normalisation; [`Smoothing`] binds one to a support
//! radius h and a dimension D. Everything is static dispatch: a pair loop over
//! `Smoothing<Lucy, 3>` compiles to the polynomial itself.
//!
//! | kernel | f(q), 0 ≤ q < 1 | C_1 h | C_2 h² | C_3 h³ |
//! |---|---|---|---|---|
//! | [`SeedCubic`] | (1−q)³ | 2 | 10/π | 15/π |
//! | [`Lucy`] (Lucy 1977) | (1+3q)(1−q)³ | 5/4 | 5/π | 105/(16π) |
//! | [`Quintic`] (Morris 1997), s = 3q | (3−s)⁵ − 6(2−s)⁵ [s<2] + 15(1−s)⁵ [s<1] | 1/40 | 63/(478π) | 27/(120π) |
//! | [`WendlandC2`] (Wendland 1995; 2-/3-D form) | (1−q)⁴(1+4q) | 3/2 | 7/π | 21/(2π) |
//! | [`WendlandC4`] (2-/3-D form) | (1−q)⁶(35q²+18q+3) | 9/16 | 3/π | 165/(32π) |
//! | [`CubicSpline`] (Monaghan & Lattanzio 1985), t = 2q | 1 − 1.5t² + 0.75t³ [t<1], 0.25(2−t)³ [t<2] | 4/3 | 40/(7π) | 8/π |
//! | [`Gaussian`], truncated at 3 widths | exp(−9q²) | see [`Gaussian`] | | |
//!
//! The 1-D constants of the Wendland kernels are those of the same 2-/3-D
//! polynomials on a line (∫₀¹ f dq = 1/3 and 8/9), not of Wendland's 1-D
//! functions. The seed lecture's quintic constants belong to s = r/h (support
//! 3h); with support h they scale by 3^D, as tabulated. Every constant is
//! checked by quadrature in this module's tests.

use std::f64::consts::PI;

/// A kernel shape on the unit support.
pub trait Kernel: Copy + Send + Sync + 'static {
    /// The name used in case files (`kernel = "lucy"`).
    const NAME: &'static str;
    /// f(q) and df/dq for 0 ≤ q < 1 (callers handle q ≥ 1).
    fn shape(q: f64) -> (f64, f64);
    /// d²f/dq² for 0 ≤ q < 1. The default is a central difference of df/dq
    /// (error ~1e-9 relative; one-sided within 1e-5 of the ends). Only the
    /// configurational temperature uses it, at sampling steps.
    fn shape_d2(q: f64) -> f64 {
        let e = 1e-5;
        let (a, b) = ((q - e).max(0.0), (q + e).min(1.0));
        (Self::shape(b).1 - Self::shape(a).1) / (b - a)
    }
    /// C_D h^D: the normalisation in `dim` dimensions (1, 2 or 3).
    fn norm(dim: usize) -> f64;
}

macro_rules! norm_table {
    ($c1:expr, $c2:expr, $c3:expr) => {
        fn norm(dim: usize) -> f64 {
            match dim {
                1 => $c1,
                2 => $c2,
                _ => $c3,
            }
        }
    };
}

/// The seed lecture's cubic (1−q)³.
#[derive(Clone, Copy, Debug, Default)]
pub struct SeedCubic;
impl Kernel for SeedCubic {
    const NAME: &'static str = "cubic";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let u = 1.0 - q;
        (u * u * u, -3.0 * u * u)
    }
    norm_table!(2.0, 10.0 / PI, 15.0 / PI);
}

/// Lucy's kernel (1+3q)(1−q)³ (the LAMMPS SPH/SDPD kernel).
#[derive(Clone, Copy, Debug, Default)]
pub struct Lucy;
impl Kernel for Lucy {
    const NAME: &'static str = "lucy";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let u = 1.0 - q;
        // d/dq [(1+3q)u³] = 3u³ − 3(1+3q)u² = −12 q u².
        ((1.0 + 3.0 * q) * u * u * u, -12.0 * q * u * u)
    }
    #[inline(always)]
    fn shape_d2(q: f64) -> f64 {
        // d/dq [−12 q u²] = −12u² + 24 q u = −12 u (1 − 3q).
        -12.0 * (1.0 - q) * (1.0 - 3.0 * q)
    }
    norm_table!(5.0 / 4.0, 5.0 / PI, 105.0 / (16.0 * PI));
}

/// Morris's quintic spline with s = 3q.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quintic;
impl Kernel for Quintic {
    const NAME: &'static str = "quintic";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let s = 3.0 * q;
        let (mut f, mut df) = (0.0, 0.0);
        for (c, a) in [(1.0, 3.0), (-6.0, 2.0), (15.0, 1.0)] {
            let u: f64 = a - s;
            if u > 0.0 {
                f += c * u.powi(5);
                df -= 3.0 * 5.0 * c * u.powi(4);
            }
        }
        (f, df)
    }
    norm_table!(1.0 / 40.0, 63.0 / (478.0 * PI), 27.0 / (120.0 * PI));
}

/// Wendland's C2 function (1−q)⁴(1+4q).
#[derive(Clone, Copy, Debug, Default)]
pub struct WendlandC2;
impl Kernel for WendlandC2 {
    const NAME: &'static str = "wendland-c2";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let u = 1.0 - q;
        let u3 = u * u * u;
        // d/dq [u⁴(1+4q)] = −4u³(1+4q) + 4u⁴ = −20 q u³.
        (u3 * u * (1.0 + 4.0 * q), -20.0 * q * u3)
    }
    norm_table!(3.0 / 2.0, 7.0 / PI, 21.0 / (2.0 * PI));
}

/// Wendland's C4 function (1−q)⁶(35q²+18q+3).
#[derive(Clone, Copy, Debug, Default)]
pub struct WendlandC4;
impl Kernel for WendlandC4 {
    const NAME: &'static str = "wendland-c4";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let u = 1.0 - q;
        let u5 = u * u * u * u * u;
        let p = 35.0 * q * q + 18.0 * q + 3.0;
        // d/dq [u⁶ p] = −6u⁵ p + u⁶ (70q + 18) = −56 q (5q + 1) u⁵.
        (u5 * u * p, -56.0 * q * (5.0 * q + 1.0) * u5)
    }
    norm_table!(9.0 / 16.0, 3.0 / PI, 165.0 / (32.0 * PI));
}

/// The cubic B-spline of Monaghan & Lattanzio, t = 2q.
#[derive(Clone, Copy, Debug, Default)]
pub struct CubicSpline;
impl Kernel for CubicSpline {
    const NAME: &'static str = "cubic-spline";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let t = 2.0 * q;
        if t < 1.0 {
            (1.0 - 1.5 * t * t + 0.75 * t * t * t, 2.0 * (-3.0 * t + 2.25 * t * t))
        } else {
            let u = 2.0 - t;
            (0.25 * u * u * u, 2.0 * (-0.75 * u * u))
        }
    }
    norm_table!(4.0 / 3.0, 40.0 / (7.0 * PI), 8.0 / PI);
}

/// A Gaussian exp(−(r/σ)²) with σ = h/3, truncated at r = h (it is then
/// 1.2·10⁻⁴ of its peak; the value jumps to zero there). Normalised for the
/// truncated support: C_D h^D = 3^D / N_D with N_1 = √π erf 3,
/// N_2 = π(1 − e⁻⁹), N_3 = π^{3/2} erf 3 − 6π e⁻⁹.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gaussian;
/// erf(3), to double precision.
const ERF3: f64 = 0.999_977_909_503_001_4;
impl Kernel for Gaussian {
    const NAME: &'static str = "gaussian";
    #[inline(always)]
    fn shape(q: f64) -> (f64, f64) {
        let f = (-9.0 * q * q).exp();
        (f, -18.0 * q * f)
    }
    fn norm(dim: usize) -> f64 {
        let e9 = (-9.0f64).exp();
        match dim {
            1 => 3.0 / (PI.sqrt() * ERF3),
            2 => 9.0 / (PI * (1.0 - e9)),
            _ => 27.0 / (PI.powf(1.5) * ERF3 - 6.0 * PI * e9),
        }
    }
}

/// The kernel a case names (`kernel = "lucy"`); each variant's name is its
/// type's [`Kernel::NAME`] (tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum KernelKind {
    #[serde(rename = "cubic")]
    SeedCubic,
    #[serde(rename = "lucy")]
    Lucy,
    #[serde(rename = "quintic")]
    Quintic,
    #[serde(rename = "wendland-c2")]
    WendlandC2,
    #[serde(rename = "wendland-c4")]
    WendlandC4,
    #[serde(rename = "cubic-spline")]
    CubicSpline,
    #[serde(rename = "gaussian")]
    Gaussian,
}

impl KernelKind {
    pub const ALL: [KernelKind; 7] = [
        KernelKind::SeedCubic,
        KernelKind::Lucy,
        KernelKind::Quintic,
        KernelKind::WendlandC2,
        KernelKind::WendlandC4,
        KernelKind::CubicSpline,
        KernelKind::Gaussian,
    ];
    /// The name case files use.
    pub fn name(&self) -> &'static str {
        match self {
            KernelKind::SeedCubic => SeedCubic::NAME,
            KernelKind::Lucy => Lucy::NAME,
            KernelKind::Quintic => Quintic::NAME,
            KernelKind::WendlandC2 => WendlandC2::NAME,
            KernelKind::WendlandC4 => WendlandC4::NAME,
            KernelKind::CubicSpline => CubicSpline::NAME,
            KernelKind::Gaussian => Gaussian::NAME,
        }
    }
}

impl std::fmt::Display for KernelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Calls `$go::<K, ...>($args)` with the kernel type of a [`KernelKind`]:
/// one monomorphised force loop per kernel.
#[macro_export]
macro_rules! with_kernel {
    ($kind:expr, $go:ident::<_ $(, $rest:ty)*>($($args:expr),*)) => {
        match $kind {
            $crate::kernel::KernelKind::SeedCubic => $go::<$crate::kernel::SeedCubic $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::Lucy => $go::<$crate::kernel::Lucy $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::Quintic => $go::<$crate::kernel::Quintic $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::WendlandC2 => $go::<$crate::kernel::WendlandC2 $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::WendlandC4 => $go::<$crate::kernel::WendlandC4 $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::CubicSpline => $go::<$crate::kernel::CubicSpline $(, $rest)*>($($args),*),
            $crate::kernel::KernelKind::Gaussian => $go::<$crate::kernel::Gaussian $(, $rest)*>($($args),*),
        }
    };
}

/// A kernel with support radius h in D dimensions.
#[derive(Clone, Copy, Debug)]
pub struct Smoothing<K: Kernel, const D: usize> {
    pub h: f64,
    inv_h: f64,
    /// C_D (the normalisation, h^−D included).
    c: f64,
    _k: std::marker::PhantomData<K>,
}

impl<K: Kernel, const D: usize> Smoothing<K, D> {
    pub fn new(h: f64) -> Self {
        Smoothing { h, inv_h: 1.0 / h, c: K::norm(D) / h.powi(D as i32), _k: std::marker::PhantomData }
    }
    /// W(r).
    #[inline(always)]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q < 1.0 { self.c * K::shape(q).0 } else { 0.0 }
    }
    /// dW/dr.
    #[inline(always)]
    pub fn dw(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q < 1.0 { self.c * self.inv_h * K::shape(q).1 } else { 0.0 }
    }
    /// d²W/dr².
    #[inline(always)]
    pub fn d2w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q < 1.0 { self.c * self.inv_h * self.inv_h * K::shape_d2(q) } else { 0.0 }
    }
    /// ∇²W = W″ + (D−1) W′/r (r > 0).
    #[inline(always)]
    pub fn laplacian(&self, r: f64) -> f64 {
        self.d2w(r) + (D as f64 - 1.0) * self.dw(r) / r
    }
    /// F(r) = −W′(r)/r ≥ 0, the factor of r_ij in ∇_i W_ij = −F r_ij (r > 0).
    #[inline(always)]
    pub fn f(&self, r: f64) -> f64 {
        -self.dw(r) / r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson on [a, b] with n (even) intervals.
    fn simpson(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for k in 1..n {
            s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    /// Surface of the unit sphere in D dimensions, times r^{D−1}.
    fn shell(d: usize, r: f64) -> f64 {
        match d {
            1 => 2.0,
            2 => 2.0 * PI * r,
            _ => 4.0 * PI * r * r,
        }
    }

    /// The support is [0, h): W, W′ and W″ are exactly zero at r = h and
    /// beyond, as the sweeps' strict r < r_c assumes (the truncated Gaussian
    /// is not zero just inside h, so a `q ≤ 1` would show there).
    fn support<K: Kernel, const D: usize>() {
        for h in [1.0, 0.7, 2.5] {
            let s = Smoothing::<K, D>::new(h);
            for r in [h, 1.5 * h, 10.0 * h] {
                assert_eq!((s.w(r), s.dw(r), s.d2w(r)), (0.0, 0.0, 0.0), "{} {D}-D: at r = {r}, h = {h}", K::NAME);
            }
        }
    }

    fn normalisation<K: Kernel, const D: usize>() {
        let k = Smoothing::<K, D>::new(1.7);
        // The spline kernels have kinks inside the support: integrate piecewise
        // (ending just inside h, where the truncated Gaussian jumps to zero).
        let cuts = [0.0, 1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0 - 1e-13];
        let total: f64 = cuts.windows(2).map(|c| simpson(c[0] * k.h, c[1] * k.h, 2000, |r| k.w(r) * shell(D, r))).sum();
        assert!((total - 1.0).abs() < 1e-9, "{} in {D}-D: ∫W dV = {total}", K::NAME);
    }

    fn gradient<K: Kernel, const D: usize>() {
        let k = Smoothing::<K, D>::new(0.9);
        for i in 1..40 {
            let r = 0.9 * (i as f64 / 40.0 + 0.003);
            let eps = 1e-6;
            let fd = (k.w(r + eps) - k.w(r - eps)) / (2.0 * eps);
            let scale = k.dw(r).abs().max(k.w(0.0) / k.h);
            assert!((fd - k.dw(r)).abs() < 1e-6 * scale, "{} {D}-D r = {r}: dW {} vs fd {fd}", K::NAME, k.dw(r));
            assert!(k.f(r) >= 0.0, "{}: F < 0 at {r}", K::NAME);
            let fd2 = (k.dw(r + eps) - k.dw(r - eps)) / (2.0 * eps);
            let scale2 = k.d2w(r).abs().max(k.w(0.0) / (k.h * k.h));
            assert!((fd2 - k.d2w(r)).abs() < 1e-5 * scale2, "{} {D}-D r = {r}: d2W {} vs fd {fd2}", K::NAME, k.d2w(r));
        }
        assert_eq!(k.w(0.9), 0.0);
        assert_eq!(k.dw(1.0), 0.0);
    }

    /// ∇²W against the Cartesian second differences of W at a point off every
    /// axis (x = r·(1, 2, 3)/|·| cut to D axes): Σ_a [W(x + εe_a) − 2W(x) +
    /// W(x − εe_a)]/ε², ε = 1e-4 h (every radius ≥ 3e-3 h = 30ε from a spline
    /// knot, so the stencil never straddles one): truncation ≈ ε²W⁗/12 and
    /// rounding ≈ 1e-16/ε² relative stay far below the 1e-5 bound.
    fn laplacian<K: Kernel, const D: usize>() {
        let k = Smoothing::<K, D>::new(1.3);
        let dir: Vec<f64> = {
            let v = &[1.0, 2.0, 3.0][..D];
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter().map(|a| a / n).collect()
        };
        let eps = 1e-4 * k.h;
        let w_at = |x: &[f64]| k.w(x.iter().map(|a| a * a).sum::<f64>().sqrt());
        for i in 1..40 {
            let r = k.h * (i as f64 / 40.0 + 0.003);
            let x: Vec<f64> = dir.iter().map(|a| a * r).collect();
            let w0 = w_at(&x);
            let mut fd = 0.0;
            for a in 0..D {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[a] += eps;
                xm[a] -= eps;
                fd += (w_at(&xp) - 2.0 * w0 + w_at(&xm)) / (eps * eps);
            }
            let scale = k.laplacian(r).abs().max(k.w(0.0) / (k.h * k.h));
            assert!(
                (fd - k.laplacian(r)).abs() < 1e-5 * scale,
                "{} {D}-D r = {r}: laplacian {} vs second differences {fd}",
                K::NAME,
                k.laplacian(r)
            );
        }
    }

    /// First moment ∫ (r − r₀) W(|r − r₀|) dV by a Cartesian midpoint sum
    /// around an off-grid centre: zero to the quadrature's accuracy, which a
    /// kernel depending on anything but |r| would miss.
    fn first_moment<K: Kernel, const D: usize>() {
        let k = Smoothing::<K, D>::new(1.0);
        let n = if D == 3 { 60 } else { 400 };
        let dx = 2.4 / n as f64;
        let centre = [0.0137, -0.0291, 0.0073];
        let mut m = [0.0f64; 3];
        let mut w0 = 0.0;
        let idx: Vec<[usize; 3]> = match D {
            1 => (0..n).map(|a| [a, 0, 0]).collect(),
            2 => (0..n).flat_map(|a| (0..n).map(move |b| [a, b, 0])).collect(),
            _ => (0..n).flat_map(|a| (0..n).flat_map(move |b| (0..n).map(move |c| [a, b, c]))).collect(),
        };
        for p in idx {
            let mut r = [0.0f64; 3];
            for ax in 0..D {
                r[ax] = -1.2 + (p[ax] as f64 + 0.5) * dx - centre[ax];
            }
            let rn = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            let wv = k.w(rn) * dx.powi(D as i32);
            w0 += wv;
            for ax in 0..D {
                m[ax] += r[ax] * wv;
            }
        }
        assert!((w0 - 1.0).abs() < 2e-3, "{} {D}-D: Σ W ΔV = {w0}", K::NAME);
        for ax in 0..D {
            assert!(m[ax].abs() < 1e-4, "{} {D}-D: first moment {ax} = {}", K::NAME, m[ax]);
        }
    }

    /// The kernel estimate of f(x) = cos(k·x) is Ŵ(k) cos(k·x), with Ŵ the
    /// kernel's Fourier transform (by radial quadrature); its error 1 − Ŵ(k)
    /// must fall as h² (log–log slope within ±0.2 of 2).
    fn estimate_order<K: Kernel, const D: usize>() -> f64 {
        let kw = 2.0;
        let err = |h: f64| -> f64 {
            let s = Smoothing::<K, D>::new(h);
            let what = match D {
                1 => simpson(0.0, h, 4000, |r| s.w(r) * 2.0 * (kw * r).cos()),
                2 => simpson(0.0, h, 4000, |r| {
                    // J0(kr) by its integral representation.
                    let j0 = simpson(0.0, PI, 200, |t| (kw * r * t.cos()).cos()) / PI;
                    s.w(r) * 2.0 * PI * r * j0
                }),
                _ => simpson(0.0, h, 4000, |r| {
                    let x = kw * r;
                    let sinc = if x > 0.0 { x.sin() / x } else { 1.0 };
                    s.w(r) * 4.0 * PI * r * r * sinc
                }),
            };
            (1.0 - what).abs()
        };
        let (h1, h2) = (0.1, 0.05);
        (err(h1) / err(h2)).ln() / (h1 / h2).ln()
    }

    fn all<K: Kernel>() {
        support::<K, 1>();
        support::<K, 2>();
        support::<K, 3>();
        normalisation::<K, 1>();
        normalisation::<K, 2>();
        normalisation::<K, 3>();
        gradient::<K, 1>();
        gradient::<K, 2>();
        gradient::<K, 3>();
        laplacian::<K, 1>();
        laplacian::<K, 2>();
        laplacian::<K, 3>();
        first_moment::<K, 1>();
        first_moment::<K, 2>();
        first_moment::<K, 3>();
        for (d, slope) in [(1, estimate_order::<K, 1>()), (2, estimate_order::<K, 2>()), (3, estimate_order::<K, 3>())]
        {
            assert!((slope - 2.0).abs() < 0.2, "{} {d}-D: kernel-estimate error slope {slope}", K::NAME);
        }
    }

    #[test]
    fn seed_cubic() {
        all::<SeedCubic>();
    }
    #[test]
    fn lucy() {
        all::<Lucy>();
    }
    #[test]
    fn quintic() {
        all::<Quintic>();
    }
    #[test]
    fn wendland_c2() {
        all::<WendlandC2>();
    }
    #[test]
    fn wendland_c4() {
        all::<WendlandC4>();
    }
    #[test]
    fn cubic_spline() {
        all::<CubicSpline>();
    }
    #[test]
    fn gaussian() {
        all::<Gaussian>();
    }

    /// W(r) and dW/dr against the published closed forms, written here as
    /// their sources print them (expanded polynomials, the sources' own
    /// smoothing lengths and constants), at 40 radii inside the support and
    /// beyond it, h = 1.7, in 2-D and 3-D; rel. 1e-12 (absolute near the
    /// zeros of the polynomials).
    /// * Lucy (1977), the LAMMPS SPH kernel: W = C (1 − 6q² + 8q³ − 3q⁴),
    ///   C = 5/(πh²), 105/(16πh³).
    /// * Wendland C2 (Dehnen & Aly 2012, Table 1): (1 − q)⁴(1 + 4q) with
    ///   7/(πh²), 21/(2πh³); C4: (1 − q)⁶(1 + 6q + 35q²/3) with 9/(πh²),
    ///   495/(32πh³).
    /// * Monaghan & Lattanzio (1985) M4 with smoothing length ℓ = h/2 and
    ///   t = r/ℓ: 1 − 3t²/2 + 3t³/4 (t < 1), (2 − t)³/4 (t < 2), with
    ///   10/(7πℓ²), 1/(πℓ³).
    /// * Morris, Fox & Zhu (1997) quintic with ℓ = h/3, s = r/ℓ:
    ///   (3 − s)⁵ − 6(2 − s)⁵ + 15(1 − s)⁵ (terms while positive), with
    ///   7/(478πℓ²), 1/(120πℓ³).
    #[test]
    fn shapes_are_the_published_closed_forms() {
        fn pos(x: f64) -> f64 {
            x.max(0.0)
        }
        type Closed = fn(f64, f64, usize) -> f64;
        let lucy: Closed = |r, h, d| {
            let q = r / h;
            let c = if d == 2 { 5.0 / (PI * h * h) } else { 105.0 / (16.0 * PI * h.powi(3)) };
            if q < 1.0 { c * (1.0 - 6.0 * q * q + 8.0 * q.powi(3) - 3.0 * q.powi(4)) } else { 0.0 }
        };
        let c2: Closed = |r, h, d| {
            let q = r / h;
            let c = if d == 2 { 7.0 / (PI * h * h) } else { 21.0 / (2.0 * PI * h.powi(3)) };
            c * pos(1.0 - q).powi(4) * (1.0 + 4.0 * q)
        };
        let c4: Closed = |r, h, d| {
            let q = r / h;
            let c = if d == 2 { 9.0 / (PI * h * h) } else { 495.0 / (32.0 * PI * h.powi(3)) };
            c * pos(1.0 - q).powi(6) * (1.0 + 6.0 * q + 35.0 * q * q / 3.0)
        };
        let m4: Closed = |r, h, d| {
            let l = 0.5 * h;
            let t = r / l;
            let c = if d == 2 { 10.0 / (7.0 * PI * l * l) } else { 1.0 / (PI * l.powi(3)) };
            c * if t < 1.0 { 1.0 - 1.5 * t * t + 0.75 * t.powi(3) } else { 0.25 * pos(2.0 - t).powi(3) }
        };
        let quintic: Closed = |r, h, d| {
            let l = h / 3.0;
            let s = r / l;
            let c = if d == 2 { 7.0 / (478.0 * PI * l * l) } else { 1.0 / (120.0 * PI * l.powi(3)) };
            c * (pos(3.0 - s).powi(5) - 6.0 * pos(2.0 - s).powi(5) + 15.0 * pos(1.0 - s).powi(5))
        };
        fn check<K: Kernel, const D: usize>(closed: Closed) {
            let h = 1.7;
            let k = Smoothing::<K, D>::new(h);
            let scale = closed(0.0, h, D);
            for j in 0..40 {
                let r = h * (0.013 + j as f64 * 0.0273);
                let (want, got) = (closed(r, h, D), k.w(r));
                assert!((got - want).abs() <= 1e-12 * scale, "{} D={D} W({r}): {got} vs {want}", K::NAME);
                let e = 1e-6 * h;
                let dwant = (closed(r + e, h, D) - closed(r - e, h, D)) / (2.0 * e);
                assert!(
                    (k.dw(r) - dwant).abs() <= 1e-7 * scale / h,
                    "{} D={D} dW({r}): {} vs {dwant}",
                    K::NAME,
                    k.dw(r)
                );
            }
        }
        check::<Lucy, 2>(lucy);
        check::<Lucy, 3>(lucy);
        check::<WendlandC2, 2>(c2);
        check::<WendlandC2, 3>(c2);
        check::<WendlandC4, 2>(c4);
        check::<WendlandC4, 3>(c4);
        check::<CubicSpline, 2>(m4);
        check::<CubicSpline, 3>(m4);
        check::<Quintic, 2>(quintic);
        check::<Quintic, 3>(quintic);
    }

    #[test]
    fn kernel_kinds_are_spelled_as_their_types_name_them() {
        for k in KernelKind::ALL {
            let v: KernelKind = serde_json::from_value(serde_json::Value::String(k.name().into())).unwrap();
            assert_eq!(v, k);
            assert_eq!(serde_json::to_value(k).unwrap(), serde_json::Value::String(k.name().into()));
        }
    }
}
