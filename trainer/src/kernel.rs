//! Matrix-product kernels for the batched training passes.
//!
//! One operation: `C (=|+=) A · B` with A of shape m×k read through
//! arbitrary strides (so `W`, `Wᵀ` and `dZ` are all used in place, without
//! copies), B row-major (`ldb`) and C row-major (`ldc`). Several
//! implementations ([`Backend`]) share this interface so that the benchmark
//! can compare them on the real training shapes:
//!
//! - [`Backend::Hand`] (the default): register-blocked SIMD kernels
//!   written here, chosen at run time: with `avx512f` (and
//!   `RSDDPG_NO_AVX512` unset) 6×64 tiles of C in 24 zmm accumulators; else
//!   with `avx2` and `fma` (and `RSDDPG_NO_AVX2` unset) 6×16 tiles in 12 ymm
//!   accumulators; else the portable kernel. Both SIMD kernels use k-blocks
//!   of 128 (`KC`), pack the B panel contiguously when four or more row
//!   tiles reuse it and mask the edges.
//! - [`Backend::Portable`]: plain Rust (what LLVM vectorizes for the compile
//!   target), used for f64 and as the fallback.
//! - [`Backend::MatrixMultiply`], [`Backend::Gemm`], [`Backend::Nalgebra`]:
//!   the `matrixmultiply` 0.3 (its AVX-512 sgemm), `gemm` 0.17 (AVX2+FMA:
//!   its AVX-512 kernels need nightly Rust) and `nalgebra` 0.33 (which hands
//!   products with every dimension > 5 to matrixmultiply) products,
//!   single-threaded, for comparison (`rsddpg bench train --backend all`).
//!   They are compiled only with the trainer's `bench-backends` feature
//!   (the names stay valid config values; [`Backend::is_compiled`] says
//!   whether this build has one, and `Config::validate` refuses one that
//!   is missing).
//!
//! Invariant: every backend is single-threaded and deterministic: the same
//! inputs on the same machine give the same bits (each output element is
//! accumulated over k in a fixed order, whatever the blocking or packing),
//! so runs are reproducible. The `Hand` backend's AVX-512 and AVX2+FMA
//! kernels agree bit for bit: for every element of C each performs the same
//! scalar f32 operations — per k-block of 128, a fused multiply-add chain
//! over p in order starting from zero, then the partial stored into C (the
//! first block of an `=` product) or added to it (`partial + C`) — so a run
//! on an AVX2 machine reproduces one made on an AVX-512 machine (the tests
//! check both against a scalar `f32::mul_add` emulation). The portable
//! kernel (a CPU with neither, `RSDDPG_NO_AVX512` + `RSDDPG_NO_AVX2`, or the
//! `Portable` backend) multiplies and adds separately and may differ from
//! them in the last bits, as may the other backends.

use serde::{Deserialize, Serialize};

/// Which matrix-product implementation the networks use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The AVX-512 kernel of this module (portable fallback without avx512f).
    #[default]
    Hand,
    /// Plain Rust, vectorized by the compiler for the build target.
    Portable,
    /// `matrixmultiply::sgemm` / `dgemm` (AVX2+FMA at best). Serialised
    /// as "matrix-multiply" (as config.json has always written it); the
    /// command-line name "matrixmultiply" is accepted too.
    #[serde(alias = "matrixmultiply")]
    MatrixMultiply,
    /// `gemm::gemm` with `Parallelism::None` (AVX2+FMA on stable Rust).
    Gemm,
    /// `nalgebra` matrix views and `gemm`.
    Nalgebra,
}

impl Backend {
    /// Every backend, compiled in or not (the names `config.json` accepts).
    pub const EVERY: [Backend; 5] = [
        Backend::Hand,
        Backend::Portable,
        Backend::MatrixMultiply,
        Backend::Gemm,
        Backend::Nalgebra,
    ];

    /// The backends compiled into this build, for benchmarks: the
    /// comparison crates need the `bench-backends` feature.
    #[cfg(feature = "bench-backends")]
    pub const ALL: [Backend; 5] = Backend::EVERY;

    /// The backends compiled into this build, for benchmarks: the
    /// comparison crates need the `bench-backends` feature.
    #[cfg(not(feature = "bench-backends"))]
    pub const ALL: [Backend; 2] = [Backend::Hand, Backend::Portable];

    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Hand => "hand",
            Backend::Portable => "portable",
            Backend::MatrixMultiply => "matrixmultiply",
            Backend::Gemm => "gemm",
            Backend::Nalgebra => "nalgebra",
        }
    }

    /// Parses a kebab-case name (any backend, compiled in or not: see
    /// [`Backend::is_compiled`]).
    pub fn from_name(s: &str) -> Option<Backend> {
        Backend::EVERY.into_iter().find(|b| b.name() == s)
    }

    /// Whether this build can run the backend (`matrixmultiply`, `gemm` and
    /// `nalgebra` need the trainer's `bench-backends` feature).
    pub fn is_compiled(self) -> bool {
        Backend::ALL.contains(&self)
    }
}

/// Shape and strides of one product `C (=|+=) A·B`.
#[derive(Debug, Clone, Copy)]
pub struct Gemm {
    /// Rows of A and C.
    pub m: usize,
    /// Columns of B and C.
    pub n: usize,
    /// Columns of A, rows of B.
    pub k: usize,
    /// Row stride of A.
    pub rsa: usize,
    /// Column stride of A.
    pub csa: usize,
    /// Row stride of B (columns contiguous).
    pub ldb: usize,
    /// Row stride of C (columns contiguous).
    pub ldc: usize,
    /// Accumulate into C instead of overwriting it.
    pub acc: bool,
}

