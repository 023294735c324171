//! Counter-based pair noise: every random number of the code is a pure function
//! of where it is used, never of how many were drawn before it.
//!
//! # Scheme
//! Philox4x32-10 (Salmon, Moraes, Dror & Shaw, SC'11; the block function of the
//! pinned `rand_philox` crate, checked against Random123's known-answer vectors
//! in this module's tests) maps a 64-bit key and a 128-bit counter to four
//! 32-bit words. fluctus lays them out as
//!
//! | word | bits | content |
//! |---|---|---|
//! | key[0] | 0–31 | seed, low 32 bits |
//! | key[1] | 0–15 | seed, bits 32–47 |
//! | key[1] | 16–23 | sub-step (e.g. the stage of a splitting scheme) |
//! | key[1] | 24–31 | stream id ([`Stream`]) |
//! | ctr[0] | 0–31 | smaller particle tag |
//! | ctr[1] | 0–31 | larger particle tag |
//! | ctr[2] | 0–31 | step, low 32 bits |
//! | ctr[3] | 0–15 | draw index (block number within this pair and step) |
//! | ctr[3] | 16–31 | step, bits 32–47 |
//!
//! Seeds and steps therefore range over 0 ≤ x < 2⁴⁸. The pair's tags enter
//! sorted, so θ_ij = θ_ji exactly: the random force is antisymmetric by
//! construction and does not depend on which particle of a pair a thread holds,
//! on storage order, on the thread count, or on the history before a restart.
//!
//! Gaussian numbers come from `rand_distr::StandardNormal` (ziggurat) fed by a
//! [`PairRng`] that walks the draw index; a uniform variate of equal variance,
//! √3 (2u − 1), is the cheaper option ([`NoiseKind::Uniform`]).

use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use std::convert::Infallible;

/// Largest seed or step the counter layout holds (exclusive bound: 2⁴⁸).
pub const COUNTER_FIELD_LIMIT: u64 = 1 << 48;

/// The registry of random streams. Every consumer of random numbers in the code
/// has its own id here, so that two features can never draw the same numbers.
/// Ids are part of the reproducibility contract: never renumber one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Stream {
    /// DPD random pair force (Groot–Warren, dpd-tstat).
    DpdPair = 1,
    /// Initial uniform positions (non-pair stream, seeded into xoshiro).
    InitialPositions = 2,
    /// Initial Maxwell–Boltzmann velocities (non-pair stream, seeded into xoshiro).
    InitialVelocities = 3,
    /// The SDPD Wiener increments of a pair ([`crate::sph`]).
    SdpdPair = 4,
    /// Rigid bodies at set-up: random centres and random site templates
    /// (non-pair stream, seeded into xoshiro).
    BodyPlacement = 5,
    /// The transverse DPD noise of a pair, the D-vector ξ_ij of
    /// `dpd-ext` / `dpd-ext-tstat` ([`crate::pair::dpd_ext`]).
    DpdTransverse = 6,
}

impl Stream {
    /// Every stream, in id order (a new stream is added here too).
    pub const ALL: [Stream; 6] = [
        Stream::DpdPair,
        Stream::InitialPositions,
        Stream::InitialVelocities,
        Stream::SdpdPair,
        Stream::BodyPlacement,
        Stream::DpdTransverse,
    ];
    /// One more than the largest id.
    pub const SLOTS: usize = 7;
}

/// Shape of the pair random variate θ_ij (zero mean, unit variance).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NoiseKind {
    /// Standard normal (the default, as LAMMPS `pair dpd`).
    #[default]
    Gaussian,
    /// Uniform on (−√3, √3): same variance, cheaper, not Gaussian.
    Uniform,
}

/// The key of one (seed, stream, step, sub-step): everything but the pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepKey {
    key: [u32; 2],
    step_lo: u32,
    step_hi: u32,
}

impl StepKey {
    /// Builds the key; `seed` and `step` must be below [`COUNTER_FIELD_LIMIT`]
    /// (the case validation guarantees it for seeds; 2⁴⁸ steps is never reached).
    #[inline]
    pub fn new(seed: u64, stream: Stream, step: u64, substep: u8) -> Self {
        debug_assert!(seed < COUNTER_FIELD_LIMIT && step < COUNTER_FIELD_LIMIT);
        let key1 = ((seed >> 32) as u32 & 0xFFFF) | ((substep as u32) << 16) | ((stream as u32) << 24);
        StepKey { key: [seed as u32, key1], step_lo: step as u32, step_hi: ((step >> 32) as u32 & 0xFFFF) << 16 }
    }

