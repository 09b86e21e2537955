#include <catch2/catch.hpp>

#include <wmloco/autodiff/conv.hpp>
#include <wmloco/autodiff/elementwise.hpp>
#include <wmloco/autodiff/finite_diff.hpp>
#include <wmloco/autodiff/reduce.hpp>
#include <wmloco/core/rng.hpp>

#include "support/random.hpp"

using namespace wmloco;
namespace ad = wmloco::autodiff;
using test::normal_matrix;

namespace {
// the textbook definition, one output element at a time
MatX<double> naive_conv(const ad::Conv2dShape& s, const MatX<double>& x, const MatX<double>& w,
                        const MatX<double>& b) {
  const Index oh = s.conv_out_h(), ow = s.conv_out_w();
  MatX<double> y(s.out_channels * oh * ow, x.cols());
  for (Index n = 0; n < x.cols(); ++n)
    for (Index o = 0; o < s.out_channels; ++o)
      for (Index p = 0; p < oh; ++p)
        for (Index q = 0; q < ow; ++q) {
          double acc = b(o, 0);
          for (Index c = 0; c < s.in_channels; ++c)
            for (Index i = 0; i < s.kernel_h; ++i)
              for (Index j = 0; j < s.kernel_w; ++j) {
                const Index h = p * s.stride_h - s.padding_h + i;
                const Index v = q * s.stride_w - s.padding_w + j;
                if (h < 0 || h >= s.height || v < 0 || v >= s.width) continue;
                // PyTorch weight [Cout, Cin, kh, kw] contiguous
                const double wv = w.data()[((o * s.in_channels + c) * s.kernel_h + i) *
                                               s.kernel_w + j];
                acc += wv * x((c * s.height + h) * s.width + v, n);
              }
          y((o * oh + p) * ow + q, n) = acc;
        }
  return y;
}

// scatter form of the transposed convolution: every input pixel adds w · x to a window
MatX<double> naive_conv_transpose(const ad::Conv2dShape& s, const MatX<double>& x,
                                  const MatX<double>& w, const MatX<double>& b) {
  const Index oh = s.transpose_out_h(), ow = s.transpose_out_w();
  MatX<double> y = MatX<double>::Zero(s.out_channels * oh * ow, x.cols());
  for (Index n = 0; n < x.cols(); ++n) {
    for (Index o = 0; o < s.out_channels; ++o)
      y.col(n).segment(o * oh * ow, oh * ow).array() += b(o, 0);
    for (Index c = 0; c < s.in_channels; ++c)
      for (Index p = 0; p < s.height; ++p)
        for (Index q = 0; q < s.width; ++q)
          for (Index o = 0; o < s.out_channels; ++o)
            for (Index i = 0; i < s.kernel_h; ++i)
              for (Index j = 0; j < s.kernel_w; ++j) {
                const Index h = p * s.stride_h - s.padding_h + i;
                const Index v = q * s.stride_w - s.padding_w + j;
                if (h < 0 || h >= oh || v < 0 || v >= ow) continue;
                // PyTorch weight [Cin, Cout, kh, kw] contiguous
                const double wv = w.data()[((c * s.out_channels + o) * s.kernel_h + i) *
                                               s.kernel_w + j];
                y((o * oh + h) * ow + v, n) += wv * x((c * s.height + p) * s.width + q, n);
              }
  }
  return y;
}

const std::vector<ad::Conv2dShape>& shapes() {
  static const std::vector<ad::Conv2dShape> all{
      {.in_channels = 1, .height = 5, .width = 6, .out_channels = 2, .kernel_h = 3,
       .kernel_w = 3},
      {.in_channels = 2, .height = 6, .width = 7, .out_channels = 3, .kernel_h = 4,
       .kernel_w = 4, .stride_h = 2, .stride_w = 2, .padding_h = 1, .padding_w = 1},
      {.in_channels = 3, .height = 5, .width = 4, .out_channels = 2, .kernel_h = 2,
       .kernel_w = 3, .stride_h = 1, .stride_w = 2, .padding_h = 0, .padding_w = 2,
       .output_padding_h = 0, .output_padding_w = 1},
      {.in_channels = 2, .height = 3, .width = 4, .out_channels = 2, .kernel_h = 3,
       .kernel_w = 3, .stride_h = 3, .stride_w = 2, .padding_h = 1, .padding_w = 0,
       .output_padding_h = 2, .output_padding_w = 1},
  };
  return all;
}
}  // namespace

TEST_CASE("conv2d matches the direct definition, across chunk boundaries", "[autodiff][conv]") {
  core::Rng rng(7);
  auto check = [&](const ad::Conv2dShape& s, Index batch) {
    const MatX<double> x = normal_matrix(s.in_channels * s.height * s.width, batch, rng);
    const MatX<double> w =
        normal_matrix(s.in_channels * s.kernel_h * s.kernel_w, s.out_channels, rng);
    const MatX<double> b = normal_matrix(s.out_channels, 1, rng);
    ad::Tape<double> t;
    const auto y = ad::conv2d(t, t.constant(x), t.constant(w), t.constant(b), s);
    const MatX<double> ref = naive_conv(s, x, w, b);
    REQUIRE(t.rows(y) == ref.rows());
    CHECK((t.value(y) - ref).cwiseAbs().maxCoeff() < 1e-11);
  };
  for (const auto& s : shapes()) check(s, 3);
  // the depth-image stage: more samples than one GEMM chunk holds
  const ad::Conv2dShape depth{.in_channels = 1, .height = 18, .width = 32, .out_channels = 16,
                              .kernel_h = 4, .kernel_w = 4, .stride_h = 2, .stride_w = 2,
                              .padding_h = 1, .padding_w = 1};
  REQUIRE(ad::conv_chunk(depth, false, 300) < 300);
  check(depth, 300);
}

