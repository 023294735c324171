//! Particle placement: case → [`Particles`] and rigid bodies (the scene's
//! positions, [`crate::case::scene`]; an initial flow), with
//! Maxwell–Boltzmann velocities. Every source of particles (later: LAMMPS
//! data files) ends here.

use crate::body::{BodyDef, BodyState, Motion, Surface, V3, pad};
use crate::case::scene::Scene;
use crate::case::{BodyShape, InitialFlow, ResolvedCase};
use crate::error::{Error, Result};
use crate::geom::Vector;
use crate::noise::{Stream, stream_seed};
use crate::system::{Particles, equipartition_mv2};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Places the particles (the case's scene, [`crate::case::scene`]: species
/// in case order, tags 0..N in that order, bodies carved out of the other
/// species) and draws Maxwell–Boltzmann velocities with zero total
/// momentum, rescaled to exactly kT over D N − D degrees of freedom. Each
/// body starts with the momentum and angular momentum its sites drew (its
/// share of the thermal draw) when free, at rest when held, at its imposed
/// motion when moving. The scene must be placeable (the validation placed it).
pub fn initial_state<const D: usize>(case: &ResolvedCase) -> Result<(Particles<D>, Vec<(BodyDef, BodyState)>)> {
    let c = &case.case;
    let l = Vector::<D>::from_iterator(c.system.box_.iter().copied());
    let scene = crate::case::scene::place::<D>(case).map_err(|e| Error::input(&case.file, "body", e))?;
    let mut rng_v = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialVelocities));
    let mass: Vec<f64> = scene.species.iter().map(|&s| c.particles[s as usize].mass).collect();
    let mut p = Particles {
        tag: (0..scene.x.len() as u32).collect(),
        x: scene.x.clone(),
        v: vec![],
        f: vec![],
        img: vec![],
        species: scene.species.clone(),
        mass,
        inv_mass: vec![],
        body: scene.body.clone(),
    };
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
    // A data file's velocities are kept as given; the particles without
    // one share the thermal draw's zero momentum and exact kT.
    let given = |i: usize| scene.given.get(i).and_then(|g| g.1);
    let drawn: Vec<usize> = (0..n).filter(|&i| given(i).is_none()).collect();
    for i in 0..n {
        if let Some(v) = given(i) {
            p.v[i] = v;
        }
    }
    if !drawn.is_empty() {
        let mtot: f64 = drawn.iter().map(|&i| p.mass[i]).sum();
        let pcm: Vector<D> = drawn.iter().map(|&i| p.v[i] * p.mass[i]).sum();
        let vcm = pcm / mtot;
        for &i in &drawn {
            p.v[i] -= vcm;
        }
        if kt > 0.0 {
            let mv2: f64 = drawn.iter().map(|&i| p.mass[i] * p.v[i].norm_squared()).sum();
            let scale = (equipartition_mv2(kt, D, drawn.len()) / mv2).sqrt();
            for &i in &drawn {
                p.v[i] *= scale;
            }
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
    for (i, g) in scene.given.iter().enumerate() {
        p.img[i] = g.0;
    }
    let bodies = bodies_of(case, &scene, &p);
    Ok((p, bodies))
}

/// The bodies of the scene, each from its sites' unwrapped positions and
/// masses, starting with its sites' momentum and angular momentum (free),
/// at rest (fixed) or at its imposed motion (moving).
fn bodies_of<const D: usize>(case: &ResolvedCase, scene: &Scene<D>, p: &Particles<D>) -> Vec<(BodyDef, BodyState)> {
    let c = &case.case;
    (0..scene.bodies.len())
        .map(|b| {
            let pb = &scene.bodies[b];
            let n = scene.templates[pb.entry].len();
            let x: Vec<Vector<D>> = (0..n).map(|k| scene.site(b, k)).collect();
            let m = &p.mass[pb.first..pb.first + n];
            let motion = c.body[pb.entry].motion(D);
            let (mut def, mut s) = BodyDef::from_sites::<D>(motion, pb.first as u32, &x, m);
            let spec = &c.body[pb.entry];
            def.surface = spec.bounce_back.then_some(match spec.shape {
                BodyShape::Sphere => Surface::Sphere(spec.radius),
                BodyShape::Slab => Surface::Slab { axis: spec.normal(D), half: spec.half_width() },
            });
            match motion {
                Motion::Free => {
                    let v = &p.v[pb.first..pb.first + n];
                    let mom: V3 = v.iter().zip(m).map(|(v, m)| pad(v) * *m).sum();
                    s.v = mom / def.mass;
                    let l: V3 = x.iter().zip(v).zip(m).map(|((x, v), m)| (pad(x) - s.r).cross(&pad(v)) * *m).sum();
                    let w_body = s.q.inverse_transform_vector(&l);
                    // L = I ω in the body frame: π is L there (2-D: its z).
                    s.pi = if D == 2 { V3::new(0.0, 0.0, w_body.z) } else { w_body };
                }
                Motion::Fixed => {}
                Motion::Moving { velocity, .. } => s.v = V3::from(velocity),
            }
            (def, s)
        })
        .collect()
}
