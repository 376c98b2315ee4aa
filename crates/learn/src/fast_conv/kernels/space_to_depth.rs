//! The forward and the weight gradient of a convolution whose kernel spans a whole number of
//! strides (the DQN's first layer: 8 × 8, stride 4), without a patch matrix.
//!
//! Why: im2col writes every input value (kernel / stride)² times over. For the first layer
//! that is a 17 MB matrix built from a 4.9 MB input, three times per training step, and
//! building it cost a sixth of the step: the copy is bound by memory, not by arithmetic.
//!
//! How: space-to-depth folds each `stride × stride` block of the input into the channels,
//! channels last: `z[b, Y, X, (c, py, px)] = x[b, c, Y·s + py, X·s + px]`. The convolution
//! becomes one with an `m_h × m_w` kernel and stride 1 on `z`, where `m = kernel / stride`.
//! Computed at every cell of the `z` grid (the cells past the output's edge are computed and
//! dropped), the output rows `(b, Y, X)` of kernel row `dy` read the rows of `z` shifted by
//! `dy · z_w`, and the `m_w` kernel columns of that row are `m_w` consecutive rows of `z`,
//! so one strided view of `z` serves as the patch matrix of a whole kernel row: `m_h`
//! products with an inner size of `m_w · c · s²`, reading `z` in place.
//!
//! It pays where the cells dropped are few: for the first layer 300 cells per sample against
//! 266 outputs. [`Blocks::for_shape`] decides.

use super::{ConvShape, Matrix, Product, Scratch, for_each_sample, matmul_as};

/// The space-to-depth layout of one convolution.
#[derive(Debug, Clone, Copy)]
pub(super) struct Blocks {
    shape: ConvShape,
    /// Kernel rows and columns, in strides.
    m_h: usize,
    m_w: usize,
    /// The grid of blocks: `ceil(in / stride)` along each axis.
    z_h: usize,
    z_w: usize,
}

impl Blocks {
    /// The layout, where the kernel is a whole number of strides (stride ≥ 2) and the grid
    /// has at most a quarter more cells than the output has positions.
    pub(super) fn for_shape(shape: &ConvShape) -> Option<Self> {
        let s = shape.stride;
        if s < 2 || !shape.kernel_h.is_multiple_of(s) || !shape.kernel_w.is_multiple_of(s) {
            return None;
        }
        let blocks = Self {
            shape: *shape,
            m_h: shape.kernel_h / s,
            m_w: shape.kernel_w / s,
            z_h: shape.in_h.div_ceil(s),
            z_w: shape.in_w.div_ceil(s),
        };
        (4 * blocks.z_h * blocks.z_w <= 5 * shape.positions()).then_some(blocks)
    }

    /// Values per cell of `z`: `c · s²`.
    fn depth(&self) -> usize {
        self.shape.in_channels * self.shape.stride * self.shape.stride
    }

    /// Cells of `z` per sample.
    fn cells(&self) -> usize {
        self.z_h * self.z_w
    }

    /// Rows of the products: every cell of every sample.
    fn rows(&self) -> usize {
        self.shape.batch * self.cells()
    }

    /// Inner size of one kernel row's product: `m_w` cells.
    fn inner(&self) -> usize {
        self.m_w * self.depth()
    }

    /// `z`, and zero rows after it for the shifted reads of the dropped cells of the last
    /// sample.
    fn z_len(&self) -> usize {
        (self.rows() + (self.m_h - 1) * self.z_w + self.m_w - 1) * self.depth()
    }

    /// The cell of output position `(oy, ox)` within a sample.
    fn cell(&self, oy: usize, ox: usize) -> usize {
        oy * self.z_w + ox
    }