impl Gemm {
    /// Panics unless the slices hold every element the product touches
    /// (a programming error: shapes come from the network definition).
    /// Every extent is computed with checked arithmetic and every stride
    /// must fit an `isize`, so no stride that wraps around can pass: the
    /// unsafe kernels rely on this check alone.
    fn check<T>(&self, a: &[T], b: &[T], c: &[T]) {
        let Gemm {
            m,
            n,
            k,
            rsa,
            csa,
            ldb,
            ldc,
            ..
        } = *self;
        if m == 0 || n == 0 {
            return;
        }
        assert!(ldb >= n && ldc >= n, "gemm: leading dims");
        assert!(
            [rsa, csa, ldb, ldc]
                .iter()
                .all(|&s| isize::try_from(s).is_ok()),
            "gemm: stride exceeds isize::MAX"
        );
        if k > 0 {
            // Index of the last element of A: (m−1)·rsa + (k−1)·csa.
            let a_last = (m - 1)
                .checked_mul(rsa)
                .zip((k - 1).checked_mul(csa))
                .and_then(|(x, y)| x.checked_add(y));
            assert!(
                a_last.is_some_and(|i| i < a.len()),
                "gemm: A too short (or its strides overflow)"
            );
            let b_end = (k - 1).checked_mul(ldb).and_then(|x| x.checked_add(n));
            assert!(
                b_end.is_some_and(|e| e <= b.len()),
                "gemm: B too short (or ldb overflows)"
            );
        }
        let c_end = (m - 1).checked_mul(ldc).and_then(|x| x.checked_add(n));
        assert!(
            c_end.is_some_and(|e| e <= c.len()),
            "gemm: C too short (or ldc overflows)"
        );
    }
}

/// Number types the networks run in: f32 for training, f64 for the
/// finite-difference reference in tests.
pub trait Scalar:
    Copy
    + Default
    + PartialOrd
    + std::fmt::Debug
    + std::fmt::Display
    + Send
    + Sync
    + 'static
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::AddAssign
    + std::ops::SubAssign
    + std::ops::MulAssign
{
    /// 0
    const ZERO: Self;
    /// 1
    const ONE: Self;
    /// Rounds an f64.
    fn from_f64(x: f64) -> Self;
    /// Widens to f64.
    fn to_f64(self) -> f64;
    /// tanh
    fn tanh(self) -> Self;
    /// sqrt
    fn sqrt(self) -> Self;
    /// max
    fn max(self, other: Self) -> Self;
    /// Is finite?
    fn is_finite(self) -> bool;
    /// `C (=|+=) A·B` with the given backend.
    fn gemm(backend: Backend, g: &Gemm, a: &[Self], b: &[Self], c: &mut [Self]);
}

impl Scalar for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn tanh(self) -> Self {
        f32::tanh(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        f32::max(self, other)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    fn gemm(backend: Backend, g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
        if checked_trivial(g, a, b, c) {
            return;
        }
        match backend {
            Backend::Hand => {
                #[cfg(target_arch = "x86_64")]
                if has_avx512() {
                    // SAFETY: avx512f is present (checked above) and
                    // `check` proved every index the kernel touches in bounds.
                    unsafe { avx512::gemm(g, a, b, c) };
                    return;
                }
                #[cfg(target_arch = "x86_64")]
                if has_avx2_fma() {
                    // SAFETY: avx2 and fma are present (checked above) and
                    // `check` proved every index the kernel touches in bounds.
                    unsafe { avx2::gemm(g, a, b, c) };
                    return;
                }
                portable(g, a, b, c);
            }
            Backend::Portable => portable(g, a, b, c),
            #[cfg(feature = "bench-backends")]
            Backend::MatrixMultiply => {
                let beta = if g.acc { 1.0 } else { 0.0 };
                // SAFETY: strides and extents were checked by `check`.
                unsafe {
                    matrixmultiply::sgemm(
                        g.m,
                        g.k,
                        g.n,
                        1.0,
                        a.as_ptr(),
                        g.rsa as isize,
                        g.csa as isize,
                        b.as_ptr(),
                        g.ldb as isize,
                        1,
                        beta,
                        c.as_mut_ptr(),
                        g.ldc as isize,
                        1,
                    )
                }
            }
            #[cfg(feature = "bench-backends")]
            Backend::Gemm => {
                // SAFETY: strides and extents were checked by `check`.
                unsafe {
                    gemm::gemm(
                        g.m,
                        g.n,
                        g.k,
                        c.as_mut_ptr(),
                        1,
                        g.ldc as isize,
                        g.acc,
                        a.as_ptr(),
                        g.csa as isize,
                        g.rsa as isize,
                        b.as_ptr(),
                        1,
                        g.ldb as isize,
                        if g.acc { 1.0 } else { 0.0 },
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::None,
                    )
                }
            }
            #[cfg(feature = "bench-backends")]
            Backend::Nalgebra => nalgebra_gemm(g, a, b, c),
            #[cfg(not(feature = "bench-backends"))]
            Backend::MatrixMultiply | Backend::Gemm | Backend::Nalgebra => panic!(
                "gemm: backend {:?} is not compiled in (trainer feature `bench-backends`; \
                 Config::validate refuses it)",
                backend.name()
            ),
        }
    }
}

impl Scalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline]
    fn from_f64(x: f64) -> Self {
        x
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    fn gemm(_backend: Backend, g: &Gemm, a: &[f64], b: &[f64], c: &mut [f64]) {
        if checked_trivial(g, a, b, c) {
            return;
        }
        portable(g, a, b, c);
    }
}

/// Checks the operand shapes and handles the products with nothing to
/// multiply (m, n or k = 0: C is left alone, or zeroed when not
/// accumulating). Returns true when `c` is final.
fn checked_trivial<T: Scalar>(g: &Gemm, a: &[T], b: &[T], c: &mut [T]) -> bool {
    g.check(a, b, c);
    if g.m == 0 || g.n == 0 {
        return true;
    }
    if g.k == 0 {
        if !g.acc {
            zero_c(g, c);
        }
        return true;
    }
    false
}

