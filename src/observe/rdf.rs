//! The radial distribution function g(r) of all particles (`kind = "rdf"`),
//! accumulated over the sampled production frames ([`crate::rdf`]).

use super::plan::PlanInput;
use crate::rdf::Rdf;
use crate::sim::Frame;
use crate::system::SimBox;
use serde::{Deserialize, Serialize};

use super::ObserveContext;
use super::common::{Results, Segments, Series};

/// g(r) over the production frames every `every` steps. (Saved as the
/// tuple (seg, every, rdf, frames) it was: postcard writes a struct as the
/// tuple of its fields.)
#[derive(Serialize, Deserialize)]
pub(super) struct RadialDistribution {
    seg: Segments,
    every: u64,
    rdf: Rdf,
    /// Frames added.
    frames: usize,
}

impl RadialDistribution {
    /// `r_max`: the largest separation (default half the shortest box
    /// edge); `bins` shells (default 100).
    pub(super) fn new(every: u64, r_max: Option<f64>, bins: Option<u64>, ctx: &ObserveContext) -> Self {
        let half = crate::geom::half_shortest_edge(&ctx.edges);
        RadialDistribution {
            seg: ctx.segments(1),
            every,
            rdf: Rdf::new(r_max.unwrap_or(half), bins.unwrap_or(100) as usize),
            frames: 0,
        }
    }

    pub(super) fn due(&self, step: u64) -> bool {
        self.seg.due(step, self.every)
    }

    pub(super) fn sample(&mut self, f: &Frame, ctx: &ObserveContext) {
        match ctx.dim {
            2 => rdf_frame::<2>(&mut self.rdf, f, &ctx.edges),
            _ => rdf_frame::<3>(&mut self.rdf, f, &ctx.edges),
        }
        self.frames += 1;
    }

    pub(super) fn finish(&self, ctx: &ObserveContext, res: &mut Results) {
        if self.frames == 0 {
            res.warnings.push("rdf: no frame was sampled".into());
            return;
        }
        let g = self.rdf.result(ctx.dim);
        res.series.push(Series {
            name: "rdf".into(),
            columns: vec![("r".into(), g.iter().map(|x| x.0).collect()), ("g".into(), g.iter().map(|x| x.1).collect())],
        });
    }
}

fn rdf_frame<const D: usize>(rdf: &mut Rdf, f: &Frame, edges: &[f64]) {
    let x: Vec<crate::geom::Vector<D>> =
        f.positions.chunks_exact(D).map(crate::geom::Vector::<D>::from_column_slice).collect();
    let b = SimBox::new(crate::geom::Vector::<D>::from_column_slice(edges));
    rdf.add_frame(&x, &b);
}

/// Its `fluctus check` line and the numbers it holds (its histogram only).
pub(super) fn plan(r_max: Option<f64>, bins: Option<u64>, p: &PlanInput) -> (String, f64) {
    let text = format!(
        "; {} frames, all pairs up to r_max = {} in {} bins (one O(N²) pass per frame over {} particles)",
        p.production / p.every,
        r_max.unwrap_or(p.half_edge),
        bins.unwrap_or(100),
        p.n
    );
    (text, 0.0)
}
