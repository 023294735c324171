//! Cost of one SDPD pair's noise: Philox blocks and Gaussian variates.
use fluctus::noise::{StepKey, Stream};
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

fn main() {
    let k = StepKey::new(5, Stream::SdpdPair, 17, 0);
    let n = 20_000_000u32;
    let t = Instant::now();
    let mut acc = 0u32;
    for i in 0..n {
        let b: [[u32; 4]; 3] = k.blocks(i, i + 7, 0);
        acc ^= b[0][0] ^ b[1][1] ^ b[2][2];
    }
    println!("3 interleaved blocks: {:.1} ns ({acc})", t.elapsed().as_nanos() as f64 / n as f64);
    let t = Instant::now();
    for i in 0..n {
        for d in 0..3 {
            acc ^= k.block(i, i + 7, d)[0];
        }
    }
    println!("3 single blocks: {:.1} ns ({acc})", t.elapsed().as_nanos() as f64 / n as f64);
    let t = Instant::now();
    let mut s = 0.0;
    for i in 0..n {
        let mut r = k.pair_blocks::<3>(i, i + 7);
        for _ in 0..6 {
            let x: f64 = StandardNormal.sample(&mut r);
            s += x;
        }
    }
    println!("prefetch 3 + 6 ziggurat normals: {:.1} ns ({s})", t.elapsed().as_nanos() as f64 / n as f64);
    words_only();
}

#[allow(dead_code)]
fn words_only() {
    use rand_core::Rng;
    let k = StepKey::new(5, Stream::SdpdPair, 17, 0);
    let n = 20_000_000u32;
    let t = Instant::now();
    let mut acc = 0u64;
    for i in 0..n {
        let mut r = k.pair_blocks::<3>(i, i + 7);
        for _ in 0..6 {
            acc ^= r.next_u64();
        }
    }
    println!("prefetch 3 + 6 u64 reads: {:.1} ns ({acc})", t.elapsed().as_nanos() as f64 / n as f64);
}
