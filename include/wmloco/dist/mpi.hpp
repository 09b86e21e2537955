#pragma once
/// \file MPI data parallelism: `core::Communicator` over MPI_COMM_WORLD. This is the one header
/// of wmloco that needs MPI (<mpi.h> and its library): it is not part of wmloco::wmloco nor of
/// <wmloco/wmloco.hpp>; link the optional CMake target wmloco::mpi (present when
/// find_package(MPI) found it) to use it. docs/distributed.md shows how to run on one machine,
/// with a hostfile and under Slurm.

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include <mpi.h>

#include <wmloco/core/check.hpp>
#include <wmloco/core/communicator.hpp>

namespace wmloco::dist {

/// Whether this process was started by an MPI launcher (mpirun / mpiexec, srun): a plain start
/// stays a single process without initialising MPI at all.
inline bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

inline void check_mpi(int code, const char* call) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  WMLOCO_REQUIRE(false, call, " failed: ", std::string(text, std::size_t(length)));
}

/// The ranks of MPI_COMM_WORLD. Initialises MPI (once, funnelled: only the thread that made it
/// calls MPI) and finalises it when destroyed.
class MpiCommunicator final : public core::Communicator {
 public:
  MpiCommunicator(int& argc, char**& argv) {
    int provided = 0;
    check_mpi(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiCommunicator() override { MPI_Finalize(); }
  MpiCommunicator(const MpiCommunicator&) = delete;
  MpiCommunicator& operator=(const MpiCommunicator&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void allreduce_sum(std::span<float> data) const override {
    check_mpi(MPI_Allreduce(MPI_IN_PLACE, data.data(), static_cast<int>(data.size()), MPI_FLOAT,
                            MPI_SUM, MPI_COMM_WORLD),
              "MPI_Allreduce");
  }
  void allreduce_sum(std::span<double> data) const override {
    check_mpi(MPI_Allreduce(MPI_IN_PLACE, data.data(), static_cast<int>(data.size()), MPI_DOUBLE,
                            MPI_SUM, MPI_COMM_WORLD),
              "MPI_Allreduce");
  }
  std::vector<std::byte> allgather_bytes(std::span<const std::byte> local) const override {
    std::vector<std::byte> out(local.size() * static_cast<std::size_t>(size_));
    check_mpi(MPI_Allgather(local.data(), static_cast<int>(local.size()), MPI_BYTE, out.data(),
                            static_cast<int>(local.size()), MPI_BYTE, MPI_COMM_WORLD),
              "MPI_Allgather");
    return out;
  }
  void broadcast(std::span<std::byte> data, int root) const override {
    check_mpi(MPI_Bcast(data.data(), static_cast<int>(data.size()), MPI_BYTE, root, MPI_COMM_WORLD),
              "MPI_Bcast");
  }
  void barrier() const override { check_mpi(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }

  /// Stops every rank: one that raised cannot leave the others waiting in a collective. Rank 0
  /// reports the error; the others say which rank they are and give it time to do so first
  /// (an error every rank meets, e.g. a bad setting, is then printed once).
  [[noreturn]] void abort_after(const std::string& program, const std::exception& e) const {
    if (rank_ == 0) {
      std::cerr << program << ": " << e.what() << std::endl;
    } else {
      std::this_thread::sleep_for(std::chrono::seconds(2));
      std::cerr << program << " (rank " << rank_ << " of " << size_ << "): " << e.what()
                << std::endl;
    }
    MPI_Abort(MPI_COMM_WORLD, 2);
    std::abort();  // (MPI_Abort does not return)
  }

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace wmloco::dist