    /// The four words of block `draw` for the pair of tags (`a`, `b`), in either order.
    #[inline(always)]
    pub fn block(&self, a: u32, b: u32, draw: u16) -> [u32; 4] {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        rand_philox::philox4x32_10([lo, hi, self.step_lo, self.step_hi | draw as u32], self.key)
    }

    /// Blocks `first .. first + N` of the pair (`a`, `b`) computed together,
    /// so that the ten rounds of the N independent blocks interleave
    /// (Philox4x32-10 of Salmon et al. 2011, the rounds written out here;
    /// word for word [`rand_philox::philox4x32_10`], tested).
    #[inline(always)]
    pub fn blocks<const N: usize>(&self, a: u32, b: u32, first: u16) -> [[u32; 4]; N] {
        const M0: u64 = 0xD251_1F53;
        const M1: u64 = 0xCD9E_8D57;
        const W0: u32 = 0x9E37_79B9;
        const W1: u32 = 0xBB67_AE85;
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let mut c: [[u32; 4]; N] =
            std::array::from_fn(|k| [lo, hi, self.step_lo, self.step_hi | (first as u32 + k as u32)]);
        let mut key = self.key;
        for r in 0..10 {
            if r > 0 {
                key[0] = key[0].wrapping_add(W0);
                key[1] = key[1].wrapping_add(W1);
            }
            for x in c.iter_mut() {
                let p0 = M0 * x[0] as u64;
                let p1 = M1 * x[2] as u64;
                *x = [(p1 >> 32) as u32 ^ x[1] ^ key[0], p1 as u32, (p0 >> 32) as u32 ^ x[3] ^ key[1], p0 as u32];
            }
        }
        c
    }

    /// The random generator of one pair at this step.
    #[inline(always)]
    pub fn pair(&self, a: u32, b: u32) -> PairRng {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        PairRng { key: *self, lo, hi, draw: 0, buf: [0; 4], pos: 4 }
    }

    /// The same stream as [`StepKey::pair`], its first `N` blocks computed
    /// up front (interleaved) and read in place: for a pair known to need
    /// about that many words. Past them it continues block by block.
    #[inline(always)]
    pub fn pair_blocks<const N: usize>(&self, a: u32, b: u32) -> BlockRng<N> {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        BlockRng { blocks: self.blocks::<N>(lo, hi, 0), pos: 0, key: *self, lo, hi, rest: None }
    }

    /// One unit-variance variate θ for the pair (`a`, `b`), symmetric in the tags.
    #[inline(always)]
    pub fn pair_variate(&self, a: u32, b: u32, kind: NoiseKind) -> f64 {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        self.pair_variate_from(lo, hi, self.block(lo, hi, 0), kind)
    }

    /// [`StepKey::pair_variate`] of the pair of tags `lo` < `hi` given its
    /// block 0, `first` (from [`StepKey::first_blocks`]).
    #[inline(always)]
    pub fn pair_variate_from(&self, lo: u32, hi: u32, first: [u32; 4], kind: NoiseKind) -> f64 {
        match kind {
            NoiseKind::Gaussian => {
                StandardNormal.sample(&mut PairRng { key: *self, lo, hi, draw: 1, buf: first, pos: 0 })
            }
            NoiseKind::Uniform => {
                let u = rand_philox::u32_to_unit_f64(first[0]);
                3f64.sqrt() * (2.0 * u - 1.0)
            }
        }
    }

    /// Block 0 of each pair of tags (`lo[m]`, `hi[m]`), lo < hi, into
    /// `out[m]`: [`StepKey::block`] word for word, eight pairs at a time
    /// in vector lanes where the CPU has AVX-512 (tested against the scalar
    /// blocks).
    pub fn first_blocks(&self, lo: &[u32], hi: &[u32], out: &mut [[u32; 4]]) {
        assert!(lo.len() == hi.len() && out.len() == lo.len());
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx512() {
            // SAFETY: the CPU has the feature the function enables.
            done = unsafe { self.first_blocks_avx512(lo, hi, out) };
        }
        for m in done..lo.len() {
            out[m] = self.block(lo[m], hi[m], 0);
        }
    }

