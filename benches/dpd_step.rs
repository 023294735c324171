//! One velocity-Verlet step of the standard DPD fluid (ρ = 3, a = 25,
//! γ = 4.5, kT = 1, Δt = 0.04), reported by criterion as particle-steps per
//! second. `cargo bench --bench dpd_step`; FLUCTUS_BENCH_L sets the box edge
//! (default 20, N = 24 000). The side-by-side comparison with LAMMPS is
//! `bench/compare-lammps.sh`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fluctus::case;

fn bench(c: &mut Criterion) {
    let l: f64 = std::env::var("FLUCTUS_BENCH_L").ok().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dpd-equilibrium.toml");
    let rc = case::load(&path, &[format!("system.box=[{l},{l},{l}]")]).expect("case");
    let mut engine = fluctus::setup::build_engine(&rc, None).expect("engine");
    for _ in 0..50 {
        engine.advance().expect("stable");
    }
    let mut g = c.benchmark_group("dpd");
    g.throughput(Throughput::Elements(engine.particles() as u64));
    g.sample_size(20);
    g.bench_function(format!("step L={l}"), |b| b.iter(|| engine.advance().expect("stable")));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
