//! The memory a run will need, estimated from the case before anything is
//! allocated (`fluctus check` prints it; `run` refuses a case whose estimate
//! exceeds the memory this machine has available, naming both figures).
//!
//! The estimate adds the arrays the code holds, in bytes per particle (D the
//! dimension, 8-byte floats):
//! * particle state: x, v, f (3 × 8D), image counts 4D, tag 4, species 2,
//!   m and 1/m 16;
//! * the integrator's step scratch: predicted x, trial and new v, new f
//!   (4 × 8D) and image counts 4D;
//! * the neighbour list: reference positions 8D, cell and sort indices 8, the
//!   per-slab force buffers (≈ 3 accumulators per particle: the slab and the
//!   bins its halo reaches), and, when the list is kept (a skin, or SPH's two
//!   sweeps), 8 bytes per stored pair, ½ ρ V(r_c + skin) pairs per particle;
//! * SPH/SDPD: ρ, ρ̇ and their trial values, the per-particle point and
//!   accumulator (4 × 8 + 24 + 8D + 8);
//! * the observables' buffers ([`crate::observe::buffer_bytes`]);
//! * the largest transient: the final checkpoint's copy of the state
//!   (4 × 8D + 4D + 14 + field state), a trajectory frame (2 × 8D + 4D + 4),
//!   or a permuted array (8D), whichever is largest;
//! * a fixed base (program, thread stacks, allocator) and the allocator's
//!   slack, [`SLACK`] of the arrays (measured: see the README).

use crate::case::ResolvedCase;

/// Fixed memory of a run: the program, its thread stacks, the allocator's
/// arenas (measured as the intercept of peak RSS against N).
pub const BASE: f64 = 12e6;
/// The allocator's slack over the arrays (fragmentation, growth by doubling).
pub const SLACK: f64 = 0.10;

/// Named parts of the estimate, in bytes.
#[derive(Clone, Debug)]
pub struct MemoryEstimate {
    pub parts: Vec<(&'static str, f64)>,
}

impl MemoryEstimate {
    /// The estimated peak resident memory, in bytes.
    pub fn total(&self) -> f64 {
        self.parts.iter().map(|p| p.1).sum()
    }
    /// One line: the total and its parts, in MB.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self.parts.iter().map(|(n, b)| format!("{n} {:.1}", b / 1e6)).collect();
        format!("≈ {:.1} MB peak ({} MB)", self.total() / 1e6, parts.join(", "))
    }
}

/// The estimate for a case (see the module documentation).
pub fn estimate(rc: &ResolvedCase) -> MemoryEstimate {
    let c = &rc.case;
    let d = c.system.dimension as f64;
    let n = rc.particle_count() as f64;
    let vol: f64 = c.system.box_.iter().product();
    let rho = n / vol;
    let sph = rc.pairs.iter().any(|p| p.physics.sph().is_some());
    let skin = crate::setup::effective_skin_quiet(rc);
    let range = rc.max_cutoff() + skin;
    let ball = if c.system.dimension == 3 {
        4.0 / 3.0 * std::f64::consts::PI * range.powi(3)
    } else {
        std::f64::consts::PI * range * range
    };
    let kept = skin > 0.0 || sph;
    let acc = if sph { 8.0 * d + 8.0 } else { 8.0 * d };
    let state = n * (3.0 * 8.0 * d + 4.0 * d + 4.0 + 2.0 + 16.0);
    let scratch = n * (4.0 * 8.0 * d + 4.0 * d);
    let list = n * (8.0 * d + 8.0 + 3.0 * acc) + if kept { n * 0.5 * rho * ball * 8.0 } else { 0.0 };
    let field = if sph { n * (4.0 * 8.0 + 24.0 + 8.0 * d + 8.0) } else { 0.0 };
    let observe = crate::observe::buffer_bytes(rc);
    let field_state = if sph { 16.0 * n } else { 0.0 };
    let checkpoint = n * (4.0 * 8.0 * d + 4.0 * d + 14.0) + field_state;
    let frame = if c.output.trajectory_every > 0 { n * (2.0 * 8.0 * d + 4.0 * d + 4.0) } else { 0.0 };
    let transient = checkpoint.max(frame).max(n * 8.0 * d);
    let arrays = state + scratch + list + field + observe + transient;
    let mut parts = vec![("particles", state), ("step scratch", scratch), ("neighbour list", list)];
    if sph {
        parts.push(("SPH field", field));
    }
    if observe > 0.0 {
        parts.push(("observables", observe));
    }
    parts.push(("checkpoint/frame copy", transient));
    parts.push(("base and allocator slack", BASE + SLACK * arrays));
    MemoryEstimate { parts }
}

/// The memory this process may still use, in bytes: the kernel's
/// `MemAvailable`, or less if a cgroup (v2) limit leaves less; `None` where
/// neither can be read.
pub fn available() -> Option<f64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<f64>().ok())
            .map(|kb| kb * 1024.0)
    });
    let read = |p: &str| std::fs::read_to_string(p).ok().and_then(|s| s.trim().parse::<f64>().ok());
    let cgroup = match (read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory.current")) {
        (Some(max), Some(cur)) => Some((max - cur).max(0.0)),
        _ => None,
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}
