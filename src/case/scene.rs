//! The scene of a case: where every particle starts. Species in case order
//! (tags 0..N in that order), each placed on its lattice or uniformly at
//! random (at `number_density` of the volume the carved bodies leave, or
//! exactly `count`), except inside rigid bodies (`[[body]]`, carved out); a body
//! species placed only inside its bodies, every body of an entry from one
//! template of site offsets. Positions only: velocities and masses are
//! [`crate::setup::place`]'s. The case's particle counts come from here
//! when it has bodies ([`super::ResolvedCase::species_count`]).

use super::{BodyShape, BodySpec, Lattice, ResolvedCase};
use crate::body::NO_BODY;
use crate::geom::Vector;
use crate::noise::{Stream, stream_seed};
use crate::system::SimBox;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One body of the scene.
#[derive(Clone, Debug)]
pub struct PlacedBody<const D: usize> {
    /// Its `[[body]]` entry.
    pub entry: usize,
    pub centre: Vector<D>,
    /// Index (= tag) of its first site; its sites are consecutive.
    pub first: usize,
}

/// The placed scene.
#[derive(Clone, Debug, Default)]
pub struct Scene<const D: usize> {
    /// Wrapped positions, in tag order.
    pub x: Vec<Vector<D>>,
    pub species: Vec<u16>,
    /// The body of each particle ([`NO_BODY`] for none); empty without bodies.
    pub body: Vec<u32>,
    pub bodies: Vec<PlacedBody<D>>,
    /// Site offsets from the centre, one template per `[[body]]` entry.
    pub templates: Vec<Vec<Vector<D>>>,
    /// The atoms of a LAMMPS data file (`from`), tags 0..M: their image
    /// flags and velocities (None when the file has none).
    pub given: Vec<([i32; D], Option<Vector<D>>)>,
}

impl<const D: usize> Scene<D> {
    /// The unwrapped position of site `k` of body `b`.
    pub fn site(&self, b: usize, k: usize) -> Vector<D> {
        let pb = &self.bodies[b];
        pb.centre + self.templates[pb.entry][k]
    }
}

/// The `[[body]]` entry whose sites a species is, if any.
pub fn body_entry_of(rc: &ResolvedCase, species: usize) -> Option<usize> {
    let name = &rc.case.particles.get(species)?.species;
    rc.case.body.iter().position(|b| &b.species == name)
}