    /// [`StepKey::first_blocks`] for the whole multiples of eight pairs
    /// (returned): the ten Philox4x32-10 rounds of [`StepKey::blocks`] with
    /// one pair per 64-bit lane (each word zero-extended, the 32×32 → 64-bit
    /// products by `vpmuludq`).
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn first_blocks_avx512(&self, lo: &[u32], hi: &[u32], out: &mut [[u32; 4]]) -> usize {
        use std::arch::x86_64::*;
        let full = lo.len() / 8 * 8;
        let m0 = _mm512_set1_epi64(0xD251_1F53);
        let m1 = _mm512_set1_epi64(0xCD9E_8D57);
        let low = _mm512_set1_epi64(0xFFFF_FFFF);
        for c in (0..full).step_by(8) {
            // SAFETY: c + 8 ≤ len for both tag slices.
            let (a, b) = unsafe {
                (_mm256_loadu_si256(lo.as_ptr().add(c).cast()), _mm256_loadu_si256(hi.as_ptr().add(c).cast()))
            };
            let mut x = [
                _mm512_cvtepu32_epi64(a),
                _mm512_cvtepu32_epi64(b),
                _mm512_set1_epi64(self.step_lo as i64),
                _mm512_set1_epi64(self.step_hi as i64),
            ];
            let mut key = self.key;
            for r in 0..10 {
                if r > 0 {
                    key[0] = key[0].wrapping_add(0x9E37_79B9);
                    key[1] = key[1].wrapping_add(0xBB67_AE85);
                }
                let p0 = _mm512_mul_epu32(m0, x[0]);
                let p1 = _mm512_mul_epu32(m1, x[2]);
                let k0 = _mm512_set1_epi64(key[0] as i64);
                let k1 = _mm512_set1_epi64(key[1] as i64);
                x = [
                    _mm512_xor_si512(_mm512_xor_si512(_mm512_srli_epi64::<32>(p1), x[1]), k0),
                    _mm512_and_si512(p1, low),
                    _mm512_xor_si512(_mm512_xor_si512(_mm512_srli_epi64::<32>(p0), x[3]), k1),
                    _mm512_and_si512(p0, low),
                ];
            }
            let mut words = [[0u32; 8]; 4];
            for (w, v) in words.iter_mut().zip(x) {
                // SAFETY: 8 u32 fit in the destination.
                unsafe { _mm256_storeu_si256(w.as_mut_ptr().cast(), _mm512_cvtepi64_epi32(v)) };
            }
            for (l, o) in out[c..c + 8].iter_mut().enumerate() {
                *o = [words[0][l], words[1][l], words[2][l], words[3][l]];
            }
        }
        full
    }
}

/// A generator over the blocks of one pair at one step: draw index 0, 1, 2, …
/// It is a `rand` generator, so any `rand_distr` distribution can sample from it.
#[derive(Clone, Debug)]
pub struct PairRng {
    key: StepKey,
    lo: u32,
    hi: u32,
    /// The next block to compute.
    draw: u16,
    buf: [u32; 4],
    pos: usize,
}

impl PairRng {
    #[inline]
    fn refill(&mut self) {
        self.buf = self.key.block(self.lo, self.hi, self.draw);
        // 65 536 blocks per pair and step is far beyond any use; wrapping would
        // repeat numbers, so it is a hard error in debug builds.
        debug_assert!(self.draw < u16::MAX);
        self.draw = self.draw.wrapping_add(1);
        self.pos = 0;
    }
}

impl rand_core::TryRng for PairRng {
    type Error = Infallible;
    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        if self.pos >= 4 {
            self.refill();
        }
        let w = self.buf[self.pos];
        self.pos += 1;
        Ok(w)
    }
    /// Two words of one block (a u64 never straddles two blocks: the last
    /// word of a block is skipped when it is the next one).
    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        if self.pos > 2 {
            self.refill();
        }
        let w = (self.buf[self.pos] as u64) | ((self.buf[self.pos + 1] as u64) << 32);
        self.pos += 2;
        Ok(w)
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(4) {
            let w = self.next_u32().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
        Ok(())
    }
}