fn zero_c<T: Scalar>(g: &Gemm, c: &mut [T]) {
    for i in 0..g.m {
        c[i * g.ldc..i * g.ldc + g.n].fill(T::ZERO);
    }
}

/// Defines `pub fn $name` that runs the (`#[inline(always)]`) generic body
/// `$imp` compiled with AVX-512 enabled when the CPU has it, else as built.
/// The elementwise passes (Adam, Polyak, activations, transposes) are plain
/// IEEE arithmetic without fused multiply-adds, so both versions give the
/// same bits; the wider registers only make them faster.
macro_rules! multiversion {
    ($(#[$meta:meta])* $name:ident => $imp:ident <$T:ident> ( $($a:ident : $t:ty),* ) $(-> $r:ty)?) => {
        $(#[$meta])*
        pub fn $name<$T: $crate::kernel::Scalar>($($a: $t),*) $(-> $r)? {
            #[cfg(target_arch = "x86_64")]
            if $crate::kernel::has_avx512() {
                #[target_feature(enable = "avx512f")]
                unsafe fn fast<$T: $crate::kernel::Scalar>($($a: $t),*) $(-> $r)? {
                    $imp($($a),*)
                }
                // SAFETY: the CPU has avx512f (checked just above).
                return unsafe { fast($($a),*) };
            }
            $imp($($a),*)
        }
    };
}
pub(crate) use multiversion;

/// Whether the running CPU has AVX-512F (cached after the first call).
#[cfg(target_arch = "x86_64")]
pub fn has_avx512() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        std::env::var_os("RSDDPG_NO_AVX512").is_none() && is_x86_feature_detected!("avx512f")
    })
}

/// Whether the running CPU has AVX-512F (never, off x86-64).
#[cfg(not(target_arch = "x86_64"))]
pub fn has_avx512() -> bool {
    false
}

/// Whether the running CPU has AVX2 and FMA and `RSDDPG_NO_AVX2` is unset
/// (cached after the first call). The `Hand` backend uses its AVX2 kernel
/// only without AVX-512 (or with `RSDDPG_NO_AVX512` set); setting both
/// variables forces the portable kernel.
#[cfg(target_arch = "x86_64")]
pub fn has_avx2_fma() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        std::env::var_os("RSDDPG_NO_AVX2").is_none()
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
    })
}

/// Whether the running CPU has AVX2 and FMA (never, off x86-64).
#[cfg(not(target_arch = "x86_64"))]
pub fn has_avx2_fma() -> bool {
    false
}

/// The kernel the `Hand` backend runs on this machine, for reports.
pub fn hand_kernel_name() -> &'static str {
    if has_avx512() {
        "avx512f 6x64"
    } else if has_avx2_fma() {
        "avx2+fma 6x16"
    } else {
        "portable"
    }
}

/// Plain-Rust product: rows of C in blocks of 4, columns in 16-wide chunks,
/// accumulating over k in order (deterministic, vectorizable).
fn portable<T: Scalar>(g: &Gemm, a: &[T], b: &[T], c: &mut [T]) {
    const NC: usize = 64;
    let mut acc = [[T::ZERO; NC]; 4];
    let mut j0 = 0;
    while j0 < g.n {
        let nc = NC.min(g.n - j0);
        let mut i0 = 0;
        while i0 < g.m {
            let mr = 4.min(g.m - i0);
            for row in acc.iter_mut().take(mr) {
                row[..nc].fill(T::ZERO);
            }
            for p in 0..g.k {
                let brow = &b[p * g.ldb + j0..p * g.ldb + j0 + nc];
                for (r, row) in acc.iter_mut().take(mr).enumerate() {
                    let av = a[(i0 + r) * g.rsa + p * g.csa];
                    for (x, &bv) in row[..nc].iter_mut().zip(brow) {
                        *x += av * bv;
                    }
                }
            }
            for (r, row) in acc.iter().take(mr).enumerate() {
                let crow = &mut c[(i0 + r) * g.ldc + j0..(i0 + r) * g.ldc + j0 + nc];
                if g.acc {
                    for (y, &x) in crow.iter_mut().zip(&row[..nc]) {
                        *y += x;
                    }
                } else {
                    crow.copy_from_slice(&row[..nc]);
                }
            }
            i0 += mr;
        }
        j0 += nc;
    }
}

/// nalgebra is column-major: C = A·B is computed as Cᵀ = Bᵀ·Aᵀ, where the
/// row-major B and C are contiguous column-major views. (With C itself as a
/// strided view, nalgebra 0.33.3's small-matrix `gemv` path — taken when a
/// dimension is ≤ 5, as for the 1- and 3-wide output layers — indexes past
/// the view and corrupts memory.) For dimensions > 5 nalgebra delegates to
/// `matrixmultiply`.
#[cfg(feature = "bench-backends")]
fn nalgebra_gemm(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
    use nalgebra::{Dyn, MatrixView, MatrixViewMut};
    let a_len = (g.m - 1) * g.rsa + (g.k - 1) * g.csa + 1;
    let b_len = (g.k - 1) * g.ldb + g.n;
    let c_len = (g.m - 1) * g.ldc + g.n;
    // Aᵀ: k×m, element (p, i) = a[i·rsa + p·csa].
    let at = MatrixView::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        &a[..a_len],
        Dyn(g.k),
        Dyn(g.m),
        Dyn(g.csa),
        Dyn(g.rsa),
    );
    // Bᵀ: n×k, element (j, p) = b[p·ldb + j].
    let bt = MatrixView::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        &b[..b_len],
        Dyn(g.n),
        Dyn(g.k),
        Dyn(1),
        Dyn(g.ldb),
    );
    let mut ct = MatrixViewMut::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        &mut c[..c_len],
        Dyn(g.n),
        Dyn(g.m),
        Dyn(1),
        Dyn(g.ldc),
    );
    ct.gemm(1.0, &bt, &at, if g.acc { 1.0 } else { 0.0 });
}

