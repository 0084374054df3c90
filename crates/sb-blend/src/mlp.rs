//! A plain MLP with an input normaliser: y = L_n(elu(… elu(L_1((x − μ)/(σ + ε))))).
//!
//! Each layer runs on the AVX-512 kernel of [`crate::packed`] where the CPU has it (every batch
//! size: one row is a 1-row tile), else on portable code: a matrix-vector loop below
//! `GEMM_MIN_BATCH` rows and matrixmultiply's GEMM above.

use std::cell::RefCell;

use rayon::prelude::*;

use crate::packed::{self, PackedDense};

thread_local! {
    /// Per-thread activation buffers, grown on demand and kept: the steady-state forward pass
    /// allocates nothing (every rayon worker keeps its own pair).
    static SCRATCH: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// One linear layer: row-major W [out × in] for the portable GEMM, Wᵀ [in × out] for the portable
/// small-batch path (which then streams contiguous rows: y += x_k · Wᵀ[k, :]), and the packed
/// panels of the AVX-512 kernel where the CPU has one.
#[derive(Clone, Debug)]
pub struct Dense {
    pub n_in: usize,
    pub n_out: usize,
    w: Vec<f32>,
    wt: Vec<f32>,
    b: Vec<f32>,
    /// The AVX-512 kernel's panels, where the CPU has AVX-512F.
    packed: Option<PackedDense>,
}

impl Dense {
    /// `w` is row-major [n_out × n_in] (torch's layout).
    pub fn new(n_in: usize, n_out: usize, w: Vec<f32>, b: Vec<f32>) -> Self {
        assert_eq!(w.len(), n_in * n_out);
        assert_eq!(b.len(), n_out);
        let mut wt = vec![0.0; w.len()];
        for o in 0..n_out {
            for i in 0..n_in {
                wt[i * n_out + o] = w[o * n_in + i];
            }
        }
        let packed = packed::available().then(|| PackedDense::new(n_in, n_out, &w, &b));
        Self { n_in, n_out, w, wt, b, packed }
    }

    /// y = act(W·x + b) for `batch` rows of x (row-major); act = ELU when `elu`.
    fn forward(&self, x: &[f32], batch: usize, y: &mut [f32], elu: bool) {
        match &self.packed {
            // Faster than the portable paths at every batch size, 1 included (docs/profiling.md).
            Some(p) => p.forward(x, batch, y, elu),
            _ => {
                self.forward_portable(x, batch, y);
                if elu {
                    self::elu(y);
                }
            }
        }
    }

    /// y = W·x + b without CPU-specific code: a matrix-vector loop for small batches,
    /// matrixmultiply's GEMM for large ones.
    fn forward_portable(&self, x: &[f32], batch: usize, y: &mut [f32]) {
        for r in 0..batch {
            y[r * self.n_out..(r + 1) * self.n_out].copy_from_slice(&self.b);
        }
        if batch < GEMM_MIN_BATCH {
            let n = self.n_out;
            for r in 0..batch {
                let yr = &mut y[r * n..(r + 1) * n];
                let xr = &x[r * self.n_in..(r + 1) * self.n_in];
                // Four input rows per pass: a quarter of the loads and stores of y.
                let mut k = 0;
                while k + 4 <= xr.len() {
                    let (x0, x1, x2, x3) = (xr[k], xr[k + 1], xr[k + 2], xr[k + 3]);
                    let w = &self.wt[k * n..(k + 4) * n];
                    let (w0, rest) = w.split_at(n);
                    let (w1, rest) = rest.split_at(n);
                    let (w2, w3) = rest.split_at(n);
                    for o in 0..n {
                        yr[o] += x0 * w0[o] + x1 * w1[o] + x2 * w2[o] + x3 * w3[o];
                    }
                    k += 4;
                }
                for (k, &xk) in xr.iter().enumerate().skip(k) {
                    for (yo, wo) in yr.iter_mut().zip(&self.wt[k * n..(k + 1) * n]) {
                        *yo += xk * wo;
                    }
                }
            }
        } else {
            // C[batch × out] += X[batch × in] · Wᵀ, with W read in place through its strides
            // (Wᵀ[k, o] = w[o·n_in + k]).
            // (Measured: the `gemm` 0.19 crate, with its AVX-512 kernels and either weight layout, was
            // 15–25 % slower here than matrixmultiply.)
            unsafe {
                matrixmultiply::sgemm(
                    batch,
                    self.n_in,
                    self.n_out,
                    1.0,
                    x.as_ptr(),
                    self.n_in as isize,
                    1,
                    self.w.as_ptr(),
                    1,
                    self.n_in as isize,
                    1.0,
                    y.as_mut_ptr(),
                    self.n_out as isize,
                    1,
                );
            }
        }
    }
}

/// Below this batch size the matrix-vector path beats the GEMM's packing overhead.
pub const GEMM_MIN_BATCH: usize = 16;
/// Batches at least this large are split over threads.
pub const PARALLEL_MIN_BATCH: usize = 64;
/// Rows per block (a multiple of the AVX-512 kernel's 12-row tile): 96 rows × 512 activations ×
/// 4 bytes × 2 buffers = 384 KiB stay in L2 between layers.
pub const ROW_BLOCK: usize = 96;

#[derive(Clone, Debug)]
pub struct Mlp {
    mean: Vec<f32>,
    /// 1 / (std + eps), precomputed.
    inv_scale: Vec<f32>,
    layers: Vec<Dense>,
}

/// exp(x) for x ≤ 0 (Cephes `expf`: range reduction by ln 2, degree-6 polynomial, exponent by bit
/// arithmetic; ~1 ulp). Branch-free, so the ELU loop vectorises: libm's scalar `exp_m1` made ELU
/// cost more than the matrix products.
#[inline(always)]
fn exp_nonpositive(x: f32) -> f32 {
    let x = x.max(-87.0);
    let n = (x * std::f32::consts::LOG2_E + 0.5).floor();
    let r = x - n * 0.693_359_4 + n * 2.121_944_4e-4;
    let p = ((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r + 1.666_666_5e-1)
        * r
        + 0.5;
    let y = p * r * r + r + 1.0;
    y * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

fn elu(v: &mut [f32]) {
    for x in v {
        let e = exp_nonpositive(x.min(0.0)) - 1.0;
        // `x ≤ 0` is false for NaN, so a NaN passes through (`min` alone would make it 0).
        *x = if *x <= 0.0 { e } else { *x };
    }
}

impl Mlp {
    pub fn new(mean: Vec<f32>, std: Vec<f32>, eps: f32, layers: Vec<Dense>) -> Self {
        assert!(!layers.is_empty() && mean.len() == layers[0].n_in && std.len() == mean.len());
        let inv_scale = std.iter().map(|s| 1.0 / (s + eps)).collect();
        Self { mean, inv_scale, layers }
    }

    pub fn input_dim(&self) -> usize {
        self.layers[0].n_in
    }

    pub fn output_dim(&self) -> usize {
        self.layers.last().unwrap().n_out
    }

    fn widest(&self) -> usize {
        self.layers.iter().map(|l| l.n_out).chain([self.input_dim()]).max().unwrap()
    }

    /// Runs `batch` observations (row-major, batch × input_dim) into `out` (batch × output_dim).
    /// Rows go through the whole network in blocks of `ROW_BLOCK`, so a block's activations stay
    /// in cache between layers; large batches spread their blocks over the current rayon pool.
    pub fn forward(&self, obs: &[f32], batch: usize, out: &mut [f32]) {
        assert_eq!(obs.len(), batch * self.input_dim(), "observation buffer size");
        assert_eq!(out.len(), batch * self.output_dim(), "action buffer size");
        let (d, o) = (self.input_dim(), self.output_dim());
        let threads = rayon::current_num_threads();
        if batch >= PARALLEL_MIN_BATCH && threads > 1 {
            // Blocks no larger than one thread's share, so a small batch still uses every thread.
            let block = batch.div_ceil(threads).clamp(GEMM_MIN_BATCH, ROW_BLOCK);
            obs.par_chunks(block * d)
                .zip(out.par_chunks_mut(block * o))
                .for_each(|(x, y)| self.forward_block(x, x.len() / d, y));
        } else {
            for (x, y) in obs.chunks(ROW_BLOCK * d).zip(out.chunks_mut(ROW_BLOCK * o)) {
                self.forward_block(x, x.len() / d, y);
            }
        }
    }

    fn forward_block(&self, obs: &[f32], batch: usize, out: &mut [f32]) {
        SCRATCH.with(|s| {
            let (a, b) = &mut *s.borrow_mut();
            let need = batch * self.widest();
            if a.len() < need {
                a.resize(need, 0.0);
                b.resize(need, 0.0);
            }
            self.forward_with(obs, batch, out, a, b);
        });
    }

    fn forward_with<'s>(&self, obs: &[f32], batch: usize, out: &mut [f32], mut a: &'s mut [f32], mut b: &'s mut [f32]) {
        let d = self.input_dim();
        for (i, x) in obs.iter().enumerate() {
            a[i] = (x - self.mean[i % d]) * self.inv_scale[i % d];
        }
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            let y = if l == last { &mut out[..] } else { &mut b[..batch * layer.n_out] };
            layer.forward(&a[..batch * layer.n_in], batch, y, l < last);
            if l < last {
                std::mem::swap(&mut a, &mut b);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the same MLP written the obvious way.
    fn naive(m: &Mlp, x: &[f32]) -> Vec<f32> {
        let mut v: Vec<f32> = x.iter().enumerate().map(|(i, x)| (x - m.mean[i]) * m.inv_scale[i]).collect();
        for (l, layer) in m.layers.iter().enumerate() {
            let mut y = layer.b.clone();
            for o in 0..layer.n_out {
                for i in 0..layer.n_in {
                    y[o] += layer.w[o * layer.n_in + i] * v[i];
                }
            }
            if l + 1 < m.layers.len() {
                y.iter_mut().filter(|v| **v < 0.0).for_each(|v| *v = v.exp_m1());
            }
            v = y;
        }
        v
    }

    fn random_mlp(dims: &[usize], seed: u32) -> Mlp {
        let mut s = seed;
        let mut r = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let layers = dims
            .windows(2)
            .map(|w| Dense::new(w[0], w[1], (0..w[0] * w[1]).map(|_| r()).collect(), (0..w[1]).map(|_| r()).collect()))
            .collect();
        Mlp::new((0..dims[0]).map(|_| r()).collect(), (0..dims[0]).map(|_| r() + 1.0).collect(), 0.01, layers)
    }

    #[test]
    fn fast_elu_matches_exp_m1() {
        let xs: Vec<f32> = (0..200_001).map(|i| -100.0 + i as f32 * 1e-3).collect();
        let mut ys = xs.clone();
        elu(&mut ys);
        for (x, y) in xs.iter().zip(&ys) {
            let want = if *x > 0.0 { *x } else { x.exp_m1() };
            assert!((y - want).abs() <= 2e-7, "elu({x}) = {y}, want {want}");
        }
    }

    #[test]
    fn elu_keeps_nan_and_infinities() {
        let mut v = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0];
        elu(&mut v);
        assert!(v[0].is_nan(), "elu(NaN) = {}", v[0]);
        assert_eq!(&v[1..], &[f32::INFINITY, -1.0, 0.0]);
    }

    #[test]
    fn a_nan_input_gives_nan_actions_on_every_path() {
        let fast = random_mlp(&[69, 512, 256, 128, 19], 2);
        let mut portable = fast.clone();
        portable.layers.iter_mut().for_each(|l| l.packed = None);
        for (m, batch) in [&fast, &portable].into_iter().flat_map(|m| [1, 16, 64].map(|b| (m, b))) {
            let mut obs = vec![0.1; batch * 69];
            obs[3] = f32::NAN; // row 0 only
            let mut out = vec![0.0; batch * 19];
            m.forward(&obs, batch, &mut out);
            assert!(out[..19].iter().all(|a| a.is_nan()), "batch {batch}: {:?}", &out[..19]);
            assert!(out[19..].iter().all(|a| a.is_finite()), "batch {batch}: other rows stay finite");
        }
    }

    #[test]
    fn every_path_matches_the_naive_forward() {
        let fast = random_mlp(&[69, 512, 256, 128, 19], 1);
        let mut portable = fast.clone();
        portable.layers.iter_mut().for_each(|l| l.packed = None);
        for (m, batch) in [&fast, &portable].into_iter().flat_map(|m| [1, 3, 15, 16, 17, 64, 300, 1024].map(|b| (m, b)))
        {
            let obs: Vec<f32> = (0..batch * 69).map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0).collect();
            let mut out = vec![0.0; batch * 19];
            m.forward(&obs, batch, &mut out);
            for r in 0..batch {
                let want = naive(m, &obs[r * 69..(r + 1) * 69]);
                for (a, b) in out[r * 19..(r + 1) * 19].iter().zip(&want) {
                    assert!((a - b).abs() < 1e-4 * (1.0 + b.abs()), "batch {batch} row {r}: {a} vs {b}");
                }
            }
        }
    }
}
