#pragma once
/// \file 2-D convolution and transposed convolution on the tape, PyTorch semantics.
///
/// Layout: a column of x holds one sample, C × H × W flattened as PyTorch's contiguous NCHW per
/// sample (index c·H·W + h·W + w). Weights are PyTorch's contiguous memory seen as a
/// column-major matrix: Conv2d [Cout, Cin, kh, kw] is [Cin·kh·kw × Cout], ConvTranspose2d
/// [Cin, Cout, kh, kw] is [Cout·kh·kw × Cin]. Biases are [channels_out × 1].
///
/// Both ops are im2col + one GEMM per chunk of samples: the patches of a chunk form a matrix
/// P [chunk·OH·OW × Cin·kh·kw] (built from the image in place of the forward's input, or of the
/// transposed op's output), so a convolution is P·W and its adjoint is a col2im of (G·Wᵀ). The
/// transposed convolution is exactly the adjoint of the convolution with its roles swapped.

#include <algorithm>
#include <cstring>

#include <wmloco/autodiff/tape.hpp>
#include <wmloco/core/products.hpp>

namespace wmloco::autodiff {

/// The geometry of one convolution (the same for `conv2d` and `conv_transpose2d`).
/// For conv2d, out = (in + 2·padding − kernel) / stride + 1 per axis; for conv_transpose2d,
/// out = (in − 1)·stride − 2·padding + kernel + output_padding (PyTorch's formulas).
struct Conv2dShape {
  Index in_channels = 1;   ///< Cin
  Index height = 1;        ///< H of the input image
  Index width = 1;         ///< W of the input image
  Index out_channels = 1;  ///< Cout
  Index kernel_h = 1, kernel_w = 1;
  Index stride_h = 1, stride_w = 1;
  Index padding_h = 0, padding_w = 0;
  Index output_padding_h = 0, output_padding_w = 0;  ///< conv_transpose2d only; < stride

