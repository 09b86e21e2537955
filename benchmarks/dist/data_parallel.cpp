// Data-parallel training throughput: the default WM-LOCO iteration (G1 on the reference stepper,
// flat + stairs grid, T = 24 steps, 5 epochs of 4 minibatches) of N envs in total, on the ranks
// this process was started with (`mpirun -np K`, each rank N/K envs) and `threads` threads per
// rank. One warm-up iteration, then `iterations` timed ones (the medians are reported). Prints
// one JSON line per configuration: iteration samples/s (T·N / iteration time), update
// samples/s (T·N·epochs / update time), and the time inside the collectives (allreduces of the
// gradients and the statistics, including the wait for the slowest rank) as a share of the
// iteration. With K > 1 it then times the gradient allreduce alone (bytes, seconds) and a
// one-double allreduce (the latency), the inputs of docs/distributed.md's scaling estimate.
// benchmarks/dist/run.sh runs the 1 rank × 1 thread, 1 × 2 and 2 × 1 configurations.
//
// WMLOCO_BALANCED_RANKS=1 sets ppo.balanced_ranks (equal parts of every rank's envs per
// minibatch).
//
// usage: [mpirun -np K] wmloco_bench_dist_data_parallel N THREADS [ITERATIONS=2]
// anchors: mpi
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <wmloco/wmloco.hpp>
#if WMLOCO_HAVE_MPI
#include <wmloco/dist/mpi.hpp>
#endif

#include "support/bench.hpp"

using namespace wmloco;

namespace {

using clock_type = std::chrono::steady_clock;

// forwards to another communicator, adding up the time and bytes of its allreduces
class TimedCommunicator final : public core::Communicator {
 public:
  explicit TimedCommunicator(const core::Communicator& inner) : inner_(inner) {}
  int rank() const override { return inner_.rank(); }
  int size() const override { return inner_.size(); }
  void allreduce_sum(std::span<float> d) const override { timed(d.size_bytes(), [&] { inner_.allreduce_sum(d); }); }
  void allreduce_sum(std::span<double> d) const override { timed(d.size_bytes(), [&] { inner_.allreduce_sum(d); }); }
  std::vector<std::byte> allgather_bytes(std::span<const std::byte> local) const override {
    return inner_.allgather_bytes(local);
  }
  void broadcast(std::span<std::byte> data, int root) const override { inner_.broadcast(data, root); }
  void barrier() const override { inner_.barrier(); }
  mutable double seconds = 0, bytes = 0;
  mutable long calls = 0;