/// The generator of [`StepKey::pair_blocks`]: `N` blocks held in place,
/// then [`PairRng`] from block `N` on. Word for word the stream of
/// [`StepKey::pair`] (tested).
#[derive(Clone, Debug)]
pub struct BlockRng<const N: usize> {
    blocks: [[u32; 4]; N],
    /// Next word within the held blocks (4 per block).
    pos: usize,
    key: StepKey,
    lo: u32,
    hi: u32,
    /// The continuation from block N, once needed.
    rest: Option<PairRng>,
}

impl<const N: usize> BlockRng<N> {
    #[cold]
    fn rest(&mut self) -> &mut PairRng {
        self.rest.get_or_insert(PairRng {
            key: self.key,
            lo: self.lo,
            hi: self.hi,
            draw: N as u16,
            buf: [0; 4],
            pos: 4,
        })
    }
}

impl<const N: usize> rand_core::TryRng for BlockRng<N> {
    type Error = Infallible;
    #[inline(always)]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        if self.pos < 4 * N {
            let w = self.blocks[self.pos / 4][self.pos % 4];
            self.pos += 1;
            return Ok(w);
        }
        Ok(self.rest().next_u32())
    }
    #[inline(always)]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        if self.pos % 4 == 3 {
            self.pos += 1;
        }
        if self.pos < 4 * N {
            let b = &self.blocks[self.pos / 4];
            let k = self.pos % 4;
            self.pos += 2;
            return Ok((b[k] as u64) | ((b[k + 1] as u64) << 32));
        }
        Ok(self.rest().next_u64())
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(4) {
            let w = self.next_u32().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
        Ok(())
    }
}