  Index conv_out_h() const { return (height + 2 * padding_h - kernel_h) / stride_h + 1; }
  Index conv_out_w() const { return (width + 2 * padding_w - kernel_w) / stride_w + 1; }
  Index transpose_out_h() const {
    return (height - 1) * stride_h - 2 * padding_h + kernel_h + output_padding_h;
  }
  Index transpose_out_w() const {
    return (width - 1) * stride_w - 2 * padding_w + kernel_w + output_padding_w;
  }
};

/// Throws `wmloco::Error` naming the field when the geometry is not a valid convolution.
/// \param transposed check the conv_transpose2d constraints (output_padding < stride)
inline void validate(const Conv2dShape& s, bool transposed) {
  WMLOCO_REQUIRE(s.in_channels > 0 && s.out_channels > 0, "Conv2dShape: channels must be > 0, got ",
                 s.in_channels, " -> ", s.out_channels);
  WMLOCO_REQUIRE(s.height > 0 && s.width > 0, "Conv2dShape: image ", s.height, "x", s.width);
  WMLOCO_REQUIRE(s.kernel_h > 0 && s.kernel_w > 0, "Conv2dShape: kernel ", s.kernel_h, "x",
                 s.kernel_w);
  WMLOCO_REQUIRE(s.stride_h > 0 && s.stride_w > 0, "Conv2dShape: stride ", s.stride_h, "x",
                 s.stride_w);
  WMLOCO_REQUIRE(s.padding_h >= 0 && s.padding_w >= 0, "Conv2dShape: padding ", s.padding_h,
                 "x", s.padding_w);
  if (transposed) {
    WMLOCO_REQUIRE(s.output_padding_h >= 0 && s.output_padding_h < s.stride_h &&
                       s.output_padding_w >= 0 && s.output_padding_w < s.stride_w,
                   "Conv2dShape: output_padding ", s.output_padding_h, "x", s.output_padding_w,
                   " must be in [0, stride)");
    WMLOCO_REQUIRE(s.transpose_out_h() > 0 && s.transpose_out_w() > 0,
                   "Conv2dShape: empty transposed output ", s.transpose_out_h(), "x",
                   s.transpose_out_w());
  } else {
    WMLOCO_REQUIRE(s.height + 2 * s.padding_h >= s.kernel_h &&
                       s.width + 2 * s.padding_w >= s.kernel_w,
                   "Conv2dShape: kernel ", s.kernel_h, "x", s.kernel_w, " larger than the padded ",
                   s.height, "x", s.width, " image");
  }
}

namespace detail {

/// The patch geometry shared by both directions: an image C × H × W and a patch grid OH × OW.
struct PatchGeometry {
  Index channels, height, width, grid_h, grid_w, kh, kw, sh, sw, ph, pw;
  Index patch() const { return channels * kh * kw; }
  Index grid() const { return grid_h * grid_w; }
  Index image() const { return channels * height * width; }
};

/// P(b·grid + p, (c, i, j)) = image_b(c, oh·sh − ph + i, ow·sw − pw + j), zero outside.
/// \param images [image × chunk] \param patches [chunk·grid × patch], column-major
template <Scalar S>
void im2col(const PatchGeometry& g, const S* images, Index chunk, S* patches) {
  const Index rows = chunk * g.grid();
  for (Index c = 0; c < g.channels; ++c)
    for (Index i = 0; i < g.kh; ++i)
      for (Index j = 0; j < g.kw; ++j) {
        S* col = patches + ((c * g.kh + i) * g.kw + j) * rows;
        for (Index b = 0; b < chunk; ++b) {
          const S* img = images + b * g.image() + c * g.height * g.width;
          S* out = col + b * g.grid();
          for (Index oh = 0; oh < g.grid_h; ++oh) {
            const Index h = oh * g.sh - g.ph + i;
            S* row = out + oh * g.grid_w;
            if (h < 0 || h >= g.height) {
              std::fill_n(row, g.grid_w, S(0));
              continue;
            }
            const S* src = img + h * g.width;
            for (Index ow = 0; ow < g.grid_w; ++ow) {
              const Index w = ow * g.sw - g.pw + j;
              row[ow] = (w >= 0 && w < g.width) ? src[w] : S(0);
            }
          }
        }
      }
}

/// The adjoint of im2col: image_b(c, h, w) += Σ of the patch entries that read it.
template <Scalar S>
void col2im_add(const PatchGeometry& g, const S* patches, Index chunk, S* images) {
  const Index rows = chunk * g.grid();
  for (Index c = 0; c < g.channels; ++c)
    for (Index i = 0; i < g.kh; ++i)
      for (Index j = 0; j < g.kw; ++j) {
        const S* col = patches + ((c * g.kh + i) * g.kw + j) * rows;
        for (Index b = 0; b < chunk; ++b) {
          S* img = images + b * g.image() + c * g.height * g.width;
          const S* in = col + b * g.grid();
          for (Index oh = 0; oh < g.grid_h; ++oh) {
            const Index h = oh * g.sh - g.ph + i;
            if (h < 0 || h >= g.height) continue;
            S* dst = img + h * g.width;
            const S* row = in + oh * g.grid_w;
            for (Index ow = 0; ow < g.grid_w; ++ow) {
              const Index w = ow * g.sw - g.pw + j;
              if (w >= 0 && w < g.width) dst[w] += row[ow];
            }
          }
        }
      }
}

/// Grid-major [chunk·grid × channels] ↔ sample-major [channels·grid × chunk] (NCHW columns).
template <Scalar S>
void grid_to_columns(const S* grid_major, Index grid, Index channels, Index chunk, S* columns,
                     bool accumulate) {
  const Index rows = chunk * grid;
  for (Index b = 0; b < chunk; ++b)
    for (Index c = 0; c < channels; ++c) {
      const S* src = grid_major + c * rows + b * grid;
      S* dst = columns + b * channels * grid + c * grid;
      if (accumulate) {
        for (Index p = 0; p < grid; ++p) dst[p] += src[p];
      } else {
        std::memcpy(dst, src, static_cast<std::size_t>(grid) * sizeof(S));
      }
    }
}
template <Scalar S>
void columns_to_grid(const S* columns, Index grid, Index channels, Index chunk, S* grid_major) {
  const Index rows = chunk * grid;
  for (Index b = 0; b < chunk; ++b)
    for (Index c = 0; c < channels; ++c)
      std::memcpy(grid_major + c * rows + b * grid, columns + b * channels * grid + c * grid,
                  static_cast<std::size_t>(grid) * sizeof(S));
}

/// Samples per chunk: enough rows for an efficient GEMM, small enough to stay in cache.
inline Index conv_chunk(const PatchGeometry& g, Index cols_other, Index batch) {
  const Index per_sample = g.grid() * std::max(g.patch(), cols_other);
  return std::clamp<Index>((Index(1) << 18) / std::max<Index>(per_sample, 1), 1, batch);
}

/// Everything a conv node needs again in backward, stored at the front of its aux buffer.
struct ConvSaved {
  PatchGeometry geom;
  Index grid_channels;  ///< channels of the patch-grid side (Cout of conv, Cin of transposed)
  Index chunk;
};

template <Scalar S>
ConvSaved saved(const Node<S>& n) {
  ConvSaved s{};
  std::memcpy(&s, static_cast<const void*>(n.aux), sizeof(ConvSaved));
  return s;
}

/// aux = [ConvSaved | patches chunk·grid × patch | grid-major chunk·grid × grid_channels]
template <Scalar S>
S* conv_setup(Tape<S>& t, Var y, const ConvSaved& s) {
  const Index header = (static_cast<Index>(sizeof(ConvSaved)) + Index(sizeof(S)) - 1) /
                       Index(sizeof(S));
  const Index rows = s.chunk * s.geom.grid();
  const Index n = header + rows * s.geom.patch() + rows * s.grid_channels;
  auto& node = t.node(y);
  node.aux = t.alloc(n);
  node.aux_size = n;
  std::memcpy(static_cast<void*>(node.aux), &s, sizeof(ConvSaved));
  return node.aux + header;
}
template <Scalar S>
S* conv_scratch(const Node<S>& n) {
  const Index header = (static_cast<Index>(sizeof(ConvSaved)) + Index(sizeof(S)) - 1) /
                       Index(sizeof(S));
  return n.aux + header;
}

// conv2d: the image is x, the grid is y; P·W gives y in grid-major order
template <Scalar S>
void conv2d_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const ConvSaved s = saved(n);
  const Var x{n.in[0]}, w{n.in[1]}, b{n.in[2]};
  const Index batch = n.cols, grid = s.geom.grid(), cout = s.grid_channels;
  S* patches = conv_scratch(n);
  S* gm = patches + s.chunk * grid * s.geom.patch();
  const auto wv = t.value(w);
  const bool dx = t.requires_grad(x), dw = t.requires_grad(w);
  if (b.valid() && t.requires_grad(b)) {
    const ConstMatMap<S> g(n.grad, grid, cout * batch);
    t.grad(b).col(0) += g.colwise().sum().reshaped(cout, batch).rowwise().sum();
  }
  if (!dx && !dw) return;
  for (Index b0 = 0; b0 < batch; b0 += s.chunk) {
    const Index c = std::min(s.chunk, batch - b0);
    const Index rows = c * grid;
    columns_to_grid(n.grad + b0 * cout * grid, grid, cout, c, gm);
    const ConstMatMap<S> gmat(gm, rows, cout);
    if (dw) {
      im2col(s.geom, t.value(x).data() + b0 * s.geom.image(), c, patches);
      core::gemm_add(t.grad(w), ConstMatMap<S>(patches, rows, s.geom.patch()).transpose(), gmat);
    }
    if (dx) {
      core::gemm(MatMap<S>(patches, rows, s.geom.patch()), gmat, wv.transpose());
      col2im_add(s.geom, patches, c, t.grad(x).data() + b0 * s.geom.image());
    }
  }
}

// conv_transpose2d: the grid is x, the image is y; (X·Wᵀ) col2im'd gives y
template <Scalar S>
void conv_transpose2d_backward(Tape<S>& t, std::int32_t self) {
  auto& n = t.node(self);
  const ConvSaved s = saved(n);
  const Var x{n.in[0]}, w{n.in[1]}, b{n.in[2]};
  const Index batch = n.cols, grid = s.geom.grid(), cin = s.grid_channels;
  const Index hw = s.geom.height * s.geom.width;
  S* patches = conv_scratch(n);
  S* gm = patches + s.chunk * grid * s.geom.patch();
  const auto wv = t.value(w);
  const bool dx = t.requires_grad(x), dw = t.requires_grad(w);
  if (b.valid() && t.requires_grad(b)) {
    const ConstMatMap<S> g(n.grad, hw, s.geom.channels * batch);
    t.grad(b).col(0) += g.colwise().sum().reshaped(s.geom.channels, batch).rowwise().sum();
  }
  if (!dx && !dw) return;
  for (Index b0 = 0; b0 < batch; b0 += s.chunk) {
    const Index c = std::min(s.chunk, batch - b0);
    const Index rows = c * grid;
    im2col(s.geom, n.grad + b0 * s.geom.image(), c, patches);
    const ConstMatMap<S> pmat(patches, rows, s.geom.patch());
    if (dw) {
      columns_to_grid(t.value(x).data() + b0 * cin * grid, grid, cin, c, gm);
      core::gemm_add(t.grad(w), pmat.transpose(), ConstMatMap<S>(gm, rows, cin));
    }
    if (dx) {
      core::gemm(MatMap<S>(gm, rows, cin), pmat, wv);
      grid_to_columns(gm, grid, cin, c, t.grad(x).data() + b0 * cin * grid, true);
    }
  }
}

}  // namespace detail

