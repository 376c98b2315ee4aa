//! The three convolution kernels of a training step on plain `f32` slices: forward, the weight
//! and bias gradient, and the input gradient. Each is one im2col (or its inverse) and one large
//! matrix product over the whole batch.
//!
//! Why not burn's own convolution on flex: flex runs one small product per sample (32 × 512 by
//! 512 × 266 for the first layer), transposes the input to NHWC on one thread, and computes the
//! weight gradient through a generic dilated convolution (the profile in `docs/BENCHMARKS.md`).
//! Here the batch's patches form one matrix of `batch · positions` rows, so the product is large
//! enough to use both cores well, and the weight gradient is a single product too.
//!
//! Only what the paper's networks need: no padding, no dilation, one group, any kernel and
//! stride. Layouts are burn's: input `[batch, in, height, width]`, weight
//! `[out, in, kernel_h, kernel_w]`, output `[batch, out, out_h, out_w]`, all row-major.

mod space_to_depth;

use space_to_depth::Blocks;

/// The sizes of one convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    /// Samples in the batch.
    pub batch: usize,
    /// Input channels.
    pub in_channels: usize,
    /// Input height.
    pub in_h: usize,
    /// Input width.
    pub in_w: usize,
    /// Output channels (filters).
    pub out_channels: usize,
    /// Kernel height.
    pub kernel_h: usize,
    /// Kernel width.
    pub kernel_w: usize,
    /// Stride, the same along both axes.
    pub stride: usize,
}

impl ConvShape {
    /// Output height: `(in_h − kernel_h) / stride + 1`.
    pub fn out_h(&self) -> usize {
        (self.in_h - self.kernel_h) / self.stride + 1
    }

    /// Output width.
    pub fn out_w(&self) -> usize {
        (self.in_w - self.kernel_w) / self.stride + 1
    }

    /// Output positions per sample and channel.
    pub fn positions(&self) -> usize {
        self.out_h() * self.out_w()
    }

    /// Rows of the patch matrix: one per output position of every sample.
    pub fn rows(&self) -> usize {
        self.batch * self.positions()
    }

    /// Values in one patch, ordered (channel, ky, kx) like a flattened filter.
    pub fn patch(&self) -> usize {
        self.in_channels * self.kernel_h * self.kernel_w
    }

    /// Elements of the input.
    pub fn input_len(&self) -> usize {
        self.batch * self.in_channels * self.in_h * self.in_w
    }

    /// Elements of the weight.
    pub fn weight_len(&self) -> usize {
        self.out_channels * self.patch()
    }

    /// Elements of the output.
    pub fn output_len(&self) -> usize {
        self.batch * self.out_channels * self.positions()
    }

    /// Whether the kernel fits the input and nothing is empty.
    pub fn is_valid(&self) -> bool {
        let sizes = [
            self.batch,
            self.in_channels,
            self.out_channels,
            self.kernel_h,
            self.kernel_w,
            self.stride,
        ];
        sizes.iter().all(|&s| s > 0) && self.kernel_h <= self.in_h && self.kernel_w <= self.in_w
    }
}

/// `y = conv(x, w) + b`.
pub fn forward(shape: &ConvShape, x: &[f32], weight: &[f32], bias: &[f32], out: &mut [f32]) {
    check(shape, x.len(), weight.len(), out.len());
    assert_eq!(bias.len(), shape.out_channels, "one bias per filter");
    if let Some(blocks) = Blocks::for_shape(shape) {
        return blocks.forward(x, weight, bias, out);
    }
    let (rows, patch, filters) = (shape.rows(), shape.patch(), shape.out_channels);
    let mut cols = Scratch::take(rows * patch);
    im2col(shape, x, &mut cols);
    // [rows, filters] = cols [rows, patch] × weightᵀ [patch, filters]
    let mut by_row = Scratch::take(rows * filters);
    matmul(
        Matrix::new(&cols, rows, patch, patch, 1),
        Matrix::new(weight, patch, filters, 1, patch),
        &mut by_row,
    );
    // Rows are (sample, position); burn's layout is (sample, filter, position).
    let positions = shape.positions();
    for_each_sample(out, filters * positions, |b, sample_out| {
        let rows_of_b = &by_row[b * positions * filters..(b + 1) * positions * filters];
        for (o, plane) in sample_out.chunks_exact_mut(positions).enumerate() {
            for (p, value) in plane.iter_mut().enumerate() {
                *value = rows_of_b[p * filters + o] + bias[o];
            }
        }
    });
}