/// Seed for a non-pair stream (initial positions, velocities): mixes the
/// seed and the stream id through SplitMix64 for `Xoshiro256PlusPlus::seed_from_u64`.
pub fn stream_seed(seed: u64, stream: Stream) -> u64 {
    rand_philox::splitmix64(seed ^ ((stream as u64) << 56))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A splitting scheme's sub-steps draw their own numbers: the step
    /// context re-keyed for sub-step s holds StepKey(seed, stream, step, s)
    /// for every stream, distinct from the other sub-steps' (sharing them
    /// would correlate the two thermostat sweeps of one step).
    #[test]
    fn substeps_are_keyed_apart() {
        let ctx = crate::pair::StepContext::new(9, 41, 0.01);
        for s in Stream::ALL {
            let keys: Vec<StepKey> = (0..3u8).map(|sub| ctx.with_substep(sub).key(s)).collect();
            for (sub, k) in keys.iter().enumerate() {
                assert_eq!(*k, StepKey::new(9, s, 41, sub as u8), "{s:?} sub-step {sub}");
            }
            assert!(keys[0] != keys[1] && keys[1] != keys[2] && keys[0] != keys[2], "{s:?}");
        }
    }

    /// The batched first blocks (eight pairs per vector where the CPU has
    /// AVX-512, the rest scalar) equal the scalar blocks word for word, for
    /// every count of pairs up to 41 (whole vectors and tails), extreme
    /// tags, seeds and steps, and the variates drawn from them equal
    /// `pair_variate`'s.
    #[test]
    fn first_blocks_equal_the_scalar_blocks() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 32) as u32
        };
        for (seed, step, sub) in [(0, 0, 0), (COUNTER_FIELD_LIMIT - 1, COUNTER_FIELD_LIMIT - 1, 255), (2024, 77, 1)] {
            let key = StepKey::new(seed, Stream::DpdPair, step, sub);
            for n in 0..=41 {
                let (mut lo, mut hi) = (Vec::new(), Vec::new());
                for m in 0..n {
                    let (a, b) = if m == 0 { (u32::MAX - 1, u32::MAX) } else { (next(), next()) };
                    lo.push(a.min(b));
                    hi.push(a.max(b));
                }
                let mut out = vec![[0; 4]; n];
                key.first_blocks(&lo, &hi, &mut out);
                for m in 0..n {
                    assert_eq!(out[m], key.block(lo[m], hi[m], 0), "n = {n}, pair {m}");
                    for kind in [NoiseKind::Gaussian, NoiseKind::Uniform] {
                        let x = key.pair_variate_from(lo[m], hi[m], out[m], kind);
                        assert_eq!(x.to_bits(), key.pair_variate(hi[m], lo[m], kind).to_bits());
                    }
                }
            }
        }
    }

    /// Random123 `kat_vectors`, the three philox4x32 10 lines
    /// (counter[4], key[2] → output[4]).
    #[test]
    fn philox_known_answers() {
        let kat: [([u32; 4], [u32; 2], [u32; 4]); 3] = [
            ([0; 4], [0; 2], [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]),
            ([u32::MAX; 4], [u32::MAX; 2], [0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd]),
            (
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0],
                [0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1],
            ),
        ];
        for (ctr, key, out) in kat {
            assert_eq!(rand_philox::philox4x32_10(ctr, key), out);
        }
    }

    /// The interleaved blocks are rand_philox's, word for word, and
    /// `BlockRng` yields the plain generator's stream, past its held blocks too.
    #[test]
    fn interleaved_blocks_equal_the_reference() {
        use rand_core::Rng;
        let k = StepKey::new(0x0000_1234_89AB_CDEF, Stream::SdpdPair, 0x0000_0005_0000_0007, 0);
        let b: [[u32; 4]; 3] = k.blocks(9, 2, 5);
        for (d, blk) in b.iter().enumerate() {
            assert_eq!(*blk, k.block(2, 9, 5 + d as u16));
        }
        let mut a = k.pair(4, 1);
        let mut q = k.pair_blocks::<2>(1, 4);
        for n in 0..40 {
            if n % 3 == 0 {
                assert_eq!(a.next_u32(), q.next_u32());
            } else {
                assert_eq!(a.next_u64(), q.next_u64());
            }
        }
    }

    #[test]
    fn layout_puts_fields_where_documented() {
        let k = StepKey::new(0x0000_1234_89AB_CDEF, Stream::DpdPair, 0x0000_0005_0000_0007, 3);
        assert_eq!(k.key, [0x89AB_CDEF, 0x0103_1234]);
        assert_eq!(k.step_lo, 7);
        assert_eq!(k.step_hi, 5 << 16);
        // The block is Philox at exactly the documented counter.
        let expect = rand_philox::philox4x32_10([2, 9, 7, (5 << 16) | 1], k.key);
        assert_eq!(k.block(9, 2, 1), expect);
        assert_eq!(k.block(2, 9, 1), expect);
    }

    #[test]
    fn every_field_changes_the_numbers() {
        let base = StepKey::new(11, Stream::DpdPair, 100, 0);
        let b0 = base.block(3, 4, 0);
        assert_ne!(StepKey::new(12, Stream::DpdPair, 100, 0).block(3, 4, 0), b0);
        assert_ne!(StepKey::new(11, Stream::SdpdPair, 100, 0).block(3, 4, 0), b0);
        assert_ne!(StepKey::new(11, Stream::DpdPair, 101, 0).block(3, 4, 0), b0);
        assert_ne!(StepKey::new(11, Stream::DpdPair, 100, 1).block(3, 4, 0), b0);
        assert_ne!(base.block(3, 5, 0), b0);
        assert_ne!(base.block(3, 4, 1), b0);
    }

    #[test]
    fn the_registry_lists_every_stream_once_below_its_slot_count() {
        let ids: Vec<usize> = Stream::ALL.iter().map(|s| *s as usize).collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "ids in order, each once: {ids:?}");
        assert_eq!(ids.last().map(|i| i + 1), Some(Stream::SLOTS));
    }

    /// The non-pair generators of different seeds or streams start apart:
    /// independent seeds (a multi-seed study) must not share their initial
    /// positions or velocities, nor one stream another's numbers.
    #[test]
    fn every_seed_and_stream_seeds_its_own_generator() {
        let seeds = [0u64, 1, 2, 3, 7, 42, 777, 12345, 1 << 40, u64::MAX];
        let mut all = std::collections::BTreeSet::new();
        for &seed in &seeds {
            for s in Stream::ALL {
                assert!(all.insert(stream_seed(seed, s)), "seed {seed}, stream {s:?} repeats a generator seed");
            }
        }
    }
}