/// The patch geometry of conv2d (image = input) or conv_transpose2d (image = output).
inline detail::PatchGeometry patch_geometry(const Conv2dShape& s, bool transposed) {
  if (transposed)
    return {s.out_channels, s.transpose_out_h(), s.transpose_out_w(), s.height, s.width,
            s.kernel_h, s.kernel_w, s.stride_h, s.stride_w, s.padding_h, s.padding_w};
  return {s.in_channels, s.height, s.width, s.conv_out_h(), s.conv_out_w(), s.kernel_h,
          s.kernel_w, s.stride_h, s.stride_w, s.padding_h, s.padding_w};
}

/// Samples per GEMM chunk of a batch (what the scratch of the forward functions is sized for).
inline Index conv_chunk(const Conv2dShape& s, bool transposed, Index batch) {
  const auto g = patch_geometry(s, transposed);
  return detail::conv_chunk(g, transposed ? s.in_channels : s.out_channels, batch);
}

/// Scalars of scratch `conv2d_forward` / `conv_transpose2d_forward` need at this batch.
inline Index conv_scratch_size(const Conv2dShape& s, bool transposed, Index batch) {
  const auto g = patch_geometry(s, transposed);
  const Index rows = conv_chunk(s, transposed, batch) * g.grid();
  return rows * (g.patch() + (transposed ? s.in_channels : s.out_channels));
}

