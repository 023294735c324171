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

/// Two noisy evaluators on one species pair — two DPD thermostats, as a
/// fluid thermostat and a wall's would be — each own their stream: their
/// random forces are uncorrelated (|ρ| < 4σ, σ = 1/√n for n = 200 000 pairs,
/// various separations), while two evaluators on one stream give ρ = 1
/// (which would pass unnoticed if the key ignored the evaluator's stream).
#[test]
fn two_noisy_evaluators_on_one_pair_draw_independent_numbers() {
    use fluctus::pair::dpd::{DpdThermostat, ThermostatParams};
    use fluctus::pair::{PairEvaluator, PairGeom, PairTable, StepContext, Vector};
    let thermostat = |stream: Stream| {
        let mut t = PairTable::new(1, ThermostatParams::default());
        t.set(0, 0, ThermostatParams::new(4.5, 1.0, 1.0, 2.0));
        DpdThermostat::new(t, PairTable::new(1, NoiseKind::Gaussian)).with_stream(stream)
    };
    let fluid = thermostat(Stream::DpdPair);
    let other = thermostat(Stream::SdpdPair);
    let same = thermostat(Stream::DpdPair);
    let n = 200_000u32;
    let (mut saa, mut sbb, mut sab, mut sa, mut sb, mut s_same) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let ctx = StepContext::new(77, 5 + (i % 7) as u64, 0.01);
        let r = 0.1 + 0.8 * ((i % 97) as f64 / 97.0);
        let rij = Vector::<3>::new(r * 0.6, r * 0.8, 0.0);
        let g = PairGeom {
            rij,
            r2: rij.norm_squared(),
            r: rij.norm(),
            inv_r: 1.0 / rij.norm(),
            vij: Vector::<3>::zeros(),
            tag_i: i,
            tag_j: i + 1 + i % 13,
            kind: 0,
        };
        let e = rij / rij.norm();
        let w = 1.0 - r;
        // θ of each evaluator: the random force over σ w_R / √Δt along e.
        let scale = (2.0f64 * 4.5).sqrt() * w * ctx.inv_sqrt_dt;
        let a = PairEvaluator::<3>::eval(&fluid, &g, &ctx).random.dot(&e) / scale;
        let b = PairEvaluator::<3>::eval(&other, &g, &ctx).random.dot(&e) / scale;
        let c = PairEvaluator::<3>::eval(&same, &g, &ctx).random.dot(&e) / scale;
        sa += a;
        sb += b;
        saa += a * a;
        sbb += b * b;
        sab += a * b;
        s_same += (a - c).abs();
    }
    let nf = n as f64;
    let cov = sab / nf - (sa / nf) * (sb / nf);
    let rho = cov / ((saa / nf - (sa / nf).powi(2)) * (sbb / nf - (sb / nf).powi(2))).sqrt();
    assert!(rho.abs() < 4.0 / nf.sqrt(), "correlation of two evaluators' random forces: {rho}");
    assert_eq!(s_same, 0.0, "two evaluators on one stream draw the same numbers");
}