 private:
  template <class Fn>
  void timed(std::size_t n, Fn&& fn) const {
    const auto t0 = clock_type::now();
    fn();
    seconds += std::chrono::duration<double>(clock_type::now() - t0).count();
    bytes += double(n);
    ++calls;
  }
  const core::Communicator& inner_;
};

int run(const core::Communicator& world, Index n, int threads, int iterations) {
  const int ranks = world.size();
  WMLOCO_REQUIRE(n % ranks == 0, "N = ", n, " does not divide into ", ranks, " ranks");
  Eigen::setNbThreads(1);
  env::Config ec;
  ec.num_envs = n / ranks;
  ec.threads = threads;
  ec.terrain.world.columns = {terrain::TerrainClass::flat, terrain::TerrainClass::stairs};
  if (ranks > 1) ec.seed = core::mix64(ec.seed ^ core::mix64(std::uint64_t(world.rank())));
  sim::G1Config gc;
  gc.body_collisions = true;
  const sim::G1 g1 = sim::load_g1(gc);
  sim::ReferenceSim sim(g1, sim::ReferenceSimConfig{ec.num_envs, 4, threads});
  env::LocomotionTask<sim::ReferenceSim, float> task(ec, sim);
  agent::Config ac;  // the default WM-LOCO agent and PPO settings
  const char* balanced = std::getenv("WMLOCO_BALANCED_RANKS");
  ac.ppo.balanced_ranks = balanced != nullptr && std::string(balanced) == "1";
  train::Config tc;
  tc.iterations = iterations + 1;
  tc.run_dir = (std::filesystem::temp_directory_path() / "wmloco_bench_data_parallel").string();
  tc.gemm_threads = threads;
  const TimedCommunicator comm(world);
  train::Runner runner(tc, ac, task, amp::make_library({amp::make_walking_clip()}), comm);
  runner.step();  // warm-up: first touch of the rollout and optimiser buffers
  std::vector<double> iteration_s, learning_s, collection_s, share;
  double bytes = 0;
  long calls = 0;
  for (int i = 0; i < iterations; ++i) {
    comm.seconds = comm.bytes = 0;
    comm.calls = 0;
    world.barrier();
    const auto t0 = clock_type::now();
    const auto l = runner.step();
    const double s = std::chrono::duration<double>(clock_type::now() - t0).count();
    // the slowest rank's figures: the iteration ends for all when it ends for it
    iteration_s.push_back(s);
    learning_s.push_back(l.learning_s);
    collection_s.push_back(l.collection_s);
    share.push_back(comm.seconds / s);
    bytes = comm.bytes;
    calls = comm.calls;
  }
  const double it = bench::detail::median(iteration_s), learn = bench::detail::median(learning_s);
  const double steps = double(runner.steps_per_iteration());
  const double grad_bytes = double(runner.model().arena.size()) * sizeof(float);
  if (world.rank() == 0) {
    std::printf("{\"benchmark\": \"data_parallel\", \"case\": \"N%ld_ranks%d_threads%d\", "
                "\"iteration_s\": %.4g, \"collection_s\": %.4g, \"learning_s\": %.4g, "
                "\"samples_per_s\": %.5g, \"update_samples_per_s\": %.5g, "
                "\"collective_share\": %.4f, \"collective_bytes_per_iteration\": %.4g, "
                "\"collective_calls_per_iteration\": %ld, \"gradient_bytes\": %.6g, "
                "\"balanced_ranks\": %s}\n",
                long(n), ranks, threads, it, bench::detail::median(collection_s), learn,
                steps / it, steps * double(ac.ppo.learning_epochs) / learn,
                bench::detail::median(share), bytes, calls, grad_bytes,
                ac.ppo.balanced_ranks ? "true" : "false");
    std::fflush(stdout);
  }
  if (ranks > 1) {  // the collectives alone, after a barrier: bandwidth and latency
    VecX<float> grads = VecX<float>::Ones(runner.model().arena.size());
    double one = 1;
    auto time = [&](auto&& fn, int reps) {
      world.barrier();
      const auto t0 = clock_type::now();
      for (int r = 0; r < reps; ++r) fn();
      return std::chrono::duration<double>(clock_type::now() - t0).count() / reps;
    };
    const double grad_s = time([&] { world.allreduce_sum(grads); }, 20);
    const double latency_s = time([&] { world.allreduce_sum(std::span<double>(&one, 1)); }, 1000);
    if (world.rank() == 0)
      std::printf("{\"benchmark\": \"allreduce\", \"ranks\": %d, \"gradient_bytes\": %.6g, "
                  "\"gradient_s\": %.4g, \"one_double_s\": %.4g}\n",
                  ranks, grad_bytes, grad_s, latency_s);
  }
  if (world.rank() == 0) std::filesystem::remove_all(tc.run_dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: [mpirun -np K] %s N THREADS [ITERATIONS=2]\n", argv[0]);
    return 2;
  }
  const Index n = std::atol(argv[1]);
  const int threads = std::atoi(argv[2]), iterations = argc > 3 ? std::atoi(argv[3]) : 2;
#if WMLOCO_HAVE_MPI
  if (dist::launched_by_mpi()) {
    const dist::MpiCommunicator world(argc, argv);
    try {
      return run(world, n, threads, iterations);
    } catch (const std::exception& e) {
      world.abort_after("wmloco_bench_dist_data_parallel", e);
    }
  }
#endif
  return run(core::single_process(), n, threads, iterations);
}