/// conv2d without a tape (inference): y = conv(x, w) + b, in caller storage.
/// \param x [Cin·H·W × batch] \param w [Cin·kh·kw × Cout] \param b Cout scalars or null
/// \param y [Cout·OH·OW × batch] \param scratch `conv_scratch_size(shape, false, batch)` scalars
template <Scalar S>
void conv2d_forward(const Conv2dShape& shape, const S* x, const S* w, const S* b, Index batch,
                    S* y, S* scratch) {
  const auto g = patch_geometry(shape, false);
  const Index cout = shape.out_channels;
  const Index chunk = conv_chunk(shape, false, batch);
  S* patches = scratch;
  S* gm = patches + chunk * g.grid() * g.patch();
  const ConstMatMap<S> wv(w, g.patch(), cout);
  for (Index b0 = 0; b0 < batch; b0 += chunk) {
    const Index c = std::min(chunk, batch - b0);
    const Index rows = c * g.grid();
    detail::im2col(g, x + b0 * g.image(), c, patches);
    core::gemm(MatMap<S>(gm, rows, cout), ConstMatMap<S>(patches, rows, g.patch()), wv);
    detail::grid_to_columns(gm, g.grid(), cout, c, y + b0 * cout * g.grid(), false);
  }
  if (b != nullptr) {
    MatMap<S> ym(y, g.grid(), cout * batch);
    for (Index k = 0; k < cout * batch; ++k) ym.col(k).array() += b[k % cout];
  }
}

/// conv_transpose2d without a tape (inference), in caller storage.
/// \param x [Cin·H·W × batch] \param w [Cout·kh·kw × Cin] \param b Cout scalars or null
/// \param y [Cout·OH·OW × batch] \param scratch `conv_scratch_size(shape, true, batch)` scalars
template <Scalar S>
void conv_transpose2d_forward(const Conv2dShape& shape, const S* x, const S* w, const S* b,
                              Index batch, S* y, S* scratch) {
  const auto g = patch_geometry(shape, true);
  const Index cin = shape.in_channels, cout = shape.out_channels;
  const Index chunk = conv_chunk(shape, true, batch);
  S* patches = scratch;
  S* gm = patches + chunk * g.grid() * g.patch();
  const ConstMatMap<S> wv(w, g.patch(), cin);
  std::fill_n(y, g.image() * batch, S(0));
  for (Index b0 = 0; b0 < batch; b0 += chunk) {
    const Index c = std::min(chunk, batch - b0);
    const Index rows = c * g.grid();
    detail::columns_to_grid(x + b0 * cin * g.grid(), g.grid(), cin, c, gm);
    core::gemm(MatMap<S>(patches, rows, g.patch()), ConstMatMap<S>(gm, rows, cin), wv.transpose());
    detail::col2im_add(g, patches, c, y + b0 * g.image());
  }
  if (b != nullptr) {
    MatMap<S> ym(y, shape.transpose_out_h() * shape.transpose_out_w(), cout * batch);
    for (Index k = 0; k < cout * batch; ++k) ym.col(k).array() += b[k % cout];
  }
}