/// The gradients of the weight and the bias, given the input and the output's gradient.
pub fn weight_grad(
    shape: &ConvShape,
    x: &[f32],
    out_grad: &[f32],
    weight_grad: &mut [f32],
    bias_grad: &mut [f32],
) {
    check(shape, x.len(), weight_grad.len(), out_grad.len());
    assert_eq!(bias_grad.len(), shape.out_channels, "one bias per filter");
    if let Some(blocks) = Blocks::for_shape(shape) {
        return blocks.weight_grad(x, out_grad, weight_grad, bias_grad);
    }
    let (rows, patch, filters) = (shape.rows(), shape.patch(), shape.out_channels);
    let mut cols = Scratch::take(rows * patch);
    im2col(shape, x, &mut cols);
    let by_row = rows_by_filter(shape, out_grad);
    // dWᵀ [patch, filters] = colsᵀ [patch, rows] × dY [rows, filters]: the long inner
    // dimension (rows) with the wide side (patch) as the product's rows parallelises better
    // than dW = dYᵀ × cols, whose 32 rows leave the cores little to split.
    let mut transposed = Scratch::take(patch * filters);
    matmul(
        Matrix::new(&cols, patch, rows, 1, patch),
        Matrix::new(&by_row, rows, filters, filters, 1),
        &mut transposed,
    );
    for (o, row) in weight_grad.chunks_exact_mut(patch).enumerate() {
        for (k, value) in row.iter_mut().enumerate() {
            *value = transposed[k * filters + o];
        }
    }
    bias_grad.fill(0.0);
    for row in by_row.chunks_exact(filters) {
        for (sum, g) in bias_grad.iter_mut().zip(row) {
            *sum += g;
        }
    }
}

/// The gradient of the input, given the weight and the output's gradient.
pub fn input_grad(shape: &ConvShape, weight: &[f32], out_grad: &[f32], input_grad: &mut [f32]) {
    check(shape, input_grad.len(), weight.len(), out_grad.len());
    let (rows, patch, filters) = (shape.rows(), shape.patch(), shape.out_channels);
    let by_row = rows_by_filter(shape, out_grad);
    // dcols [rows, patch] = dY [rows, filters] × W [filters, patch]
    let mut cols = Scratch::take(rows * patch);
    matmul(
        Matrix::new(&by_row, rows, filters, filters, 1),
        Matrix::new(weight, filters, patch, patch, 1),
        &mut cols,
    );
    col2im(shape, &cols, input_grad);
}

fn check(shape: &ConvShape, input: usize, weight: usize, output: usize) {
    assert!(shape.is_valid(), "a convolution that fits: {shape:?}");
    assert_eq!(input, shape.input_len(), "input size");
    assert_eq!(weight, shape.weight_len(), "weight size");
    assert_eq!(output, shape.output_len(), "output size");
}

/// `[batch, filters, positions]` → `[batch · positions, filters]`.
fn rows_by_filter(shape: &ConvShape, out_grad: &[f32]) -> Scratch {
    let (positions, filters) = (shape.positions(), shape.out_channels);
    let mut by_row = Scratch::take(shape.rows() * filters);
    for_each_sample(&mut by_row, positions * filters, |b, rows_of_b| {
        let sample = &out_grad[b * filters * positions..(b + 1) * filters * positions];
        for (o, plane) in sample.chunks_exact(positions).enumerate() {
            for (p, &g) in plane.iter().enumerate() {
                rows_of_b[p * filters + o] = g;
            }
        }
    });
    by_row
}

