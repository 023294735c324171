//! Which vector instructions the CPU has, detected once. Every vectorised
//! path has a scalar twin giving the same bits (tested), so this decides
//! speed only.

use std::sync::OnceLock;

/// AVX-512F and AVX-512VL, unless `FLUCTUS_NO_SIMD` is set (to run the
/// scalar paths on such a CPU).
pub fn avx512() -> bool {
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        std::env::var_os("FLUCTUS_NO_SIMD").is_none()
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
    })
}
