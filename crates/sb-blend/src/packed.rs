//! A dense layer for x86-64 CPUs with AVX-512: y = act(X·Wᵀ + b) with the weights packed once, at
//! load time, into 32-column panels, and bias and ELU fused into the kernel's epilogue.
//!
//! Why not a general GEMM: a frozen policy's weights never change, so the packing a general GEMM
//! redoes on every call (matrixmultiply packs both operands) can be done once; the bias and the
//! activation, which would otherwise be two more passes over the output, are applied while the
//! tile is still in registers; and AVX-512 doubles the width of matrixmultiply's AVX2 kernels
//! (torch's MKL uses AVX-512 on this class of CPU, which is what made it faster at batch 1024).
//!
//! The kernel computes a tile of up to `MR` = 12 rows × 32 columns: 24 accumulator registers,
//! two weight vectors and one broadcast input per step of k, out of the 32 zmm registers.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Columns per panel (two zmm vectors).
const NR: usize = 32;
/// Rows per tile.
const MR: usize = 12;

/// Whether this CPU runs the packed kernel (checked once; the answer is cached by std).
pub fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Weights packed as panels of `NR` columns: panel p holds Wᵀ[k, p·NR .. p·NR + NR] for k in
/// 0..n_in, contiguous, zero-padded past n_out; the bias is padded the same way.
#[derive(Clone, Debug)]
pub struct PackedDense {
    n_in: usize,
    n_out: usize,
    panels: Vec<f32>,
    bias: Vec<f32>,
}

impl PackedDense {
    /// `w` is row-major [n_out × n_in] (torch's layout).
    pub fn new(n_in: usize, n_out: usize, w: &[f32], b: &[f32]) -> Self {
        let n_panels = n_out.div_ceil(NR);
        let mut panels = vec![0.0; n_panels * n_in * NR];
        let mut bias = vec![0.0; n_panels * NR];
        for o in 0..n_out {
            let (p, j) = (o / NR, o % NR);
            for k in 0..n_in {
                panels[(p * n_in + k) * NR + j] = w[o * n_in + k];
            }
            bias[o] = b[o];
        }
        Self { n_in, n_out, panels, bias }
    }

