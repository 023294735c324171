//! Particle placement: case → [`Particles`] (lattice sites, uniform random
//! positions, an initial flow), with Maxwell–Boltzmann velocities. Every
//! source of particles (later: regions, LAMMPS data files) ends here.

use crate::case::{InitialFlow, Lattice, ResolvedCase};
use crate::geom::Vector;
use crate::noise::{Stream, stream_seed};
use crate::system::{Particles, SimBox, equipartition_mv2};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Places the particles (species in case order, tags 0..N in that order) and
/// draws Maxwell–Boltzmann velocities with zero total momentum, rescaled to
/// exactly kT over D N − D degrees of freedom.
pub fn initial_particles<const D: usize>(case: &ResolvedCase) -> Particles<D> {
    let c = &case.case;
    let l = Vector::<D>::from_iterator(c.system.box_.iter().copied());
    let vol: f64 = l.iter().product();
    let mut rng_x = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialPositions));
    let mut rng_v = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialVelocities));
    let mut p = Particles {
        x: vec![],
        v: vec![],
        f: vec![],
        img: vec![],
        tag: vec![],
        species: vec![],
        mass: vec![],
        inv_mass: vec![],
    };
    for (s, spec) in c.particles.iter().enumerate() {
        let mut push = |x: Vector<D>| {
            p.tag.push(p.x.len() as u32);
            p.x.push(x);
            p.species.push(s as u16);
            p.mass.push(spec.mass);
        };
        match spec.lattice {
            Some(Lattice::Sc) => {
                let a = spec.spacing.unwrap_or(1.0);
                let cells = crate::case::lattice_cells(&c.system.box_, a);
                let n: [usize; D] = std::array::from_fn(|k| cells[k]);
                let total: usize = n.iter().product();
                for idx in 0..total {
                    let mut rem = idx;
                    let mut x = Vector::<D>::zeros();
                    for k in 0..D {
                        let ik = rem % n[k];
                        rem /= n[k];
                        x[k] = (ik as f64 + 0.5) * l[k] / n[k] as f64;
                    }
                    push(x);
                }
            }
            None => {
                let count = spec.count.unwrap_or_else(|| (spec.number_density.unwrap_or(0.0) * vol).round() as u64);
                for _ in 0..count {
                    let mut x = Vector::<D>::from_fn(|k, _| rng_x.random::<f64>() * l[k]);
                    let mut img = [0; D];
                    SimBox::new(l).wrap(&mut x, &mut img);
                    push(x);
                }
            }
        }
    }
    let n = p.x.len();
    let kt = c.system.kt;
    p.v = p
        .mass
        .iter()
        .map(|m| {
            let s = (kt / m).sqrt();
            Vector::<D>::from_fn(|_, _| s * Distribution::<f64>::sample(&StandardNormal, &mut rng_v))
        })
        .collect();
    let mtot: f64 = p.mass.iter().sum();
    let pcm: Vector<D> = p.v.iter().zip(&p.mass).map(|(v, m)| v * *m).sum();
    let vcm = pcm / mtot;
    for v in p.v.iter_mut() {
        *v -= vcm;
    }
    if kt > 0.0 {
        let mv2: f64 = p.v.iter().zip(&p.mass).map(|(v, m)| m * v.norm_squared()).sum();
        let scale = (equipartition_mv2(kt, D, n) / mv2).sqrt();
        for v in p.v.iter_mut() {
            *v *= scale;
        }
    }
    for (s, spec) in c.particles.iter().enumerate() {
        let Some(flow) = spec.initial_flow else { continue };
        match flow {
            // 2-D only (validated): u = U sin(kx) cos(ky), v = −U cos(kx) sin(ky), k = 2π/L.
            InitialFlow::TaylorGreen if D == 2 => {
                let u = spec.flow_amplitude.unwrap_or(0.0);
                let k = 2.0 * std::f64::consts::PI / l[0];
                for i in (0..n).filter(|&i| p.species[i] as usize == s) {
                    let (x, y) = (p.x[i][0], p.x[i][1]);
                    p.v[i][0] += u * (k * x).sin() * (k * y).cos();
                    p.v[i][1] -= u * (k * x).cos() * (k * y).sin();
                }
            }
            InitialFlow::TaylorGreen => {}
        }
    }
    p.inv_mass = p.mass.iter().map(|m| 1.0 / m).collect();
    p.f = vec![Vector::<D>::zeros(); n];
    p.img = vec![[0; D]; n];
    p
}