/// Calls `f(run, start)` for each kernel-row run of patch `p`, in patch order: run number
/// `run` (one per channel and kernel row) is the `kernel_w` values of one sample of the input
/// from `start` on.
#[inline(always)]
fn for_each_run(shape: &ConvShape, p: usize, mut f: impl FnMut(usize, usize)) {
    let (w, s, out_w) = (shape.in_w, shape.stride, shape.out_w());
    let plane = shape.in_h * w;
    let corner = (p / out_w) * s * w + (p % out_w) * s;
    for c in 0..shape.in_channels {
        for ky in 0..shape.kernel_h {
            f(c * shape.kernel_h + ky, c * plane + corner + ky * w);
        }
    }
}

/// Every patch of the input as a row of `cols` (`[rows, patch]`); the kernel's rows are copied
/// as contiguous runs. The networks' kernel widths (8, 4, 3) get a copy of fixed length, which
/// the compiler turns into a few vector moves: a `memcpy` call per run of 8 values made this
/// copy cost as much as the product it feeds.
fn im2col(shape: &ConvShape, x: &[f32], cols: &mut [f32]) {
    match shape.kernel_w {
        8 => im2col_runs::<8>(shape, x, cols),
        4 => im2col_runs::<4>(shape, x, cols),
        3 => im2col_runs::<3>(shape, x, cols),
        _ => im2col_runs::<0>(shape, x, cols),
    }
}

/// [`im2col`] for kernels `KW` wide (`KW = 0`: any width, read from `shape`).
fn im2col_runs<const KW: usize>(shape: &ConvShape, x: &[f32], cols: &mut [f32]) {
    let (patch, kw) = (shape.patch(), shape.kernel_w);
    let per_sample = shape.in_channels * shape.in_h * shape.in_w;
    for_each_sample(cols, shape.positions() * patch, |b, sample_cols| {
        let sample = &x[b * per_sample..(b + 1) * per_sample];
        for (p, row) in sample_cols.chunks_exact_mut(patch).enumerate() {
            for_each_run(shape, p, |run, start| {
                copy_run::<KW>(&mut row[run * kw..][..kw], &sample[start..start + kw]);
            });
        }
    });
}

/// `dst.copy_from_slice(src)`, as a move of `KW` values where `KW` is known (not 0).
#[inline(always)]
fn copy_run<const KW: usize>(dst: &mut [f32], src: &[f32]) {
    if KW == 0 {
        dst.copy_from_slice(src);
    } else {
        let dst: &mut [f32; KW] = dst.try_into().expect("a run of KW values");
        *dst = src.try_into().expect("a run of KW values");
    }
}

/// The inverse of [`im2col`]: each patch value is added back where it came from.
fn col2im(shape: &ConvShape, cols: &[f32], x: &mut [f32]) {
    match shape.kernel_w {
        8 => col2im_runs::<8>(shape, cols, x),
        4 => col2im_runs::<4>(shape, cols, x),
        3 => col2im_runs::<3>(shape, cols, x),
        _ => col2im_runs::<0>(shape, cols, x),
    }
}

/// [`col2im`] for kernels `KW` wide (`KW = 0`: any width).
fn col2im_runs<const KW: usize>(shape: &ConvShape, cols: &[f32], x: &mut [f32]) {
    let (patch, kw, positions) = (shape.patch(), shape.kernel_w, shape.positions());
    let per_sample = shape.in_channels * shape.in_h * shape.in_w;
    for_each_sample(x, per_sample, |b, sample| {
        sample.fill(0.0);
        let sample_cols = &cols[b * positions * patch..(b + 1) * positions * patch];
        for (p, row) in sample_cols.chunks_exact(patch).enumerate() {
            for_each_run(shape, p, |run, start| {
                add_run::<KW>(&mut sample[start..start + kw], &row[run * kw..][..kw]);
            });
        }
    });
}

