//! Case → force tables: the per-species-pair parameter tables of the
//! pair evaluators the case names, and the evaluator type they make
//! ([`pair_engine`]). A new pair model adds its table and its place in the
//! sum here (see [`crate::case::pairs`], "Adding a pair model").

use crate::case::{PairPhysics, ResolvedCase};
use crate::checkpoint::Checkpoint;
use crate::error::{Error, Result};
use crate::field::Pairwise;
use crate::noise::NoiseKind;
use crate::pair::PairTable;
use crate::pair::dpd::{DpdThermostat, SoftParams, SoftRepulsion, ThermostatParams};
use crate::pair::dpd_ext::{TransverseParams, TransverseThermostat};
use crate::pair::lj::{LennardJones, LjParams};
use crate::pair::{FrictionOnly, PairEvaluator, Sum};
use crate::sim::Engine;

/// The force-field parts a case names; physics it does not name is absent
/// from the evaluator type altogether.
pub struct Parts {
    pub soft: Option<SoftRepulsion>,
    pub tstat: Option<DpdThermostat>,
    /// The transverse thermostat of `dpd-ext` / `dpd-ext-tstat`.
    pub transverse: Option<TransverseThermostat>,
    pub lj: Option<LennardJones>,
}

pub fn build_parts(case: &ResolvedCase) -> Parts {
    let ns = case.case.particles.len();
    let kt = case.case.system.kt;
    let mut soft = PairTable::new(ns, SoftParams::default());
    let mut tstat = PairTable::new(ns, ThermostatParams::default());
    let mut tstat_noise = PairTable::new(ns, NoiseKind::Gaussian);
    let mut lj = PairTable::new(ns, LjParams::default());
    let mut transverse = PairTable::new(ns, TransverseParams::default());
    let mut transverse_noise = PairTable::new(ns, NoiseKind::Gaussian);
    let (mut has_soft, mut has_tstat, mut has_lj, mut has_transverse) = (false, false, false, false);
    for p in &case.pairs {
        let a = case.species_index(&p.between[0]).unwrap_or(0);
        let b = case.species_index(&p.between[1]).unwrap_or(0);
        match &p.physics {
            PairPhysics::Dpd(d) => {
                soft.set(a, b, SoftParams::new(d.a, d.cutoff));
                tstat.set(a, b, ThermostatParams::new(d.gamma, kt, d.cutoff, d.s));
                tstat_noise.set(a, b, d.noise);
                has_soft = true;
                has_tstat = true;
            }
            PairPhysics::DpdTstat(d) => {
                tstat.set(a, b, ThermostatParams::new(d.gamma, kt, d.cutoff, d.s));
                tstat_noise.set(a, b, d.noise);
                has_tstat = true;
            }
            PairPhysics::DpdExt(_) | PairPhysics::DpdExtTstat(_) => {
                let t = match &p.physics {
                    PairPhysics::DpdExt(d) => {
                        soft.set(a, b, SoftParams::new(d.a, d.cutoff));
                        has_soft = true;
                        d.thermostats()
                    }
                    PairPhysics::DpdExtTstat(d) => d.thermostats(),
                    _ => unreachable!("matched above"),
                };
                tstat.set(a, b, t.parallel(kt));
                tstat_noise.set(a, b, t.noise);
                transverse.set(a, b, t.transverse(kt));
                transverse_noise.set(a, b, t.noise);
                has_tstat = true;
                has_transverse = true;
            }
            PairPhysics::Lj(d) => {
                lj.set(a, b, LjParams::new(d.epsilon, d.sigma, d.cutoff, d.shift));
                has_lj = true;
            }
            PairPhysics::Wca(d) => {
                let w = d.lj();
                lj.set(a, b, LjParams::new(w.epsilon, w.sigma, w.cutoff, w.shift));
                has_lj = true;
            }
            // Built by `sph_engine`.
            PairPhysics::Sdpd(_) | PairPhysics::Sph(_) => {}
        }
    }
    Parts {
        soft: has_soft.then_some(SoftRepulsion { table: soft }),
        tstat: has_tstat.then(|| DpdThermostat::new(tstat, tstat_noise)),
        transverse: has_transverse.then_some(TransverseThermostat { table: transverse, noise: transverse_noise }),
        lj: has_lj.then_some(LennardJones { table: lj }),
    }
}

/// The engine of a case of pair evaluators: the evaluator type is the sum
/// of the parts the case names (physics it does not name is absent from the
/// inner loop), fresh or from a checkpoint.
pub fn pair_engine<const D: usize>(case: &ResolvedCase, restart: Option<&Checkpoint>) -> Result<Box<dyn Engine>> {
    let Parts { soft, tstat, transverse, lj } = build_parts(case);
    // A splitting integrator applies the thermostat in pair sweeps of its
    // own: the force sweep leaves it out. (The transverse thermostat is not
    // a central pair friction: the case validation refuses it there.)
    if case.case.integrator.integrator().sweeps_pairs() {
        assemble::<D, _>(soft, tstat.map(FrictionOnly), lj, case, restart)
    } else if let Some(t) = transverse {
        assemble::<D, _>(soft, tstat.map(|p| Sum(p, t)), lj, case, restart)
    } else {
        assemble::<D, _>(soft, tstat, lj, case, restart)
    }
}

/// The engine of the sum of the parts present.
fn assemble<const D: usize, T: PairEvaluator<D> + 'static>(
    soft: Option<SoftRepulsion>,
    tstat: Option<T>,
    lj: Option<LennardJones>,
    case: &ResolvedCase,
    restart: Option<&Checkpoint>,
) -> Result<Box<dyn Engine>> {
    fn make<const D: usize, E: PairEvaluator<D> + 'static>(
        e: E,
        case: &ResolvedCase,
        restart: Option<&Checkpoint>,
    ) -> Result<Box<dyn Engine>> {
        super::engine_of(Pairwise::new(e), case, restart)
    }
    // Every part by name: a part added to `Parts` must be placed here.
    match (soft, tstat, lj) {
        (Some(s), Some(t), None) => make::<D, _>(Sum(s, t), case, restart),
        (Some(s), Some(t), Some(l)) => make::<D, _>(Sum(Sum(s, t), l), case, restart),
        (None, Some(t), Some(l)) => make::<D, _>(Sum(l, t), case, restart),
        (None, Some(t), None) => make::<D, _>(t, case, restart),
        (None, None, Some(l)) => make::<D, _>(l, case, restart),
        (Some(s), None, None) => make::<D, _>(s, case, restart),
        (Some(s), None, Some(l)) => make::<D, _>(Sum(s, l), case, restart),
        (None, None, None) => Err(Error::Other("the case names no pair physics".into())),
    }
}