TEST_CASE("conv_transpose2d matches the scatter definition, across chunk boundaries",
          "[autodiff][conv]") {
  core::Rng rng(8);
  auto check = [&](const ad::Conv2dShape& s, Index batch) {
    const MatX<double> x = normal_matrix(s.in_channels * s.height * s.width, batch, rng);
    const MatX<double> w =
        normal_matrix(s.out_channels * s.kernel_h * s.kernel_w, s.in_channels, rng);
    const MatX<double> b = normal_matrix(s.out_channels, 1, rng);
    ad::Tape<double> t;
    const auto y = ad::conv_transpose2d(t, t.constant(x), t.constant(w), t.constant(b), s);
    const MatX<double> ref = naive_conv_transpose(s, x, w, b);
    REQUIRE(t.rows(y) == ref.rows());
    CHECK((t.value(y) - ref).cwiseAbs().maxCoeff() < 1e-11);
  };
  for (const auto& s : shapes()) check(s, 3);
  const ad::Conv2dShape up{.in_channels = 16, .height = 9, .width = 16, .out_channels = 1,
                           .kernel_h = 4, .kernel_w = 4, .stride_h = 2, .stride_w = 2,
                           .padding_h = 1, .padding_w = 1};
  REQUIRE(ad::conv_chunk(up, true, 300) < 300);
  check(up, 300);
}

TEST_CASE("conv2d gradients (x, w, b) match central differences", "[autodiff][conv]") {
  core::Rng rng(9);
  for (const auto& s : shapes()) {
    const Index oh = s.conv_out_h(), ow = s.conv_out_w();
    std::vector<MatX<double>> in{
        normal_matrix(s.in_channels * s.height * s.width, 2, rng),
        normal_matrix(s.in_channels * s.kernel_h * s.kernel_w, s.out_channels, rng),
        normal_matrix(s.out_channels, 1, rng), normal_matrix(s.out_channels * oh * ow, 2, rng)};
    const auto r = ad::check_gradients(in, [&](ad::Tape<double>& t, auto v) {
      const auto y = ad::conv2d(t, v[0], v[1], v[2], s);
      return ad::sum(t, ad::mul(t, ad::tanh(t, y), v[3]));
    });
    INFO("input " << r.worst_input << " index " << r.worst_index << ": " << r.worst_analytic
                  << " vs " << r.worst_numeric);
    CHECK(r.ok);
  }
}

TEST_CASE("conv_transpose2d gradients (x, w, b) match central differences", "[autodiff][conv]") {
  core::Rng rng(10);
  for (const auto& s : shapes()) {
    const Index oh = s.transpose_out_h(), ow = s.transpose_out_w();
    std::vector<MatX<double>> in{
        normal_matrix(s.in_channels * s.height * s.width, 2, rng),
        normal_matrix(s.out_channels * s.kernel_h * s.kernel_w, s.in_channels, rng),
        normal_matrix(s.out_channels, 1, rng), normal_matrix(s.out_channels * oh * ow, 2, rng)};
    const auto r = ad::check_gradients(in, [&](ad::Tape<double>& t, auto v) {
      const auto y = ad::conv_transpose2d(t, v[0], v[1], v[2], s);
      return ad::sum(t, ad::mul(t, ad::tanh(t, y), v[3]));
    });
    INFO("input " << r.worst_input << " index " << r.worst_index << ": " << r.worst_analytic
                  << " vs " << r.worst_numeric);
    CHECK(r.ok);
  }
}

TEST_CASE("conv ops without a bias and bad geometry", "[autodiff][conv]") {
  core::Rng rng(11);
  const auto& s = shapes()[1];
  const MatX<double> x = normal_matrix(s.in_channels * s.height * s.width, 2, rng);
  const MatX<double> w =
      normal_matrix(s.in_channels * s.kernel_h * s.kernel_w, s.out_channels, rng);
  ad::Tape<double> t;
  const auto y = ad::conv2d(t, t.constant(x), t.constant(w), ad::Var{}, s);
  const MatX<double> ref = naive_conv(s, x, w, MatX<double>::Zero(s.out_channels, 1));
  CHECK((t.value(y) - ref).cwiseAbs().maxCoeff() < 1e-11);
  auto bad = s;
  bad.stride_h = 0;
  CHECK_THROWS_AS(ad::conv2d(t, t.constant(x), t.constant(w), ad::Var{}, bad), Error);
  auto bad_pad = s;
  bad_pad.output_padding_h = 2;
  CHECK_THROWS_WITH(ad::validate(bad_pad, true), Catch::Contains("output_padding"));
}
