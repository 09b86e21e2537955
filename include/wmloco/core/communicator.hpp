#pragma once
/// \file The collective operations of data-parallel training, behind one small interface: a
/// run of K processes (ranks) each holding N/K of the envs reduces its gradients, normaliser
/// statistics and logged scalars through a `Communicator`. The base class is the single process
/// (K = 1: every operation leaves its data as it is), so the core code calls it unconditionally
/// and a one-process run computes exactly what it computed before the interface existed. The
/// MPI implementation is `wmloco/dist/mpi.hpp`, an optional part (CMake target wmloco::mpi).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include <wmloco/core/eigen.hpp>

namespace wmloco::core {

class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const { return 0; }
  virtual int size() const { return 1; }
  /// Elementwise sums over the ranks, in place; every rank gets the same result.
  virtual void allreduce_sum(std::span<float>) const {}
  virtual void allreduce_sum(std::span<double>) const {}
  /// Every rank's `local` bytes (the same length on each), concatenated in rank order.
  virtual std::vector<std::byte> allgather_bytes(std::span<const std::byte> local) const {
    return {local.begin(), local.end()};
  }
  /// Rank `root`'s bytes into every rank's `data`.
  virtual void broadcast(std::span<std::byte>, int /*root*/) const {}
  virtual void barrier() const {}

  /// Every rank's `local` values (the same count on each), concatenated in rank order.
  template <class T>
  std::vector<T> allgather(std::span<const T> local) const {
    const auto bytes = allgather_bytes(std::as_bytes(local));
    std::vector<T> out(bytes.size() / sizeof(T));
    // memcpy of null pointers is undefined even for 0 bytes (UBSan), and empty vectors hold null
    if (!bytes.empty()) std::memcpy(out.data(), bytes.data(), bytes.size());
    return out;
  }
  template <class T>
  std::vector<T> allgather(const T& local) const {
    return allgather(std::span<const T>(&local, 1));
  }

  bool single() const { return size() == 1; }
  double sum(double local) const {
    allreduce_sum(std::span<double>(&local, 1));
    return local;
  }
  /// Whether any rank passes true (a stop request that all ranks must obey together).
  bool any(bool local) const { return sum(local ? 1.0 : 0.0) > 0; }
  template <class Derived>
  void allreduce_sum(Eigen::PlainObjectBase<Derived>& m) const {
    allreduce_sum(std::span<typename Derived::Scalar>(m.data(), static_cast<std::size_t>(m.size())));
  }
};

/// The one-process communicator (the default everywhere).
inline const Communicator& single_process() {
  static const Communicator one;
  return one;
}

/// The envs of one rank: global envs [first, first + count) of `total`, K · count = total.
struct Shard {
  Index first = 0, count = 0, total = 0;
  /// The shard of `rank` when `envs` envs are spread evenly over `ranks` ranks.
  static Shard of(Index envs_per_rank, int rank, int ranks) {
    return {envs_per_rank * rank, envs_per_rank, envs_per_rank * ranks};
  }
};

}  // namespace wmloco::core