/// `dst += src`, element by element, at a fixed length where `KW` is known (not 0).
#[inline(always)]
fn add_run<const KW: usize>(dst: &mut [f32], src: &[f32]) {
    if KW == 0 {
        dst.iter_mut().zip(src).for_each(|(d, v)| *d += v);
    } else {
        let dst: &mut [f32; KW] = dst.try_into().expect("a run of KW values");
        let src: &[f32; KW] = src.try_into().expect("a run of KW values");
        for (d, v) in dst.iter_mut().zip(src) {
            *d += v;
        }
    }
}

/// A work buffer from a per-thread pool, given back when dropped. The patch matrix of the first
/// layer is 17 MB for a batch of 32: allocating it afresh at every call cost more (in page
/// faults) than building it. Its contents are whatever the last user left: every kernel here
/// writes all of a buffer before reading it.
pub(super) struct Scratch {
    /// Always fully initialised (never truncated), so reuse costs no zeroing.
    buffer: Vec<f32>,
    len: usize,
}

std::thread_local! {
    static POOL: core::cell::RefCell<Vec<Vec<f32>>> = const { core::cell::RefCell::new(Vec::new()) };
}

impl Scratch {
    pub(super) fn take(len: usize) -> Self {
        let mut buffer = POOL
            .with_borrow_mut(|pool| {
                let best = (0..pool.len()).max_by_key(|&i| pool[i].len())?;
                Some(pool.swap_remove(best))
            })
            .unwrap_or_default();
        if buffer.len() < len {
            buffer.resize(len, 0.0);
        }
        Self { buffer, len }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let buffer = core::mem::take(&mut self.buffer);
        POOL.with_borrow_mut(|pool| pool.push(buffer));
    }
}

impl core::ops::Deref for Scratch {
    type Target = [f32];
    fn deref(&self) -> &[f32] {
        &self.buffer[..self.len]
    }
}

impl core::ops::DerefMut for Scratch {
    fn deref_mut(&mut self) -> &mut [f32] {
        &mut self.buffer[..self.len]
    }
}

/// Runs `f(sample, chunk)` for each sample's chunk of `data`, on all cores where there are
/// threads (not in wasm).
pub(super) fn for_each_sample(
    data: &mut [f32],
    per_sample: usize,
    f: impl Fn(usize, &mut [f32]) + Sync,
) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        data.par_chunks_exact_mut(per_sample)
            .enumerate()
            .for_each(|(b, chunk)| f(b, chunk));
    }
    #[cfg(target_arch = "wasm32")]
    data.chunks_exact_mut(per_sample)
        .enumerate()
        .for_each(|(b, chunk)| f(b, chunk));
}

/// A read-only matrix view: `rows × cols`, element (i, j) at `i · row_stride + j · col_stride`.
/// Public for the bench, which times the products of the fully connected layers through it.
pub struct Matrix<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> Matrix<'a> {
    /// A view of `data`; panics unless every element of the view lies inside it.
    pub fn new(
        data: &'a [f32],
        rows: usize,
        cols: usize,
        row_stride: usize,
        col_stride: usize,
    ) -> Self {
        // Checked: the unsafe product below trusts these bounds, so no overflow may wrap them.
        assert!(rows > 0 && cols > 0, "a view has at least one element");
        let last = (rows - 1)
            .checked_mul(row_stride)
            .zip((cols - 1).checked_mul(col_stride))
            .and_then(|(r, c)| r.checked_add(c));
        assert!(
            last.is_some_and(|last| last < data.len()),
            "the view stays inside its data"
        );
        assert!(
            isize::try_from(row_stride).is_ok() && isize::try_from(col_stride).is_ok(),
            "strides fit the product's isize"
        );
        Self {
            data,
            rows,
            cols,
            row_stride,
            col_stride,
        }
    }
}