    /// The patch matrix of kernel row `dy`: `[rows, inner]`, rows overlapping in `z`.
    fn patches<'a>(&self, z: &'a [f32], dy: usize) -> Matrix<'a> {
        let start = dy * self.z_w * self.depth();
        Matrix::new(&z[start..], self.rows(), self.inner(), self.depth(), 1)
    }

    /// `z` from the input `[batch, c, h, w]`; cells past the input's edge hold zeros.
    fn space_to_depth(&self, x: &[f32]) -> Scratch {
        match self.shape.stride {
            4 => self.space_to_depth_runs::<4>(x),
            2 => self.space_to_depth_runs::<2>(x),
            _ => self.space_to_depth_runs::<0>(x),
        }
    }

    /// [`Self::space_to_depth`] for a stride of `S` (`S = 0`: any, read from the shape). Reads
    /// the input row by row: each row's blocks of `S` values go to consecutive cells.
    fn space_to_depth_runs<const S: usize>(&self, x: &[f32]) -> Scratch {
        let s = if S == 0 { self.shape.stride } else { S };
        let depth = self.depth();
        let (h, w) = (self.shape.in_h, self.shape.in_w);
        let per_sample = self.shape.in_channels * h * w;
        let tiles_exactly = h % s == 0 && w % s == 0;
        let mut z = Scratch::take(self.z_len());
        let (samples, tail) = z.split_at_mut(self.rows() * depth);
        tail.fill(0.0);
        for_each_sample(samples, self.cells() * depth, |b, z_b| {
            if !tiles_exactly {
                z_b.fill(0.0); // the cells past the input's edge
            }
            let x_b = &x[b * per_sample..(b + 1) * per_sample];
            for (row_index, row) in x_b.chunks_exact(w).enumerate() {
                let (c, iy) = (row_index / h, row_index % h);
                let first_cell = (iy / s) * self.z_w;
                let within_cell = (c * s + iy % s) * s;
                let mut blocks = row.chunks_exact(s);
                for (bx, block) in blocks.by_ref().enumerate() {
                    let start = (first_cell + bx) * depth + within_cell;
                    super::copy_run::<S>(&mut z_b[start..start + s], block);
                }
                let partial = blocks.remainder();
                if !partial.is_empty() {
                    let start = (first_cell + w / s) * depth + within_cell;
                    z_b[start..start + partial.len()].copy_from_slice(partial);
                }
            }
        });
        z
    }

    /// Index in burn's weight `[out, c, kh, kw]` of filter `f` and entry `j` of kernel row
    /// `dy`'s inner dimension `(dx, c, py, px)`.
    fn weight_index(&self, f: usize, dy: usize, j: usize) -> usize {
        let (s, depth, sh) = (self.shape.stride, self.depth(), &self.shape);
        let (dx, i) = (j / depth, j % depth);
        let (c, py, px) = (i / (s * s), i / s % s, i % s);
        ((f * sh.in_channels + c) * sh.kernel_h + dy * s + py) * sh.kernel_w + dx * s + px
    }

    /// `y = conv(x, w) + b`, as [`super::forward`].
    pub(super) fn forward(&self, x: &[f32], weight: &[f32], bias: &[f32], out: &mut [f32]) {
        let (filters, inner) = (self.shape.out_channels, self.inner());
        let z = self.space_to_depth(x);
        // Kernel row dy's weights as the product's right side: [inner, filters].
        let mut rows_of_w = Scratch::take(self.m_h * inner * filters);
        for (dy, w_dy) in rows_of_w.chunks_exact_mut(inner * filters).enumerate() {
            for (j, w_j) in w_dy.chunks_exact_mut(filters).enumerate() {
                for (f, value) in w_j.iter_mut().enumerate() {
                    *value = weight[self.weight_index(f, dy, j)];
                }
            }
        }
        let mut by_cell = Scratch::take(self.rows() * filters);
        for dy in 0..self.m_h {
            let how = Product {
                threaded: true,
                accumulate: dy > 0,
            };
            let w_dy = &rows_of_w[dy * inner * filters..(dy + 1) * inner * filters];
            let rhs = Matrix::new(w_dy, inner, filters, filters, 1);
            matmul_as(how, self.patches(&z, dy), rhs, &mut by_cell);
        }
        let (out_h, out_w) = (self.shape.out_h(), self.shape.out_w());
        let positions = out_h * out_w;
        for_each_sample(out, filters * positions, |b, out_b| {
            let cells_of_b = &by_cell[b * self.cells() * filters..][..self.cells() * filters];
            for (f, plane) in out_b.chunks_exact_mut(positions).enumerate() {
                for (p, value) in plane.iter_mut().enumerate() {
                    let cell = self.cell(p / out_w, p % out_w);
                    *value = cells_of_b[cell * filters + f] + bias[f];
                }
            }
        });
    }

    /// The gradients of the weight and the bias, as [`super::weight_grad`].
    pub(super) fn weight_grad(
        &self,
        x: &[f32],
        out_grad: &[f32],
        weight_grad: &mut [f32],
        bias_grad: &mut [f32],
    ) {
        let (filters, inner) = (self.shape.out_channels, self.inner());
        let (out_h, out_w) = (self.shape.out_h(), self.shape.out_w());
        let positions = out_h * out_w;
        let z = self.space_to_depth(x);
        // dY by cell, [rows, filters]; the dropped cells' gradient is zero.
        let mut by_cell = Scratch::take(self.rows() * filters);
        for_each_sample(&mut by_cell, self.cells() * filters, |b, cells_of_b| {
            cells_of_b.fill(0.0);
            let g_b = &out_grad[b * filters * positions..(b + 1) * filters * positions];
            for (f, plane) in g_b.chunks_exact(positions).enumerate() {
                for (p, &g) in plane.iter().enumerate() {
                    cells_of_b[self.cell(p / out_w, p % out_w) * filters + f] = g;
                }
            }
        });
        // Kernel row dy: dW_dy [inner, filters] = patches_dyᵀ × dY. A product this small
        // with so long an inner size (every cell) splits poorly across threads; the kernel
        // rows are independent, so each runs whole on a thread of its own.
        let mut grads = Scratch::take(self.m_h * inner * filters);
        let by_cell = &by_cell[..];
        let kernel_row = |dy: usize, grad: &mut [f32]| {
            let patches = self.patches(&z, dy);
            let lhs = Matrix::new(patches.data, inner, self.rows(), 1, self.depth());
            let rhs = Matrix::new(by_cell, self.rows(), filters, filters, 1);
            let how = Product {
                threaded: false,
                accumulate: false,
            };
            matmul_as(how, lhs, rhs, grad);
        };
        for_each_sample(&mut grads, inner * filters, kernel_row);
        for f in 0..filters {
            for dy in 0..self.m_h {
                for j in 0..inner {
                    weight_grad[self.weight_index(f, dy, j)] =
                        grads[(dy * inner + j) * filters + f];
                }
            }
        }
        bias_grad.fill(0.0);
        for g_b in out_grad.chunks_exact(filters * positions) {
            for (sum, plane) in bias_grad.iter_mut().zip(g_b.chunks_exact(positions)) {
                *sum += plane.iter().sum::<f32>();
            }
        }
    }
}
