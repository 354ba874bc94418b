// Data-parallel training across processes (docs/distributed.md): the options of one rank and
// the process group the trainer talks to its peers through.
//
// The group is LibTorch's c10d: a TCPStore served by rank 0 for the rendezvous and a
// ProcessGroupGloo (TCP transport) for the collectives. Every call below blocks for at most
// DistributedOptions::timeout_s; when a peer dies or stalls, it throws std::runtime_error with
// one line that names this rank, what it was doing and c10d's reason. The c10d headers stay
// inside src/train/distributed.cc: nothing that includes this header needs them.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace occplan::train {

/// Where one process stands in a data-parallel run. The defaults are a single-process run.
struct DistributedOptions {
  /// Number of processes (ranks) that train together (>= 1). 1: an ordinary run, no group.
  int world_size = 1;
  /// This process's rank, in [0, world_size). Rank 0 serves the rendezvous store and alone
  /// writes the run's outputs.
  int rank = 0;
  /// Host name or IP address of rank 0's rendezvous store; every rank connects to it.
  std::string master_addr = "127.0.0.1";
  /// TCP port of rank 0's rendezvous store, in [1, 65535].
  int master_port = 29500;
  /// Seconds a rank waits for its peers, at the rendezvous and in every collective, before it
  /// stops with an error (> 0). It must exceed the longest time one rank can spend alone
  /// between two collectives (one training step, or rank 0 writing a checkpoint).
  double timeout_s = 300.0;
  /// Largest gradient bucket in bytes (>= 1): gradients are flattened into contiguous buckets
  /// of at most this size (a larger tensor is a bucket of its own) and each bucket is
  /// all-reduced as one message.
  std::int64_t bucket_bytes = std::int64_t{2} << 20;
};

/// Throws std::invalid_argument with one line naming the field and its value when an option
/// is out of range (world_size < 1, rank outside [0, world_size), an empty master_addr, a port
/// outside [1, 65535], timeout_s <= 0 or not finite, bucket_bytes < 1).
void ValidateDistributedOptions(const DistributedOptions& options);

/// Whether `addr` is this machine's loopback ("localhost", "127.x.y.z", "::1").
bool IsLoopbackAddress(const std::string& addr);

/// Splits "ADDR:PORT" (or "[IPv6]:PORT") into the address and the port. Throws
/// std::invalid_argument naming `text` when there is no port, the address is empty or the port
/// is not an integer in [1, 65535].
void ParseMasterAddress(const std::string& text, std::string* addr, int* port);

/// Groups `tensors` (by index) into consecutive buckets of at most `bucket_bytes` bytes each;
/// a tensor larger than that is a bucket of its own, and a bucket never mixes dtypes. Every
/// rank computes the same buckets from the same tensor list.
std::vector<std::vector<std::size_t>> MakeBuckets(const std::vector<torch::Tensor>& tensors,
                                                  std::int64_t bucket_bytes);

/// The ranks of one data-parallel run, connected. Every rank must make the same calls in the
/// same order (they are collectives); none of them is thread-safe.
class ProcessGroup {
 public:
  /// Rendezvous: rank 0 serves a c10d::TCPStore at master_addr:master_port, every rank
  /// connects to it, checks that each rank in [0, world_size) joined exactly once, then builds
  /// a c10d::ProcessGroupGloo over a TCP device (the loopback interface when master_addr is a
  /// loopback address; else the interface named by GLOO_SOCKET_IFNAME, or the address this
  /// machine's host name resolves to). Throws std::invalid_argument for bad options and
  /// std::runtime_error when a peer does not join within the timeout (naming how many did).
  /// c10d's own log lines on stderr are silenced (its errors come back as exceptions).
  static std::unique_ptr<ProcessGroup> Connect(const DistributedOptions& options);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const;
  int world_size() const;
  const DistributedOptions& options() const;

  /// Overwrites `tensors` (contiguous CPU tensors, the same shapes on every rank) with rank 0's
  /// values, one broadcast per bucket. `what` names the data in error messages.
  void Broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what);
  /// Rank 0's `bytes` on every rank (other ranks' argument is ignored).
  std::string BroadcastBytes(const std::string& bytes, const std::string& what);
  /// Sums `tensor` (a contiguous CPU tensor) over the ranks, in place.
  void AllReduceSum(torch::Tensor& tensor, const std::string& what);
  /// Element-wise maximum of `tensor` over the ranks, in place.
  void AllReduceMax(torch::Tensor& tensor, const std::string& what);
  /// Waits until every rank has reached the same barrier.
  void Barrier(const std::string& what);

  /// Replaces the gradient of every parameter by its mean over the ranks: all-reduces, per
  /// bucket of options().bucket_bytes, the flattened gradients (an undefined gradient counts as
  /// zero) and divides by the world size. A parameter whose gradient is undefined on every
  /// rank (unused by every rank's batch) keeps an undefined gradient, as it would in one
  /// process over the union of the batches.
  void AverageGradients(const std::vector<torch::Tensor>& parameters);

 private:
  struct Impl;
  explicit ProcessGroup(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace occplan::train