/// 2-D convolution (PyTorch `conv2d`, cross-correlation, zero padding).
/// \param x [Cin·H·W × batch], NCHW per column
/// \param w [Cin·kh·kw × Cout] (PyTorch's [Cout, Cin, kh, kw] memory)
/// \param b [Cout × 1], or an invalid Var for no bias
/// \return [Cout·OH·OW × batch] with OH, OW from `Conv2dShape::conv_out_h/w`
template <Scalar S>
Var conv2d(Tape<S>& t, Var x, Var w, Var b, const Conv2dShape& shape) {
  validate(shape, false);
  const auto g = patch_geometry(shape, false);
  const Index cout = shape.out_channels, batch = t.cols(x);
  WMLOCO_CHECK_SIZE(t.rows(x), g.image(), "conv2d: x rows (Cin·H·W)");
  WMLOCO_CHECK_SIZE(t.rows(w), g.patch(), "conv2d: w rows (Cin·kh·kw)");
  WMLOCO_CHECK_SIZE(t.cols(w), cout, "conv2d: w cols (Cout)");
  if (b.valid()) WMLOCO_CHECK_SIZE(t.rows(b), cout, "conv2d: b rows (Cout)");
  const Var y = b.valid()
                    ? t.push(&detail::conv2d_backward<S>, cout * g.grid(), batch, {x, w, b})
                    : t.push(&detail::conv2d_backward<S>, cout * g.grid(), batch, {x, w});
  const detail::ConvSaved s{g, cout, conv_chunk(shape, false, batch)};
  S* scratch = detail::conv_setup(t, y, s);
  conv2d_forward<S>(shape, t.value(x).data(), t.value(w).data(),
                    b.valid() ? t.value(b).data() : nullptr, batch, t.value(y).data(), scratch);
  return y;
}

/// 2-D transposed convolution (PyTorch `conv_transpose2d`), the adjoint of conv2d.
/// \param x [Cin·H·W × batch], NCHW per column
/// \param w [Cout·kh·kw × Cin] (PyTorch's [Cin, Cout, kh, kw] memory)
/// \param b [Cout × 1], or an invalid Var for no bias
/// \return [Cout·OH·OW × batch] with OH, OW from `Conv2dShape::transpose_out_h/w`
template <Scalar S>
Var conv_transpose2d(Tape<S>& t, Var x, Var w, Var b, const Conv2dShape& shape) {
  validate(shape, true);
  const auto g = patch_geometry(shape, true);
  const Index cin = shape.in_channels, cout = shape.out_channels, batch = t.cols(x);
  WMLOCO_CHECK_SIZE(t.rows(x), cin * g.grid(), "conv_transpose2d: x rows (Cin·H·W)");
  WMLOCO_CHECK_SIZE(t.rows(w), g.patch(), "conv_transpose2d: w rows (Cout·kh·kw)");
  WMLOCO_CHECK_SIZE(t.cols(w), cin, "conv_transpose2d: w cols (Cin)");
  if (b.valid()) WMLOCO_CHECK_SIZE(t.rows(b), cout, "conv_transpose2d: b rows (Cout)");
  const Var y =
      b.valid() ? t.push(&detail::conv_transpose2d_backward<S>, g.image(), batch, {x, w, b})
                : t.push(&detail::conv_transpose2d_backward<S>, g.image(), batch, {x, w});
  const detail::ConvSaved s{g, cin, conv_chunk(shape, true, batch)};
  S* scratch = detail::conv_setup(t, y, s);
  conv_transpose2d_forward<S>(shape, t.value(x).data(), t.value(w).data(),
                              b.valid() ? t.value(b).data() : nullptr, batch,
                              t.value(y).data(), scratch);
  return y;
}

}  // namespace wmloco::autodiff
