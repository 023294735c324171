//! Statistics of the pair noise θ_ij: zero mean, unit variance, no correlation
//! between pairs that share a particle, between steps, or between streams.
//! Tolerances: 4 standard errors of the estimator (n = 400 000 draws each).

use fluctus::noise::{NoiseKind, StepKey, Stream};

const N: u32 = 400_000;

fn check_moments(kind: NoiseKind) {
    let k = StepKey::new(2024, Stream::DpdPair, 17, 0);
    let n = N as f64;
    let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
    let (mut c_shared, mut c_step, mut c_stream) = (0.0, 0.0, 0.0);
    let k_next = StepKey::new(2024, Stream::DpdPair, 18, 0);
    let k_other = StepKey::new(2024, Stream::SdpdPair, 17, 0);
    for i in 0..N {
        let a = k.pair_variate(i, i + 1, kind); // pair (i, i+1)
        let b = k.pair_variate(i, i + 2, kind); // shares particle i
        let c = k_next.pair_variate(i, i + 1, kind);
        let d = k_other.pair_variate(i, i + 1, kind);
        s1 += a;
        s2 += a * a;
        s4 += a * a * a * a;
        c_shared += a * b;
        c_step += a * c;
        c_stream += a * d;
    }
    let mean = s1 / n;
    let var = s2 / n - mean * mean;
    let kurt = s4 / n;
    let se = 1.0 / n.sqrt();
    assert!(mean.abs() < 4.0 * se, "{kind:?}: mean {mean}");
    // Var of the sample variance: (μ4 − 1)/n (μ4 = 3 Gaussian, 9/5 uniform).
    let mu4 = if kind == NoiseKind::Gaussian { 3.0 } else { 1.8 };
    assert!((var - 1.0).abs() < 4.0 * ((mu4 - 1.0) / n).sqrt(), "{kind:?}: var {var}");
    // Var of the sample fourth moment: (μ8 − μ4²)/n (μ8 = 105 Gaussian, 9 uniform).
    let mu8 = if kind == NoiseKind::Gaussian { 105.0 } else { 9.0 };
    assert!((kurt - mu4).abs() < 4.0 * ((mu8 - mu4 * mu4) / n).sqrt(), "{kind:?}: fourth moment {kurt}");
    for (name, c) in [("shared particle", c_shared), ("next step", c_step), ("other stream", c_stream)] {
        assert!((c / n).abs() < 4.0 * se, "{kind:?}: covariance with {name} = {}", c / n);
    }
}

#[test]
fn gaussian_pair_noise_moments_and_independence() {
    check_moments(NoiseKind::Gaussian);
}

#[test]
fn uniform_pair_noise_moments_and_independence() {
    check_moments(NoiseKind::Uniform);
    let k = StepKey::new(1, Stream::DpdPair, 0, 0);
    let lim = 3f64.sqrt();
    assert!((0..10_000).all(|i| k.pair_variate(i, 99_999, NoiseKind::Uniform).abs() < lim));
}

#[test]
fn pair_noise_is_symmetric_in_the_tags() {
    let k = StepKey::new(5, Stream::DpdPair, 123, 0);
    for i in 0..1000 {
        assert_eq!(
            k.pair_variate(i, 7 * i + 3, NoiseKind::Gaussian).to_bits(),
            k.pair_variate(7 * i + 3, i, NoiseKind::Gaussian).to_bits()
        );
    }
}
