#include <cstring>

#include <catch2/catch.hpp>

#include <wmloco/core/products.hpp>
#include <wmloco/core/rng.hpp>

using namespace wmloco;

namespace {

MatX<float> random_matrix(Index rows, Index cols, std::uint64_t seed) {
  core::Rng rng(seed);
  MatX<float> m(rows, cols);
  rng.fill_uniform(m, -1.0f, 1.0f);
  return m;
}

bool same_bits(const MatX<float>& a, const MatX<float>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * std::size_t(a.size())) == 0;
}

// the forms of the networks: W·X (by columns), dY·Xᵀ (rows ≥ cols: by rows), Wᵀ·dY, accumulated
struct Products {
  MatX<float> forward, weight_grad, input_grad;
};

Products run(const MatX<float>& w, const MatX<float>& x, const MatX<float>& dy, int threads,
             bool deterministic) {
  const int saved = Eigen::nbThreads();
  Eigen::setNbThreads(threads);
  Products p;
  {
    const core::DeterministicProducts scope(deterministic);
    p.forward.resize(w.rows(), x.cols());
    core::gemm(p.forward, w, x);
    p.weight_grad = MatX<float>::Ones(w.rows(), w.cols());
    core::gemm_add(p.weight_grad, dy, x.transpose());
    p.input_grad.resize(x.rows(), x.cols());
    core::gemm(p.input_grad, w.transpose(), dy);
  }
  Eigen::setNbThreads(saved);
  return p;
}

}  // namespace

TEST_CASE("deterministic products: the same bits on 1, 2 and 3 threads, the plain product's values",
          "[core][products][threads]") {
  // a layer of 300 outputs over 1 000 samples of 700 features: long inner dimensions, several
  // blocks each way, a narrower last block
  const MatX<float> w = random_matrix(300, 700, 1), x = random_matrix(700, 1000, 2),
                    dy = random_matrix(300, 1000, 3);
  const Products one = run(w, x, dy, 1, true);
  for (int threads : {2, 3}) {
    INFO(threads << " threads");
    const Products many = run(w, x, dy, threads, true);
    CHECK(same_bits(many.forward, one.forward));
    CHECK(same_bits(many.weight_grad, one.weight_grad));
    CHECK(same_bits(many.input_grad, one.input_grad));
  }
  // the same products as Eigen's, to rounding
  const MatX<float> forward = w * x;
  const MatX<float> weight_grad = MatX<float>::Ones(300, 700) + dy * x.transpose();
  const MatX<float> input_grad = w.transpose() * dy;
  CHECK((one.forward - forward).cwiseAbs().maxCoeff() < 1e-3f);
  CHECK((one.weight_grad - weight_grad).cwiseAbs().maxCoeff() < 1e-3f);
  CHECK((one.input_grad - input_grad).cwiseAbs().maxCoeff() < 1e-3f);
  // Eigen's threaded GEMM alone rounds by its thread count: what the mode is for
  const Products plain1 = run(w, x, dy, 1, false), plain2 = run(w, x, dy, 2, false);
  if (same_bits(plain1.weight_grad, plain2.weight_grad) && same_bits(plain1.forward, plain2.forward))
    WARN("Eigen's own products agreed on 1 and 2 threads here (no OpenMP?): nothing to compare");
}

TEST_CASE("deterministic products: the scope restores Eigen's threads and does not nest",
          "[core][products]") {
  const int saved = Eigen::nbThreads();
  Eigen::setNbThreads(2);
  const int threads = Eigen::nbThreads();  // 1 without OpenMP
  {
    const core::DeterministicProducts outer(true);
    CHECK(Eigen::nbThreads() == 1);
    CHECK(core::detail::deterministic_threads == threads);
    {
      const core::DeterministicProducts inner(true);  // already on: changes nothing
      CHECK(core::detail::deterministic_threads == threads);
    }
    CHECK(core::detail::deterministic_threads == threads);
    CHECK(Eigen::nbThreads() == 1);
  }
  CHECK(core::detail::deterministic_threads == 0);
  CHECK(Eigen::nbThreads() == threads);
  {
    const core::DeterministicProducts off(false);
    CHECK(Eigen::nbThreads() == threads);
    CHECK(core::detail::deterministic_threads == 0);
  }
  Eigen::setNbThreads(saved);
}

TEST_CASE("gemm takes any operand form: blocks, transposes, row-major and strided results",
          "[core][products]") {
  // every form goes through the same column-major products; each must equal Eigen's own
  // product of the same expressions, in the plain mode and in the deterministic one's blocks
  const MatX<float> a = random_matrix(300, 200, 4), b = random_matrix(200, 260, 5);
  auto near = [](const auto& x, const auto& y) {
    return x.rows() == y.rows() && x.cols() == y.cols() && (x - y).cwiseAbs().maxCoeff() < 1e-3f;
  };
  for (bool deterministic : {false, true}) {
    INFO("deterministic " << deterministic);
    const core::DeterministicProducts scope(deterministic);
    MatX<float> resized;  // a plain result is resized, as by Eigen's assignment
    core::gemm(resized, a, b);
    CHECK(near(resized, MatX<float>(a * b)));
    MatX<float> tt(260, 300);  // both operands transposed
    core::gemm(tt, b.transpose(), a.transpose());
    CHECK(near(tt, MatX<float>(b.transpose() * a.transpose())));
    MatX<float> tall(200, 150);  // a transposed operand cut into blocks of rows
    core::gemm(tall, a.transpose(), a.leftCols(150));
    CHECK(near(tall, MatX<float>(a.transpose() * a.leftCols(150))));
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major(300, 260);
    row_major.setOnes();
    core::gemm_add(row_major, a, b);
    CHECK(near(MatX<float>(row_major), MatX<float>(MatX<float>::Ones(300, 260) + a * b)));
    MatX<float> blocks = MatX<float>::Zero(310, 270);  // blocks of rows and columns
    core::gemm(blocks.block(5, 7, 150, 200), a.middleRows(20, 150), b.middleCols(10, 200));
    CHECK(near(MatX<float>(blocks.block(5, 7, 150, 200)),
               MatX<float>(a.middleRows(20, 150) * b.middleCols(10, 200))));
    CHECK(blocks.col(0).isZero());
    MatX<float> strided = MatX<float>::Zero(4, 260);  // a row: stride 4 between its elements
    core::gemm_add(strided.row(2), a.row(3), b);
    CHECK(near(MatX<float>(strided.row(2)), MatX<float>(a.row(3) * b)));
    CHECK(strided.row(1).isZero());
    MatX<float> scaled(300, 260);  // an expression operand, evaluated first
    core::gemm(scaled, 2.0f * a, b.array().abs().matrix());
    CHECK(near(scaled, MatX<float>(2.0f * a * b.array().abs().matrix())));
  }
}
