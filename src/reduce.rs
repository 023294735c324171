//! Ordered reductions: every sum over particles that enters a result runs
//! over fixed chunks of the storage order ([`CHUNK`]), each chunk summed in
//! order and the chunk sums added in chunk order, so the result is bitwise
//! the same for any thread count. (A domain-decomposed run will reduce the
//! same chunks across ranks in the same order.)

use crate::geom::Tensor;
use rayon::prelude::*;

/// Particles per parallel work item of per-particle loops. Fixed (never
/// derived from the thread count) so that partial sums cover the same
/// particles on any machine.
pub const CHUNK: usize = 256;

/// Σ_i f(i) over 0..n in fixed chunks, added in chunk order.
pub fn ordered_sum_by(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..n.min((c + 1) * CHUNK)).map(&f).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Σ f(x) over the items of `v`, in fixed chunks added in chunk order.
pub fn ordered_sum<T: Sync>(v: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    let parts: Vec<f64> = v.par_chunks(CHUNK).map(|c| c.iter().map(&f).sum::<f64>()).collect();
    parts.iter().sum()
}

/// Σ_i over 0..n of the tensors `add(t, i)` adds, in fixed chunks added in
/// chunk order (component by component).
pub fn ordered_tensor_sum(n: usize, add: impl Fn(&mut Tensor, usize) + Sync) -> Tensor {
    let parts: Vec<Tensor> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut t = [0.0; 9];
            for i in c * CHUNK..n.min((c + 1) * CHUNK) {
                add(&mut t, i);
            }
            t
        })
        .collect();
    let mut sum = [0.0; 9];
    for t in &parts {
        for (a, b) in sum.iter_mut().zip(t) {
            *a += b;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sum_does_not_depend_on_the_thread_count() {
        let n = 3 * CHUNK + 17;
        let x: Vec<f64> = (0..n).map(|i| ((i * 7919) % 1013) as f64 * 1e-3 + 1e10 * ((i % 3) as f64 - 1.0)).collect();
        let at = |threads: usize| {
            rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
                (
                    ordered_sum(&x, |v| *v).to_bits(),
                    ordered_sum_by(n, |i| x[i]).to_bits(),
                    ordered_tensor_sum(n, |t, i| t[4] += x[i])[4].to_bits(),
                )
            })
        };
        let one = at(1);
        assert_eq!(one, at(2));
        assert_eq!(one, at(3));
        assert_eq!(one.0, one.1);
        assert_eq!(one.0, one.2);
    }
}