    /// y[batch × n_out] = act(x[batch × n_in] · Wᵀ + b), act = ELU when `elu`, else identity.
    pub fn forward(&self, x: &[f32], batch: usize, y: &mut [f32], elu: bool) {
        assert!(available(), "PackedDense needs AVX-512F");
        assert!(x.len() >= batch * self.n_in && y.len() >= batch * self.n_out);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F is present (checked above) and the slices cover every row and column
        // the tiles touch (checked above; column edges are masked in the kernel).
        unsafe {
            self.forward_avx512(x, batch, y, elu)
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn forward_avx512(&self, x: &[f32], batch: usize, y: &mut [f32], elu: bool) {
        let (k, n) = (self.n_in, self.n_out);
        // Row blocks outside, panels inside: a block of MR input rows (≤ 12 × 4 × n_in bytes)
        // stays in L1 while the packed weights stream from L2.
        let mut r = 0;
        while r < batch {
            let rows = MR.min(batch - r);
            for p in 0..n.div_ceil(NR) {
                let cols = NR.min(n - p * NR);
                let a = x.as_ptr().add(r * k);
                let b = self.panels.as_ptr().add(p * k * NR);
                let bias = self.bias.as_ptr().add(p * NR);
                let c = y.as_mut_ptr().add(r * n + p * NR);
                match rows {
                    12 => tile::<12>(k, a, b, bias, c, n, cols, elu),
                    11 => tile::<11>(k, a, b, bias, c, n, cols, elu),
                    10 => tile::<10>(k, a, b, bias, c, n, cols, elu),
                    9 => tile::<9>(k, a, b, bias, c, n, cols, elu),
                    8 => tile::<8>(k, a, b, bias, c, n, cols, elu),
                    7 => tile::<7>(k, a, b, bias, c, n, cols, elu),
                    6 => tile::<6>(k, a, b, bias, c, n, cols, elu),
                    5 => tile::<5>(k, a, b, bias, c, n, cols, elu),
                    4 => tile::<4>(k, a, b, bias, c, n, cols, elu),
                    3 => tile::<3>(k, a, b, bias, c, n, cols, elu),
                    2 => tile::<2>(k, a, b, bias, c, n, cols, elu),
                    _ => tile::<1>(k, a, b, bias, c, n, cols, elu),
                }
            }
            r += rows;
        }
    }
}

/// One R × 32 output tile: C[i, 0..cols] = act(bias + Σ_k A[i, k] · B[k, :]) for i < R.
/// `a` has row stride `k`, `b` is one packed panel (k × 32), `c` has row stride `ldc`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn tile<const R: usize>(
    k: usize,
    a: *const f32,
    b: *const f32,
    bias: *const f32,
    c: *mut f32,
    ldc: usize,
    cols: usize,
    elu: bool,
) {
    let mut lo = [_mm512_loadu_ps(bias); R];
    let mut hi = [_mm512_loadu_ps(bias.add(16)); R];
    for kk in 0..k {
        let b0 = _mm512_loadu_ps(b.add(kk * NR));
        let b1 = _mm512_loadu_ps(b.add(kk * NR + 16));
        for i in 0..R {
            let ai = _mm512_set1_ps(*a.add(i * k + kk));
            lo[i] = _mm512_fmadd_ps(ai, b0, lo[i]);
            hi[i] = _mm512_fmadd_ps(ai, b1, hi[i]);
        }
    }
    // Column masks for the last, partial panel (e.g. the 19 joint actions).
    let mask_lo: __mmask16 = if cols >= 16 { 0xFFFF } else { (1u16 << cols) - 1 };
    let mask_hi: __mmask16 = if cols >= 32 {
        0xFFFF
    } else if cols > 16 {
        (1u16 << (cols - 16)) - 1
    } else {
        0
    };
    for i in 0..R {
        let (mut v0, mut v1) = (lo[i], hi[i]);
        if elu {
            v0 = elu16(v0);
            v1 = elu16(v1);
        }
        _mm512_mask_storeu_ps(c.add(i * ldc), mask_lo, v0);
        _mm512_mask_storeu_ps(c.add(i * ldc + 16), mask_hi, v1);
    }
}

/// ELU on 16 lanes, the same Cephes exp as `mlp::exp_nonpositive` (range reduction by ln 2,
/// degree-6 polynomial, 2ⁿ by `scalef`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn elu16(x: __m512) -> __m512 {
    let neg = _mm512_max_ps(_mm512_min_ps(x, _mm512_setzero_ps()), _mm512_set1_ps(-87.0));
    let n = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(_mm512_fmadd_ps(
        neg,
        _mm512_set1_ps(std::f32::consts::LOG2_E),
        _mm512_set1_ps(0.5),
    ));
    let r = _mm512_fmadd_ps(n, _mm512_set1_ps(2.121_944_4e-4), _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693_359_4), neg));
    let mut p = _mm512_set1_ps(1.987_569_1e-4);
    for c in [1.398_199_9e-3, 8.333_452e-3, 4.166_579_6e-2, 1.666_666_5e-1, 0.5] {
        p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(c));
    }
    let e = _mm512_add_ps(_mm512_fmadd_ps(_mm512_mul_ps(p, r), r, r), _mm512_set1_ps(1.0));
    let em1 = _mm512_sub_ps(_mm512_scalef_ps(e, n), _mm512_set1_ps(1.0));
    // Lanes that are not ≤ 0 keep x: the positive ones and NaN (`min` above turned a NaN into 0,
    // which would otherwise come out as a believable ELU(0) = 0).
    let keep = _mm512_cmp_ps_mask::<_CMP_NLE_UQ>(x, _mm512_setzero_ps());
    _mm512_mask_blend_ps(keep, em1, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elu_propagates_nan() {
        if !available() {
            eprintln!("skipped: no AVX-512F on this CPU");
            return;
        }
        // One input, identity weights: the output is ELU of the input, lane by lane.
        let xs = [f32::NAN, 1.5, -1.0, f32::NEG_INFINITY, f32::INFINITY, 0.0];
        let layer = PackedDense::new(1, 1, &[1.0], &[0.0]);
        for x in xs {
            let mut y = [0.0];
            layer.forward(&[x], 1, &mut y, true);
            let want = if x > 0.0 || x.is_nan() { x } else { x.exp_m1() };
            assert!(
                y[0] == want || (y[0].is_nan() && want.is_nan()) || (y[0] - want).abs() < 1e-6,
                "elu({x}) = {}",
                y[0]
            );
        }
        // A NaN bias reaches its output whatever the input.
        let layer = PackedDense::new(2, 3, &[0.5; 6], &[0.0, f32::NAN, 0.0]);
        let mut y = [0.0; 3];
        layer.forward(&[-1.0, -2.0], 1, &mut y, true);
        assert!(y[1].is_nan() && y[0].is_finite() && y[2].is_finite(), "{y:?}");
    }

    #[test]
    fn matches_a_plain_loop_at_every_edge() {
        if !available() {
            eprintln!("skipped: no AVX-512F on this CPU");
            return;
        }
        let mut s = 7u32;
        let mut rnd = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        for (n_in, n_out) in [(69, 512), (128, 19), (5, 33), (16, 16), (3, 1)] {
            let w: Vec<f32> = (0..n_in * n_out).map(|_| rnd()).collect();
            let b: Vec<f32> = (0..n_out).map(|_| rnd()).collect();
            let layer = PackedDense::new(n_in, n_out, &w, &b);
            for batch in [1, 5, 12, 13, 25] {
                let x: Vec<f32> = (0..batch * n_in).map(|_| 4.0 * rnd()).collect();
                for elu in [false, true] {
                    // A sentinel one past the end catches a store outside the output.
                    let mut y = vec![f32::NAN; batch * n_out + 1];
                    layer.forward(&x, batch, &mut y, elu);
                    assert!(y[batch * n_out].is_nan(), "wrote past the output");
                    for r in 0..batch {
                        for o in 0..n_out {
                            let mut want = b[o];
                            for i in 0..n_in {
                                want += x[r * n_in + i] * w[o * n_in + i];
                            }
                            if elu && want < 0.0 {
                                want = want.exp_m1();
                            }
                            let got = y[r * n_out + o];
                            assert!(
                                (got - want).abs() < 1e-5 * (1.0 + want.abs()),
                                "{n_in}→{n_out} b{batch} ({r},{o}): {got} vs {want}"
                            );
                        }
                    }
                }
            }
        }
    }
}