/// How [`matmul_as`] runs: on every core (where there are threads) or on the calling thread
/// only, and whether it adds to `dst` or overwrites it.
#[derive(Clone, Copy)]
pub struct Product {
    /// On every core (rayon), or on the calling thread only.
    pub threaded: bool,
    /// `dst += lhs × rhs` instead of `dst = lhs × rhs`.
    pub accumulate: bool,
}

impl Product {
    /// `dst = lhs × rhs` on every core.
    pub(super) const PARALLEL: Self = Self {
        threaded: true,
        accumulate: false,
    };
}

/// `dst = lhs × rhs` on every core, with `dst` row-major `[lhs.rows, rhs.cols]`.
pub(super) fn matmul(lhs: Matrix<'_>, rhs: Matrix<'_>, dst: &mut [f32]) {
    matmul_as(Product::PARALLEL, lhs, rhs, dst);
}

/// `dst = lhs × rhs`, or `dst += lhs × rhs`, run as `how` says; `dst` row-major
/// `[lhs.rows, rhs.cols]`.
pub fn matmul_as(how: Product, lhs: Matrix<'_>, rhs: Matrix<'_>, dst: &mut [f32]) {
    assert_eq!(lhs.cols, rhs.rows, "inner dimensions agree");
    let (m, k, n) = (lhs.rows, lhs.cols, rhs.cols);
    assert_eq!(dst.len(), m * n, "destination size");
    let parallelism = if how.threaded && cfg!(not(target_arch = "wasm32")) {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: the views were checked to lie inside their slices (`Matrix::new`), `dst` holds
    // exactly m × n values written row-major, and nothing else aliases `dst`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            how.accumulate,
            lhs.data.as_ptr(),
            lhs.col_stride as isize,
            lhs.row_stride as isize,
            rhs.data.as_ptr(),
            rhs.col_stride as isize,
            rhs.row_stride as isize,
            if how.accumulate { 1.0 } else { 0.0 },
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Straight from the definition, one output at a time.
    fn naive_forward(shape: &ConvShape, x: &[f32], w: &[f32], b: &[f32]) -> Vec<f32> {
        let (oh, ow) = (shape.out_h(), shape.out_w());
        let mut out = vec![0.0; shape.output_len()];
        for n in 0..shape.batch {
            for o in 0..shape.out_channels {
                for oy in 0..oh {
                    for ox in 0..ow {
                        let mut sum = f64::from(b[o]);
                        for c in 0..shape.in_channels {
                            for ky in 0..shape.kernel_h {
                                for kx in 0..shape.kernel_w {
                                    let iy = oy * shape.stride + ky;
                                    let ix = ox * shape.stride + kx;
                                    let xi = ((n * shape.in_channels + c) * shape.in_h + iy)
                                        * shape.in_w
                                        + ix;
                                    let wi = ((o * shape.in_channels + c) * shape.kernel_h + ky)
                                        * shape.kernel_w
                                        + kx;
                                    sum += f64::from(x[xi]) * f64::from(w[wi]);
                                }
                            }
                        }
                        out[((n * shape.out_channels + o) * oh + oy) * ow + ox] = sum as f32;
                    }
                }
            }
        }
        out
    }

    fn values(len: usize, seed: u32) -> Vec<f32> {
        let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        (0..len)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                (state % 2001) as f32 / 1000.0 - 1.0
            })
            .collect()
    }

    const SHAPES: [ConvShape; 4] = [
        ConvShape {
            batch: 2,
            in_channels: 3,
            in_h: 13,
            in_w: 17,
            out_channels: 4,
            kernel_h: 4,
            kernel_w: 4,
            stride: 3,
        },
        ConvShape {
            batch: 3,
            in_channels: 2,
            in_h: 6,
            in_w: 7,
            out_channels: 5,
            kernel_h: 3,
            kernel_w: 2,
            stride: 1,
        },
        // Kernels of whole strides, on inputs large enough for space-to-depth; the input's
        // width (first) or height (second) is no whole number of strides, so the last column
        // or row of blocks is partly outside it.
        ConvShape {
            batch: 2,
            in_channels: 2,
            in_h: 30,
            in_w: 33,
            out_channels: 3,
            kernel_h: 4,
            kernel_w: 4,
            stride: 2,
        },
        ConvShape {
            batch: 2,
            in_channels: 2,
            in_h: 31,
            in_w: 30,
            out_channels: 3,
            kernel_h: 3,
            kernel_w: 3,
            stride: 3,
        },
    ];

    /// The last two test shapes, and the DQN's first layer, take the space-to-depth path; the
    /// first two and the DQN's other layers take im2col.
    #[test]
    fn space_to_depth_is_taken_where_it_pays() {
        let takes = |shape: &ConvShape| Blocks::for_shape(shape).is_some();
        assert_eq!(SHAPES.map(|s| takes(&s)), [false, false, true, true]);
        let layer = |in_channels, in_h, in_w, out_channels, kernel, stride| ConvShape {
            batch: 32,
            in_channels,
            in_h,
            in_w,
            out_channels,
            kernel_h: kernel,
            kernel_w: kernel,
            stride,
        };
        assert!(takes(&layer(8, 60, 80, 32, 8, 4)));
        assert!(!takes(&layer(32, 14, 19, 64, 4, 2)));
        assert!(!takes(&layer(64, 6, 8, 64, 3, 1)));
    }

    #[test]
    fn forward_matches_the_definition() {
        for shape in SHAPES {
            let x = values(shape.input_len(), 1);
            let w = values(shape.weight_len(), 2);
            let b = values(shape.out_channels, 3);
            let mut out = vec![f32::NAN; shape.output_len()];
            forward(&shape, &x, &w, &b, &mut out);
            for (got, want) in out.iter().zip(naive_forward(&shape, &x, &w, &b)) {
                assert!((got - want).abs() < 1e-4, "{got} vs {want}");
            }
        }
    }

    /// The gradients are the adjoints of the forward: for a loss L = Σ g · y,
    /// dL/dw and dL/dx must agree with finite differences of the naive forward.
    #[test]
    fn gradients_match_finite_differences() {
        for shape in SHAPES {
            let x = values(shape.input_len(), 4);
            let w = values(shape.weight_len(), 5);
            let b = values(shape.out_channels, 6);
            let g = values(shape.output_len(), 7);
            let loss = |x: &[f32], w: &[f32], b: &[f32]| -> f64 {
                naive_forward(&shape, x, w, b)
                    .iter()
                    .zip(&g)
                    .map(|(y, g)| f64::from(*y) * f64::from(*g))
                    .sum()
            };
            let (mut dw, mut db, mut dx) = (
                vec![0.0; shape.weight_len()],
                vec![0.0; shape.out_channels],
                vec![f32::NAN; shape.input_len()],
            );
            weight_grad(&shape, &x, &g, &mut dw, &mut db);
            input_grad(&shape, &w, &g, &mut dx);
            // The loss is linear in each of w, b and x, so a difference of 1 is exact.
            let bump = |v: &[f32], i: usize| {
                let mut v = v.to_vec();
                v[i] += 1.0;
                v
            };
            let base = loss(&x, &w, &b);
            for i in (0..w.len()).step_by(7) {
                let want = loss(&x, &bump(&w, i), &b) - base;
                assert!((f64::from(dw[i]) - want).abs() < 1e-3, "dw[{i}]");
            }
            for (i, got) in db.iter().enumerate() {
                let want = loss(&x, &w, &bump(&b, i)) - base;
                assert!((f64::from(*got) - want).abs() < 1e-3, "db[{i}]");
            }
            for i in (0..x.len()).step_by(5) {
                let want = loss(&bump(&x, i), &w, &b) - base;
                assert!((f64::from(dx[i]) - want).abs() < 1e-3, "dx[{i}]");
            }
        }
    }
}