/// The k-block of the SIMD kernels: each output element is accumulated
/// over k in blocks of KC, each block's fused multiply-add chain starting
/// from zero and its partial then stored into C (the first block of an `=`
/// product) or added to it. Both the AVX-512 and the AVX2 kernel block k
/// this way, which is what makes them agree bit for bit; a KC×64 panel of B
/// (32 KiB) stays in L1 while the AVX-512 row tiles sweep over it.
#[cfg(target_arch = "x86_64")]
const KC: usize = 128;

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! The AVX-512 register-blocked kernel: MR rows × NV·16 columns of C in
    //! zmm accumulators, one broadcast of A and NV loads of B per k.
    use super::Gemm;
    use std::arch::x86_64::*;

    use super::KC;

    /// # Safety
    /// The CPU supports avx512f and `g.check(a, b, c)` passed.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn gemm(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
        // 6×64 tiles: 24 zmm accumulators, 4 loads of B and 6 broadcasts of
        // A per 24 FMAs. (8×48 and 12×32 measured the same within noise on
        // the training shapes; 4×96 and 3×128 were slower.)
        // SAFETY: forwarded contract.
        unsafe { gemm_t::<6, 4>(g, a, b, c, KC) }
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn gemm_t<const MR: usize, const NVM: usize>(
        g: &Gemm,
        a: &[f32],
        b: &[f32],
        c: &mut [f32],
        kcmax: usize,
    ) {
        const { assert!(NVM <= 4, "tiles of at most 4 vectors (see the match below)") };
        assert!(kcmax <= KC, "k-block larger than the packing buffer");
        let (ap, bp, cp) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        // The B panel (kc × 16·nv) is copied into a contiguous, zero-padded
        // buffer when four or more row tiles reuse it: strided panel rows (512 B
        // apart for a batch of 128) only use half of L1's sets and thrash.
        let mut panel = std::mem::MaybeUninit::<Panel>::uninit();
        let pp = panel.as_mut_ptr().cast::<f32>();
        let pack = g.m >= 4 * MR;
        let mut j0 = 0;
        while j0 < g.n {
            let rem = g.n - j0;
            let nv = rem.div_ceil(16).min(NVM);
            let ncols = rem.min(16 * NVM);
            let w = 16 * nv;
            let mut p0 = 0;
            while p0 < g.k {
                let kc = kcmax.min(g.k - p0);
                let acc = g.acc || p0 > 0;
                let (bt, ldb, padded) = if pack {
                    for p in 0..kc {
                        // SAFETY: row p0+p of B, columns j0..j0+ncols, is in
                        // bounds (checked); the panel holds KC·64 ≥ kc·w values.
                        unsafe {
                            std::ptr::copy_nonoverlapping(
                                bp.add((p0 + p) * g.ldb + j0),
                                pp.add(p * w),
                                ncols,
                            );
                            std::ptr::write_bytes(pp.add(p * w + ncols), 0, w - ncols);
                        }
                    }
                    (pp.cast_const(), w, true)
                } else {
                    // SAFETY: row p0 of B exists (p0 < k).
                    (unsafe { bp.add(p0 * g.ldb + j0) }, g.ldb, false)
                };
                let mut i0 = 0;
                while i0 < g.m {
                    let mr = MR.min(g.m - i0);
                    // SAFETY: the tile reads A rows i0..i0+mr, columns
                    // p0..p0+kc, B panel rows 0..kc (columns 0..ncols, or the
                    // padded width when packed), and writes rows i0..i0+mr,
                    // columns j0..j0+ncols of C: all checked in bounds.
                    unsafe {
                        let at = ap.add(i0 * g.rsa + p0 * g.csa);
                        let ct = cp.add(i0 * g.ldc + j0);
                        let t = Tile {
                            kc,
                            a: at,
                            rsa: g.rsa,
                            csa: g.csa,
                            b: bt,
                            ldb,
                            c: ct,
                            ldc: g.ldc,
                            mr,
                            ncols,
                            acc,
                            padded,
                        };
                        match nv {
                            4 => tile::<MR, 4>(&t),
                            3 => tile::<MR, 3>(&t),
                            2 => tile::<MR, 2>(&t),
                            _ => tile::<MR, 1>(&t),
                        }
                    }
                    i0 += mr;
                }
                p0 += kc;
            }
            j0 += ncols;
        }
    }

    /// The packing buffer of one B panel (KC rows of up to 64 values).
    #[repr(C, align(64))]
    struct Panel([f32; KC * 64]);

    /// Arguments of one tile.
    struct Tile {
        kc: usize,
        a: *const f32,
        rsa: usize,
        csa: usize,
        b: *const f32,
        ldb: usize,
        c: *mut f32,
        ldc: usize,
        mr: usize,
        ncols: usize,
        acc: bool,
        /// B rows hold NV·16 readable values (zero past `ncols`).
        padded: bool,
    }

    #[inline(always)]
    fn mask(ncols: usize, v: usize) -> __mmask16 {
        let lo = v * 16;
        if ncols >= lo + 16 {
            0xffff
        } else if ncols <= lo {
            0
        } else {
            ((1u32 << (ncols - lo)) - 1) as __mmask16
        }
    }

    /// One MR×(NV·16) tile of C over kc steps of k. Rows past `mr` repeat
    /// the last valid row of A (never stored), so A is never read out of
    /// bounds; columns past `ncols` are masked (or zero padding when the
    /// panel is packed).
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn tile<const MR: usize, const NV: usize>(t: &Tile) {
        let mut m = [0 as __mmask16; NV];
        for (v, mv) in m.iter_mut().enumerate() {
            *mv = mask(t.ncols, v);
        }
        let mut rows = [t.a; MR];
        for (r, row) in rows.iter_mut().enumerate() {
            // SAFETY: row min(r, mr-1) of the tile exists.
            *row = unsafe { t.a.add(r.min(t.mr - 1) * t.rsa) };
        }
        let mut cr = [[_mm512_setzero_ps(); NV]; MR];
        let full = t.padded || t.ncols >= NV * 16;
        for p in 0..t.kc {
            // SAFETY: row p of the B panel, masked to the valid columns
            // unless the row is padded to NV·16 readable values.
            let bv: [__m512; NV] = unsafe {
                let brow = t.b.add(p * t.ldb);
                let mut bv = [_mm512_setzero_ps(); NV];
                for v in 0..NV {
                    bv[v] = if full {
                        _mm512_loadu_ps(brow.add(16 * v))
                    } else {
                        _mm512_maskz_loadu_ps(m[v], brow.add(16 * v))
                    };
                }
                bv
            };
            for r in 0..MR {
                // SAFETY: element (r', p) of A for a valid row r'.
                let av = unsafe { _mm512_set1_ps(*rows[r].add(p * t.csa)) };
                for v in 0..NV {
                    cr[r][v] = _mm512_fmadd_ps(av, bv[v], cr[r][v]);
                }
            }
        }
        for (r, crow) in cr.iter().enumerate().take(t.mr) {
            // SAFETY: row r < mr of the C tile, masked to the valid columns.
            unsafe {
                let cp = t.c.add(r * t.ldc);
                for v in 0..NV {
                    let mut x = crow[v];
                    if t.acc {
                        x = _mm512_add_ps(x, _mm512_maskz_loadu_ps(m[v], cp.add(16 * v)));
                    }
                    _mm512_mask_storeu_ps(cp.add(16 * v), m[v], x);
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! The AVX2+FMA register-blocked kernel: MR rows × NV·8 columns of C in
    //! ymm accumulators. Each lane performs the AVX-512 kernel's arithmetic
    //! exactly (the same k-blocks of [`KC`], a `vfmadd` chain from zero over
    //! p in order, then the block's partial stored into C or added to it),
    //! so the two kernels give the same bits whatever their register width.
    use super::{Gemm, KC};
    use std::arch::x86_64::*;

    /// Columns per tile (NV ≤ 2 vectors of 8).
    const NR: usize = 16;

    /// # Safety
    /// The CPU supports avx2 and fma, and `g.check(a, b, c)` passed.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn gemm(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
        // 6×16 tiles: 12 ymm accumulators, 2 loads of B and 6 broadcasts of
        // A per 12 FMAs, 15 of the 16 ymm registers.
        // SAFETY: forwarded contract.
        unsafe { gemm_t::<6>(g, a, b, c) }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn gemm_t<const MR: usize>(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
        let (ap, bp, cp) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        // The B panel (kc × 8·nv) is copied into a contiguous, zero-padded
        // buffer when four or more row tiles reuse it (as in the AVX-512
        // kernel; packing moves values, it changes no arithmetic).
        let mut panel = std::mem::MaybeUninit::<Panel>::uninit();
        let pp = panel.as_mut_ptr().cast::<f32>();
        let pack = g.m >= 4 * MR;
        let mut j0 = 0;
        while j0 < g.n {
            let rem = g.n - j0;
            let nv = rem.div_ceil(8).min(NR / 8);
            let ncols = rem.min(NR);
            let w = 8 * nv;
            let mut p0 = 0;
            while p0 < g.k {
                let kc = KC.min(g.k - p0);
                let acc = g.acc || p0 > 0;
                let (bt, ldb, padded) = if pack {
                    for p in 0..kc {
                        // SAFETY: row p0+p of B, columns j0..j0+ncols, is in
                        // bounds (checked); the panel holds KC·NR ≥ kc·w values.
                        unsafe {
                            std::ptr::copy_nonoverlapping(
                                bp.add((p0 + p) * g.ldb + j0),
                                pp.add(p * w),
                                ncols,
                            );
                            std::ptr::write_bytes(pp.add(p * w + ncols), 0, w - ncols);
                        }
                    }
                    (pp.cast_const(), w, true)
                } else {
                    // SAFETY: row p0 of B exists (p0 < k).
                    (unsafe { bp.add(p0 * g.ldb + j0) }, g.ldb, false)
                };
                let mut i0 = 0;
                while i0 < g.m {
                    let mr = MR.min(g.m - i0);
                    // SAFETY: the tile reads A rows i0..i0+mr, columns
                    // p0..p0+kc, B panel rows 0..kc (columns 0..ncols, or the
                    // padded width when packed), and writes rows i0..i0+mr,
                    // columns j0..j0+ncols of C: all checked in bounds.
                    unsafe {
                        let t = Tile {
                            kc,
                            a: ap.add(i0 * g.rsa + p0 * g.csa),
                            rsa: g.rsa,
                            csa: g.csa,
                            b: bt,
                            ldb,
                            c: cp.add(i0 * g.ldc + j0),
                            ldc: g.ldc,
                            mr,
                            ncols,
                            acc,
                            padded,
                        };
                        if nv == 2 {
                            tile::<MR, 2>(&t);
                        } else {
                            tile::<MR, 1>(&t);
                        }
                    }
                    i0 += mr;
                }
                p0 += kc;
            }
            j0 += ncols;
        }
    }

    /// The packing buffer of one B panel (KC rows of up to NR values).
    #[repr(C, align(64))]
    struct Panel([f32; KC * NR]);

    /// Arguments of one tile.
    struct Tile {
        kc: usize,
        a: *const f32,
        rsa: usize,
        csa: usize,
        b: *const f32,
        ldb: usize,
        c: *mut f32,
        ldc: usize,
        mr: usize,
        ncols: usize,
        acc: bool,
        /// B rows hold NV·8 readable values (zero past `ncols`).
        padded: bool,
    }

    /// Eight −1s then eight 0s: the lane mask of the first `n ≤ 8` lanes
    /// is the 8 values from index 8 − n.
    static MASK_SRC: [i32; 16] = [-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0];

    /// The lane mask of vector `v` for a tile row of `ncols` valid columns.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn mask(ncols: usize, v: usize) -> __m256i {
        let n = ncols.saturating_sub(8 * v).min(8);
        // SAFETY: 8 − n ∈ 0..=8, so the 8 values read lie in MASK_SRC.
        unsafe { _mm256_loadu_si256(MASK_SRC.as_ptr().add(8 - n).cast()) }
    }

    /// One MR×(NV·8) tile of C over kc steps of k. Rows past `mr` repeat
    /// the last valid row of A (never stored), so A is never read out of
    /// bounds; columns past `ncols` are masked (or zero padding when the
    /// panel is packed).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn tile<const MR: usize, const NV: usize>(t: &Tile) {
        let mut m = [_mm256_setzero_si256(); NV];
        for (v, mv) in m.iter_mut().enumerate() {
            *mv = mask(t.ncols, v);
        }
        let mut rows = [t.a; MR];
        for (r, row) in rows.iter_mut().enumerate() {
            // SAFETY: row min(r, mr-1) of the tile exists.
            *row = unsafe { t.a.add(r.min(t.mr - 1) * t.rsa) };
        }
        let mut cr = [[_mm256_setzero_ps(); NV]; MR];
        let full = t.padded || t.ncols >= NV * 8;
        for p in 0..t.kc {
            // SAFETY: row p of the B panel, masked to the valid columns
            // unless the row is padded to NV·8 readable values.
            let bv: [__m256; NV] = unsafe {
                let brow = t.b.add(p * t.ldb);
                let mut bv = [_mm256_setzero_ps(); NV];
                for v in 0..NV {
                    bv[v] = if full {
                        _mm256_loadu_ps(brow.add(8 * v))
                    } else {
                        _mm256_maskload_ps(brow.add(8 * v), m[v])
                    };
                }
                bv
            };
            for r in 0..MR {
                // SAFETY: element (r', p) of A for a valid row r'.
                let av = unsafe { _mm256_set1_ps(*rows[r].add(p * t.csa)) };
                for v in 0..NV {
                    cr[r][v] = _mm256_fmadd_ps(av, bv[v], cr[r][v]);
                }
            }
        }
        let cfull = t.ncols >= NV * 8;
        for (r, crow) in cr.iter().enumerate().take(t.mr) {
            // SAFETY: row r < mr of the C tile: NV·8 columns when `cfull`,
            // else masked to the valid columns.
            unsafe {
                let cp = t.c.add(r * t.ldc);
                for v in 0..NV {
                    let mut x = crow[v];
                    if cfull {
                        if t.acc {
                            x = _mm256_add_ps(x, _mm256_loadu_ps(cp.add(8 * v)));
                        }
                        _mm256_storeu_ps(cp.add(8 * v), x);
                    } else {
                        if t.acc {
                            x = _mm256_add_ps(x, _mm256_maskload_ps(cp.add(8 * v), m[v]));
                        }
                        _mm256_maskstore_ps(cp.add(8 * v), m[v], x);
                    }
                }
            }
        }
    }
}

multiversion!(
    /// `dst` (cols×rows, row-major) = transpose of `src` (rows×cols, row-major).
    transpose => transpose_impl<T>(src: &[T], rows: usize, cols: usize, dst: &mut [T])
);

#[inline(always)]
fn transpose_impl<T: Scalar>(src: &[T], rows: usize, cols: usize, dst: &mut [T]) {
    assert!(
        src.len() >= rows * cols && dst.len() >= rows * cols,
        "transpose: sizes"
    );
    const BLK: usize = 16;
    let mut r0 = 0;
    while r0 < rows {
        let r1 = (r0 + BLK).min(rows);
        let mut c0 = 0;
        while c0 < cols {
            let c1 = (c0 + BLK).min(cols);
            for r in r0..r1 {
                for cc in c0..c1 {
                    dst[cc * rows + r] = src[r * cols + cc];
                }
            }
            c0 = c1;
        }
        r0 = r1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn naive(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f64]) {
        for i in 0..g.m {
            for j in 0..g.n {
                let mut s = 0.0f64;
                for p in 0..g.k {
                    s += f64::from(a[i * g.rsa + p * g.csa]) * f64::from(b[p * g.ldb + j]);
                }
                c[i * g.ldc + j] += s;
            }
        }
    }

    #[test]
    fn every_backend_matches_the_naive_product() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for &(m, n, k, trans) in &[
            (13usize, 37usize, 9usize, false),
            (256, 128, 9, false),
            (7, 130, 300, true),
            (1, 5, 3, false),
            (20, 16, 129, true),
            (6, 64, 1, false),
            (30, 70, 200, true),
            (25, 33, 130, false),
        ] {
            let (rsa, csa) = if trans { (1, m) } else { (k, 1) };
            let a: Vec<f32> = (0..m * k).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let b: Vec<f32> = (0..k * (n + 3)).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let c0: Vec<f32> = (0..m * (n + 2)).map(|_| rng.gen_range(-1.0..1.0)).collect();
            for acc in [false, true] {
                let g = Gemm {
                    m,
                    n,
                    k,
                    rsa,
                    csa,
                    ldb: n + 3,
                    ldc: n + 2,
                    acc,
                };
                let mut want: Vec<f64> = c0
                    .iter()
                    .map(|&x| if acc { f64::from(x) } else { 0.0 })
                    .collect();
                naive(&g, &a, &b, &mut want);
                for be in Backend::ALL {
                    let mut c = c0.clone();
                    f32::gemm(be, &g, &a, &b, &mut c);
                    for i in 0..m {
                        for j in 0..n + 2 {
                            let idx = i * (n + 2) + j;
                            if j < n {
                                assert!(
                                    (f64::from(c[idx]) - want[idx]).abs()
                                        < 1e-4 * (k as f64).sqrt(),
                                    "{be:?} {m}x{n}x{k} acc={acc} at ({i},{j}): {} vs {}",
                                    c[idx],
                                    want[idx]
                                );
                            } else {
                                assert_eq!(c[idx], c0[idx], "{be:?} wrote past n");
                            }
                        }
                    }
                }
            }
        }
    }

    /// The per-element arithmetic of the SIMD kernels, one element at a
    /// time: per k-block of `KC`, an `f32::mul_add` chain over p in order
    /// from zero, then the partial stored into C (first block of `=`) or
    /// added to it as `partial + C`.
    fn fma_reference(g: &Gemm, a: &[f32], b: &[f32], c: &mut [f32]) {
        for i in 0..g.m {
            for j in 0..g.n {
                let cij = &mut c[i * g.ldc + j];
                let mut p0 = 0;
                while p0 < g.k {
                    let p1 = (p0 + KC).min(g.k);
                    let mut s = 0.0f32;
                    for p in p0..p1 {
                        s = a[i * g.rsa + p * g.csa].mul_add(b[p * g.ldb + j], s);
                    }
                    *cij = if g.acc || p0 > 0 { s + *cij } else { s };
                    p0 = p1;
                }
            }
        }
    }

    /// The SIMD kernels this CPU has (whatever the `RSDDPG_NO_*` variables
    /// say), by name.
    #[allow(clippy::type_complexity)]
    fn simd_kernels() -> Vec<(&'static str, fn(&Gemm, &[f32], &[f32], &mut [f32]))> {
        let mut ks: Vec<(&'static str, fn(&Gemm, &[f32], &[f32], &mut [f32]))> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx512f") {
                ks.push(("avx512f", |g, a, b, c| {
                    g.check(a, b, c);
                    // SAFETY: avx512f is present (detected above) and
                    // `check` passed.
                    unsafe { avx512::gemm(g, a, b, c) }
                }));
            }
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                ks.push(("avx2+fma", |g, a, b, c| {
                    g.check(a, b, c);
                    // SAFETY: avx2 and fma are present (detected above) and
                    // `check` passed.
                    unsafe { avx2::gemm(g, a, b, c) }
                }));
            }
        }
        ks
    }

    /// Both SIMD kernels of the `Hand` backend perform exactly the scalar
    /// arithmetic of [`fma_reference`], so an AVX2 machine gives the bits
    /// of an AVX-512 one: edges, k across several blocks, strided and
    /// transposed A, B panels packed or not, `=` and `+=`.
    #[test]
    fn simd_kernels_equal_the_fma_reference_bit_for_bit() {
        let kernels = simd_kernels();
        let names: Vec<&str> = kernels.iter().map(|k| k.0).collect();
        println!(
            "SIMD kernels on this CPU: {names:?} (hand backend runs {})",
            hand_kernel_name()
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut shapes = vec![
            (128usize, 64usize, 64usize),
            (64, 128, 64),
            (64, 64, 128),
            (128, 1, 64),
            (3, 128, 64),
            (128, 64, 15),
        ];
        for m in [1usize, 5, 6, 7, 23, 24, 31] {
            for n in [1usize, 3, 8, 9, 16, 17, 40, 65, 70] {
                for k in [1usize, 9, 127, 128, 129, 257, 300] {
                    if (m * 7 + n * 3 + k) % 3 == 0 || k == 300 || n == 65 {
                        shapes.push((m, n, k));
                    }
                }
            }
        }
        let mut cases = 0;
        let mut portable_differs = 0;
        for &(m, n, k) in &shapes {
            for layout in 0..3 {
                // Row-major A, transposed A (Wᵀ in place), both strided.
                let (rsa, csa, alen) = match layout {
                    0 => (k, 1, m * k),
                    1 => (1, m, m * k),
                    _ => (2 * k + 1, 3, (m - 1) * (2 * k + 1) + 3 * (k - 1) + 1),
                };
                let a: Vec<f32> = (0..alen).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let (ldb, ldc) = (n + layout, n + 2 * layout);
                let b: Vec<f32> = (0..k * ldb).map(|_| rng.gen_range(-1.0..1.0)).collect();
                let c0: Vec<f32> = (0..m * ldc).map(|_| rng.gen_range(-4.0..4.0)).collect();
                for acc in [false, true] {
                    let g = Gemm {
                        m,
                        n,
                        k,
                        rsa,
                        csa,
                        ldb,
                        ldc,
                        acc,
                    };
                    let mut want = c0.clone();
                    fma_reference(&g, &a, &b, &mut want);
                    for (name, kernel) in &kernels {
                        let mut got = c0.clone();
                        kernel(&g, &a, &b, &mut got);
                        for (idx, (x, y)) in got.iter().zip(&want).enumerate() {
                            assert_eq!(
                                x.to_bits(),
                                y.to_bits(),
                                "{name} {m}x{n}x{k} layout {layout} acc={acc} at ({}, {}): \
                                 {x} vs {y}",
                                idx / ldc,
                                idx % ldc
                            );
                        }
                    }
                    let mut port = c0.clone();
                    f32::gemm(Backend::Portable, &g, &a, &b, &mut port);
                    portable_differs += usize::from(port != want);
                    cases += 1;
                }
            }
        }
        // The comparison can tell fused from separate multiply-adds.
        assert!(
            portable_differs > 0,
            "the reference equals the portable kernel"
        );
        println!(
            "{cases} products, bit-identical on {names:?}; the portable kernel differs on \
             {portable_differs}"
        );
    }

    /// Strides whose extent `(m−1)·rsa + (k−1)·csa` wraps around `usize`
    /// used to pass the bounds check and let the unsafe kernels read far
    /// outside A.
    #[test]
    fn wrapping_strides_are_refused() {
        let a = [1.0f32; 4];
        let b = [1.0f32; 4];
        let half = 1usize << (usize::BITS - 1);
        let cases = [
            // 2·2^63 wraps to 0.
            Gemm {
                m: 3,
                n: 1,
                k: 1,
                rsa: half,
                csa: 1,
                ldb: 1,
                ldc: 1,
                acc: false,
            },
            // (m−1)·rsa + (k−1)·csa wraps in the addition.
            Gemm {
                m: 2,
                n: 1,
                k: 2,
                rsa: usize::MAX,
                csa: 2,
                ldb: 1,
                ldc: 1,
                acc: false,
            },
            // B: (k−1)·ldb + n wraps.
            Gemm {
                m: 1,
                n: 1,
                k: 2,
                rsa: 1,
                csa: 1,
                ldb: usize::MAX,
                ldc: 1,
                acc: false,
            },
            // C: (m−1)·ldc wraps.
            Gemm {
                m: 3,
                n: 1,
                k: 1,
                rsa: 1,
                csa: 1,
                ldb: 1,
                ldc: half,
                acc: false,
            },
            // A stride unused (m = 1) but not an isize: the library
            // backends take strides as isize.
            Gemm {
                m: 1,
                n: 1,
                k: 1,
                rsa: usize::MAX,
                csa: 1,
                ldb: 1,
                ldc: 1,
                acc: false,
            },
        ];
        for g in cases {
            for be in Backend::ALL {
                let r = std::panic::catch_unwind(|| {
                    let mut c = [0.0f32; 4];
                    f32::gemm(be, &g, &a, &b, &mut c);
                });
                let msg = r.expect_err(&format!("{be:?} accepted {g:?}"));
                let msg = msg
                    .downcast_ref::<&str>()
                    .copied()
                    .map(str::to_owned)
                    .or_else(|| msg.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                assert!(msg.starts_with("gemm: "), "{be:?} {g:?}: {msg}");
            }
            let r = std::panic::catch_unwind(|| {
                let mut c = [0.0f64; 4];
                f64::gemm(Backend::Portable, &g, &[1.0; 4], &[1.0; 4], &mut c);
            });
            assert!(r.is_err(), "f64 accepted {g:?}");
        }
    }

    #[test]
    fn exact_extents_are_accepted() {
        // The last element of every operand is the last element of its slice.
        let (m, n, k) = (3, 2, 4);
        let a = vec![1.0f32; (m - 1) * 5 + (k - 1) + 1];
        let b = vec![1.0f32; (k - 1) * 3 + n];
        let mut c = vec![0.0f32; (m - 1) * 2 + n];
        let g = Gemm {
            m,
            n,
            k,
            rsa: 5,
            csa: 1,
            ldb: 3,
            ldc: 2,
            acc: false,
        };
        for be in Backend::ALL {
            f32::gemm(be, &g, &a, &b, &mut c);
            assert!(c.iter().all(|&x| x == k as f32), "{be:?}: {c:?}");
        }
    }

    #[test]
    fn backend_names_are_stable() {
        let names: Vec<&str> = Backend::EVERY.iter().map(|b| b.name()).collect();
        assert_eq!(
            names,
            ["hand", "portable", "matrixmultiply", "gemm", "nalgebra"]
        );
        // config.json's names (serde kebab-case): stable, whatever `name` says.
        let serialised: Vec<String> = Backend::EVERY
            .iter()
            .map(|b| {
                serde_json::to_value(b)
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_owned()
            })
            .collect();
        assert_eq!(
            serialised,
            ["hand", "portable", "matrix-multiply", "gemm", "nalgebra"]
        );
        for b in Backend::EVERY {
            assert_eq!(Backend::from_name(b.name()), Some(b));
            let back: Backend = serde_json::from_value(b.name().into()).unwrap();
            assert_eq!(back, b, "the command-line name parses as a config value");
        }
    }

    #[cfg(not(feature = "bench-backends"))]
    #[test]
    fn a_backend_not_compiled_in_is_a_config_error() {
        for b in [Backend::MatrixMultiply, Backend::Gemm, Backend::Nalgebra] {
            assert!(!b.is_compiled());
            let cfg = crate::Config {
                backend: b,
                ..crate::Config::default()
            };
            let err = cfg.validate().unwrap_err().to_string();
            assert!(
                err.contains(b.name()) && err.contains("bench-backends"),
                "{err}"
            );
        }
        assert!(Backend::Hand.is_compiled() && Backend::Portable.is_compiled());
    }

    #[test]
    fn transpose_round_trips() {
        let src: Vec<f64> = (0..35).map(f64::from).collect();
        let mut t = vec![0.0; 35];
        let mut back = vec![0.0; 35];
        transpose(&src, 5, 7, &mut t);
        assert_eq!(t[5 + 2], src[2 * 7 + 1]);
        transpose(&t, 7, 5, &mut back);
        assert_eq!(src, back);
    }
}
