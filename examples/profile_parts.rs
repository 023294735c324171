//! Times the neighbour build and the force pass separately (development aid).
use fluctus::driver::{ForceInput, ForceScratch, compute_forces};
use fluctus::neighbour::NeighbourList;
use fluctus::noise::NoiseKind;
use fluctus::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
use fluctus::pair::{PairTable, StepContext, Sum, Vector};
use fluctus::system::SimBox;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

fn main() {
    let l: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let skin: f64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0.3);
    let n = (3.0 * l * l * l) as usize;
    let b = SimBox::<3>::new(Vector::<3>::repeat(l));
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let mut x: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() * l)).collect();
    let v: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() - 0.5)).collect();
    let tag: Vec<u32> = (0..n as u32).collect();
    let species = vec![0u16; n];
    let mut nl = NeighbourList::new(1.0, skin, b, n);
    let perm = nl.sort_permutation(&x);
    x = perm.iter().map(|&p| x[p as usize]).collect();
    let reps = 20;
    let t = Instant::now();
    for _ in 0..reps {
        let perm = nl.sort_permutation(&x);
        std::hint::black_box(&perm);
    }
    let t_sort = t.elapsed().as_secs_f64() / reps as f64;
    let t = Instant::now();
    for _ in 0..reps {
        nl.build(&x);
    }
    let t_build = t.elapsed().as_secs_f64() / reps as f64;
    let mut soft = PairTable::new(1, SoftParams::default());
    soft.set(0, 0, SoftParams::new(25.0, 1.0));
    let mut th = PairTable::new(1, ThermostatParams::default());
    let kt: f64 = std::env::var("KT").ok().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    th.set(0, 0, ThermostatParams::new(4.5, kt, 1.0, 2.0));
    let e = Sum(SoftRepulsion { table: soft }, DpdThermostat::new(th, PairTable::new(1, NoiseKind::Gaussian)));
    let mut f = vec![Vector::<3>::zeros(); n];
    let mut buf = ForceScratch::default();
    let inp = ForceInput { sim_box: &b, x: &x, v: &v, tag: &tag, species: &species, n_species: 1, body: &[] };
    let t = Instant::now();
    for s in 0..reps {
        let ctx = StepContext::new(1, s as u64, 0.04);
        compute_forces(&e, &ctx, &inp, &mut nl, false, &mut buf, &mut f);
    }
    let t_force = t.elapsed().as_secs_f64() / reps as f64;
    let t = Instant::now();
    for s in 0..reps {
        let ctx = StepContext::new(1, s as u64, 0.04);
        compute_forces(&e, &ctx, &inp, &mut nl, true, &mut buf, &mut f);
    }
    let t_fused = t.elapsed().as_secs_f64() / reps as f64;
    println!("fused build + force {:.2} ms", t_fused * 1e3);
    // Pairs inside the cutoff, counted once outside the timed loops.
    let pairs =
        (0..n).map(|i| (i + 1..n).filter(|&j| b.min_image(x[i] - x[j]).norm_squared() < 1.0).count()).sum::<usize>();
    println!(
        "N {n} skin {skin}: list pairs {} interacting {pairs}; sort {:.2} ms, build {:.2} ms, force {:.2} ms ({:.1} ns/list pair, {:.1} ns/interacting)",
        nl.pairs(),
        t_sort * 1e3,
        t_build * 1e3,
        t_force * 1e3,
        t_force * 1e9 / nl.pairs() as f64,
        t_force * 1e9 / pairs as f64
    );
}