/// The site offsets of one body of `spec` centred at `centre`: the sites of
/// the species' lattice inside the shape (sphere: a lattice centred on the
/// body; slab: the box's lattice, (i + ½) L/n), or round(ρ V_body) uniform
/// random points in it (V_body = 4πa³/3, πa² in 2-D, or the slab's t·A),
/// shifted so that their mean is the centre (a slab: along its normal only),
/// by ≈ a/√n: a site may then stick out of the nominal shape by as much.
fn template<const D: usize>(
    spec: &BodySpec,
    lattice: Option<(Lattice, f64)>,
    density: f64,
    sim_box: &SimBox<D>,
    centre: &Vector<D>,
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<Vector<D>> {
    let l = sim_box.l;
    let slab = spec.shape == BodyShape::Slab;
    let normal = spec.normal(D);
    let a = spec.half_width();
    let inside = |p: &Vector<D>| spec.contains(p.as_slice());
    let mut out = Vec::new();
    match lattice {
        Some((Lattice::Sc, h)) if slab => {
            let cells = super::lattice_cells(&l.iter().copied().collect::<Vec<_>>(), h);
            let total: usize = cells.iter().take(D).product();
            for idx in 0..total {
                let mut rem = idx;
                let x = Vector::<D>::from_fn(|k, _| {
                    let i = rem % cells[k];
                    rem /= cells[k];
                    (i as f64 + 0.5) * l[k] / cells[k] as f64
                });
                let p = sim_box.min_image(x - centre);
                if inside(&p) {
                    out.push(p);
                }
            }
            // Centred along the normal like the random sites, so that the
            // body's centre (the bounce surface's) is the nominal one.
            let mean = out.iter().map(|p| p[normal]).sum::<f64>() / out.len().max(1) as f64;
            for p in &mut out {
                p[normal] -= mean;
            }
        }
        Some((Lattice::Sc, h)) => {
            let m = (a / h).floor() as i64;
            let side = (2 * m + 1) as usize;
            for idx in 0..side.pow(D as u32) {
                let mut rem = idx;
                let p = Vector::<D>::from_fn(|_, _| {
                    let i = (rem % side) as i64 - m;
                    rem /= side;
                    i as f64 * h
                });
                if inside(&p) {
                    out.push(p);
                }
            }
        }
        None => {
            let n = (density * spec.volume(l.as_slice())).round() as usize;
            while out.len() < n {
                let p = Vector::<D>::from_fn(|k, _| {
                    if slab && k != normal {
                        (rng.random::<f64>() - 0.5) * l[k]
                    } else {
                        (2.0 * rng.random::<f64>() - 1.0) * a
                    }
                });
                if inside(&p) {
                    out.push(p);
                }
            }
            // Centred: the body's centre of mass (its sites have one mass)
            // is the centre it was given (a slab's, along its normal).
            let mut mean = out.iter().sum::<Vector<D>>() / n.max(1) as f64;
            if slab {
                mean = Vector::<D>::from_fn(|k, _| if k == normal { mean[k] } else { 0.0 });
            }
            for p in &mut out {
                *p -= mean;
            }
        }
    }
    out
}

/// Random centres of `spec` (or its given ones), none closer to another
/// body than the sum of radii plus `gap` (periodic).
fn centres<const D: usize>(
    spec: &BodySpec,
    sim_box: &SimBox<D>,
    placed: &[(Vector<D>, &BodySpec)],
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Vec<Vector<D>>, String> {
    if !spec.centers.is_empty() {
        // Wrapped into the box (carving and the bounce use the minimum image).
        return Ok(spec
            .centers
            .iter()
            .map(|c| {
                let mut x = Vector::<D>::from_fn(|k, _| c[k]);
                sim_box.wrap(&mut x, &mut [0; D]);
                x
            })
            .collect());
    }
    let gap = spec.gap.unwrap_or(0.0);
    let mut all: Vec<(Vector<D>, &BodySpec)> = placed.to_vec();
    let mut out = Vec::new();
    let n = spec.count.unwrap_or(0) as usize;
    const TRIES: usize = 100_000;
    for b in 0..n {
        let mut ok = None;
        for _ in 0..TRIES {
            let c = Vector::<D>::from_fn(|k, _| rng.random::<f64>() * sim_box.l[k]);
            let free = all.iter().all(|(o, other)| spec.clear_of(other, sim_box.min_image(c - o).as_slice(), gap));
            if free {
                ok = Some(c);
                break;
            }
        }
        let Some(c) = ok else {
            return Err(format!(
                "found room for only {b} of {n} bodies of radius {} (gap {gap}) in {TRIES} random tries each; lower count or gap, or give centers",
                spec.radius
            ));
        };
        all.push((c, spec));
        out.push(c);
    }
    Ok(out)
}

/// Places the scene of a case (deterministic in its seed). An error names
/// why the bodies cannot be placed.
pub fn place<const D: usize>(rc: &ResolvedCase) -> Result<Scene<D>, String> {
    let c = &rc.case;
    let l = Vector::<D>::from_iterator(c.system.box_.iter().copied());
    let sim_box = SimBox::new(l);
    let vol: f64 = l.iter().product();
    let mut rng_x = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::InitialPositions));
    let mut rng_b = Xoshiro256PlusPlus::seed_from_u64(stream_seed(c.system.seed, Stream::BodyPlacement));
    // Every body's centre, and each entry's template.
    let mut entry_centres = Vec::with_capacity(c.body.len());
    // Random centres keep clear of every given one, whichever entry comes first.
    let mut placed: Vec<(Vector<D>, &BodySpec)> = c
        .body
        .iter()
        .flat_map(|b| {
            b.centers.iter().map(move |x| {
                let mut x = Vector::<D>::from_fn(|k, _| x[k]);
                sim_box.wrap(&mut x, &mut [0; D]);
                (x, b)
            })
        })
        .collect();
    let mut templates = Vec::with_capacity(c.body.len());
    for spec in &c.body {
        let cs = centres(spec, &sim_box, &placed, &mut rng_b)?;
        if spec.centers.is_empty() {
            placed.extend(cs.iter().map(|&x| (x, spec)));
        }
        let sp = rc.species_index(&spec.species).and_then(|s| c.particles.get(s));
        let lattice = sp.and_then(|p| p.lattice.map(|l| (l, p.spacing.unwrap_or(1.0))));
        let density = sp.and_then(|p| p.number_density).unwrap_or(0.0);
        let first = cs.first().copied().unwrap_or_else(Vector::<D>::zeros);
        templates.push(template::<D>(spec, lattice, density, &sim_box, &first, &mut rng_b));
        entry_centres.push(cs);
    }
    let carving: Vec<(Vector<D>, &BodySpec)> = c
        .body
        .iter()
        .zip(&entry_centres)
        .filter(|(s, _)| s.carve)
        .flat_map(|(s, cs)| cs.iter().map(move |&x| (x, s)))
        .collect();
    let carved = |x: &Vector<D>| carving.iter().any(|(o, s)| s.contains(sim_box.min_image(x - o).as_slice()));
    let has_bodies = !c.body.is_empty();
    let free_vol =
        vol - c.body.iter().filter(|b| b.carve).map(|b| b.volume(&c.system.box_) * b.bodies() as f64).sum::<f64>();
    let mut sc = Scene { templates, ..Default::default() };
    // A data file's atoms first, in id order (`from`, [`super::from_data`]).
    if let Some(d) = rc.data.iter().flatten().next() {
        let species_of: Vec<Option<usize>> = (0..=d.types)
            .map(|t| (0..c.particles.len()).find(|&s| rc.data_of(s).is_some_and(|(_, k)| k == t)))
            .collect();
        for a in &d.atoms {
            let Some(s) = species_of[a.kind as usize] else { continue };
            let mut x = Vector::<D>::from_fn(|k, _| a.x[k] - d.lo[k]);
            let mut img: [i32; D] = std::array::from_fn(|k| a.image[k]);
            sim_box.wrap(&mut x, &mut img);
            sc.x.push(x);
            sc.species.push(s as u16);
            if has_bodies {
                sc.body.push(NO_BODY);
            }
            sc.given.push((img, a.v.map(|v| Vector::<D>::from_fn(|k, _| v[k]))));
        }
    }
    for (s, spec) in c.particles.iter().enumerate() {
        if spec.from.is_some() {
            continue;
        }
        let push = |sc: &mut Scene<D>, x: Vector<D>, body: u32| {
            sc.x.push(x);
            sc.species.push(s as u16);
            if has_bodies {
                sc.body.push(body);
            }
        };
        if let Some(e) = body_entry_of(rc, s) {
            // A body species: its sites, body by body (every entry of this
            // species, in case order).
            for (e2, bspec) in c.body.iter().enumerate().skip(e) {
                if bspec.species != spec.species {
                    continue;
                }
                for &centre in &entry_centres[e2] {
                    let b = sc.bodies.len();
                    sc.bodies.push(PlacedBody { entry: e2, centre, first: sc.x.len() });
                    for k in 0..sc.templates[e2].len() {
                        let mut x = centre + sc.templates[e2][k];
                        sim_box.wrap(&mut x, &mut [0; D]);
                        push(&mut sc, x, b as u32);
                    }
                }
            }
            continue;
        }
        match spec.lattice {
            Some(Lattice::Sc) => {
                let a = spec.spacing.unwrap_or(1.0);
                let cells = super::lattice_cells(&c.system.box_, a);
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
                    if !carved(&x) {
                        push(&mut sc, x, NO_BODY);
                    }
                }
            }
            None => {
                // Exactly `count`, or round(ρ V_free) with V_free the box less
                // the carved bodies (no two overlap), uniform in what is left
                // (without bodies the draws are those of a plain fill).
                let count =
                    spec.count.unwrap_or_else(|| (spec.number_density.unwrap_or(0.0) * free_vol).round() as u64);
                let mut placed = 0u64;
                let mut tries = 0u64;
                while placed < count {
                    tries += 1;
                    if tries > 1000 + 100 * count {
                        return Err(format!(
                            "placed only {placed} of {count} particles of `{}` outside the bodies in {} random tries: the bodies leave too little room",
                            spec.species,
                            tries - 1
                        ));
                    }
                    let mut x = Vector::<D>::from_fn(|k, _| rng_x.random::<f64>() * l[k]);
                    sim_box.wrap(&mut x, &mut [0; D]);
                    if !carved(&x) {
                        push(&mut sc, x, NO_BODY);
                        placed += 1;
                    }
                }
            }
        }
    }
    Ok(sc)
}

/// The `[[body]]` entry of every body, in body (= tag) order: species in
/// case order, each species' entries in case order.
pub fn body_entries(rc: &ResolvedCase) -> Vec<usize> {
    let c = &rc.case;
    let mut out = Vec::new();
    for p in &c.particles {
        for (e, b) in c.body.iter().enumerate() {
            if b.species == p.species {
                out.extend(std::iter::repeat_n(e, b.bodies()));
            }
        }
    }
    out
}

/// Particles of each species (case order) the scene holds.
pub fn census(rc: &ResolvedCase) -> Result<Vec<u64>, String> {
    let species = match rc.case.system.dimension {
        2 => place::<2>(rc)?.species,
        _ => place::<3>(rc)?.species,
    };
    let mut n = vec![0u64; rc.case.particles.len()];
    for s in species {
        n[s as usize] += 1;
    }
    Ok(n)
}
