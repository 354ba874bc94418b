// ProcessGroup: c10d's TCPStore rendezvous and ProcessGroupGloo collectives behind a small,
// timeout-bound interface (docs/distributed.md).
#include "occplan/train/distributed.h"

#include <c10/util/Logging.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

namespace occplan::train {
namespace {

using Milliseconds = std::chrono::milliseconds;

/// glog's FATAL level: c10d logs below it are not written (see Connect).
constexpr int kGlogFatal = 3;

/// The first line of a c10d message without gloo's "[file:line] " prefix (c10::Error appends
/// a backtrace after the first line).
std::string Reason(const std::string& text) {
  std::string line = text.substr(0, text.find('\n'));
  if (!line.empty() && line.front() == '[') {
    const std::size_t close = line.find("] ");
    if (close != std::string::npos) line = line.substr(close + 2);
  }
  while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.pop_back();
  return line;
}

std::string SecondsText(double seconds) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g s", seconds);
  return buffer;
}

std::string Endpoint(const DistributedOptions& o) {
  const bool ipv6 = o.master_addr.find(':') != std::string::npos;
  return (ipv6 ? "[" + o.master_addr + "]" : o.master_addr) + ":" + std::to_string(o.master_port);
}

/// Parses a port; -1 when `text` is not an integer in [1, 65535].
int ParsePort(const std::string& text) {
  if (text.empty() || text.size() > 5) return -1;
  for (char c : text)
    if (c < '0' || c > '9') return -1;
  const int port = std::stoi(text);
  return port >= 1 && port <= 65535 ? port : -1;
}

}  // namespace

void ValidateDistributedOptions(const DistributedOptions& o) {
  const auto fail = [](const std::string& what) {
    throw std::invalid_argument("DistributedOptions." + what);
  };
  if (o.world_size < 1) fail("world_size = " + std::to_string(o.world_size) + ": must be >= 1");
  if (o.rank < 0 || o.rank >= o.world_size) {
    fail("rank = " + std::to_string(o.rank) + ": must be in [0, world_size) = [0, " +
         std::to_string(o.world_size) + ")");
  }
  if (o.master_addr.empty()) fail("master_addr is empty");
  if (o.master_port < 1 || o.master_port > 65535)
    fail("master_port = " + std::to_string(o.master_port) + ": must be in [1, 65535]");
  if (!std::isfinite(o.timeout_s) || o.timeout_s <= 0.0)
    fail("timeout_s = " + std::to_string(o.timeout_s) + ": must be > 0 (seconds)");
  if (o.bucket_bytes < 1)
    fail("bucket_bytes = " + std::to_string(o.bucket_bytes) + ": must be >= 1");
}

bool IsLoopbackAddress(const std::string& addr) {
  return addr == "localhost" || addr == "::1" || addr.rfind("127.", 0) == 0;
}

void ParseMasterAddress(const std::string& text, std::string* addr, int* port) {
  const auto fail = [&](const std::string& why) {
    throw std::invalid_argument("master address '" + text + "': " + why);
  };
  std::string host, port_text;
  if (!text.empty() && text.front() == '[') {
    const std::size_t close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':')
      fail("expected [IPV6]:PORT");
    host = text.substr(1, close - 1);
    port_text = text.substr(close + 2);
  } else {
    const std::size_t colon = text.rfind(':');
    if (colon == std::string::npos) fail("expected ADDR:PORT");
    host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
    if (host.find(':') != std::string::npos) fail("write an IPv6 address as [ADDR]:PORT");
  }
  if (host.empty()) fail("the address is empty");
  const int parsed = ParsePort(port_text);
  if (parsed < 0) fail("the port '" + port_text + "' is not an integer in [1, 65535]");
  *addr = host;
  *port = parsed;
}

std::vector<std::vector<std::size_t>> MakeBuckets(const std::vector<torch::Tensor>& tensors,
                                                  std::int64_t bucket_bytes) {
  std::vector<std::vector<std::size_t>> buckets;
  std::int64_t bytes = 0;
  for (std::size_t i = 0; i < tensors.size(); ++i) {
    const std::int64_t size =
        tensors[i].numel() * static_cast<std::int64_t>(tensors[i].element_size());
    const bool fits = !buckets.empty() && !buckets.back().empty() &&
                      tensors[buckets.back().front()].scalar_type() == tensors[i].scalar_type() &&
                      bytes + size <= bucket_bytes;
    if (!fits) {
      buckets.emplace_back();
      bytes = 0;
    }
    buckets.back().push_back(i);
    bytes += size;
  }
  return buckets;
}

struct ProcessGroup::Impl {
  DistributedOptions options;
  Milliseconds timeout{0};
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;

  std::string Prefix() const {
    return "train: rank " + std::to_string(options.rank) + " of " +
           std::to_string(options.world_size);
  }
  [[noreturn]] void Fail(const std::string& what, const std::exception& e) const {
    throw std::runtime_error(Prefix() + ": " + what + " failed: " + Reason(e.what()) +
                             " (a peer stopped, or did not answer within " +
                             SecondsText(options.timeout_s) + ")");
  }
  /// Runs `launch` (which starts one collective) and waits for it, both within the timeout.
  template <typename Launch>
  void Run(const std::string& what, Launch launch) {
    try {
      c10::intrusive_ptr<c10d::Work> work = launch();
      work->wait(timeout);
    } catch (const std::exception& e) {
      Fail(what, e);
    }
  }
  void AllReduce(torch::Tensor& tensor, c10d::ReduceOp op, const std::string& what) {
    Run(what, [&] {
      std::vector<at::Tensor> tensors{tensor};
      c10d::AllreduceOptions opts;
      opts.reduceOp = op;
      opts.timeout = timeout;
      return gloo->allreduce(tensors, opts);
    });
  }
};

ProcessGroup::ProcessGroup(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ProcessGroup::~ProcessGroup() = default;

int ProcessGroup::rank() const { return impl_->options.rank; }
int ProcessGroup::world_size() const { return impl_->options.world_size; }
const DistributedOptions& ProcessGroup::options() const { return impl_->options; }

std::unique_ptr<ProcessGroup> ProcessGroup::Connect(const DistributedOptions& options) {
  ValidateDistributedOptions(options);
  // c10d logs its errors on stderr through glog as well as throwing them; the exceptions are
  // reported here as one line each, so the log lines would only repeat them.
  FLAGS_caffe2_log_level = std::max<int>(FLAGS_caffe2_log_level, kGlogFatal);

  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->timeout = Milliseconds(static_cast<std::int64_t>(std::ceil(options.timeout_s * 1000.0)));
  const std::string prefix = impl->Prefix();
  const std::string endpoint = Endpoint(options);
  const std::string within = " within " + SecondsText(options.timeout_s);
  const auto deadline = std::chrono::steady_clock::now() + impl->timeout;

  c10d::TCPStoreOptions store_options;
  store_options.port = static_cast<std::uint16_t>(options.master_port);
  store_options.isServer = options.rank == 0;
  store_options.numWorkers = static_cast<std::size_t>(options.world_size);
  store_options.waitWorkers = false;  // joining is checked below, with a clearer message
  store_options.timeout = impl->timeout;
  try {
    impl->store = c10::make_intrusive<c10d::TCPStore>(options.master_addr, store_options);
  } catch (const std::exception& e) {
    if (options.rank == 0) {
      throw std::runtime_error(prefix + ": cannot serve the rendezvous store at " + endpoint +
                               ": " + Reason(e.what()));
    }
    throw std::runtime_error(prefix + ": cannot reach rank 0's rendezvous store at " + endpoint +
                             within + ": " + Reason(e.what()));
  }

  try {
    const std::string world_key = "occplan/world_size";
    if (options.rank == 0) {
      const std::string world = std::to_string(options.world_size);
      impl->store->set(world_key, std::vector<std::uint8_t>(world.begin(), world.end()));
    } else {
      impl->store->wait({world_key}, impl->timeout);
      const std::vector<std::uint8_t> value = impl->store->get(world_key);
      const std::string world(value.begin(), value.end());
      if (world != std::to_string(options.world_size)) {
        throw std::invalid_argument(prefix + ": rank 0 at " + endpoint + " runs with world size " +
                                    world + ", this rank with " +
                                    std::to_string(options.world_size));
      }
    }
    if (impl->store->add("occplan/rank/" + std::to_string(options.rank), 1) != 1) {
      throw std::invalid_argument(prefix + ": another process already joined " + endpoint +
                                  " as rank " + std::to_string(options.rank));
    }
    std::int64_t joined = impl->store->add("occplan/joined", 1);
    while (joined < options.world_size) {
      if (std::chrono::steady_clock::now() >= deadline) {
        throw std::runtime_error(prefix + ": only " + std::to_string(joined) + " of " +
                                 std::to_string(options.world_size) + " ranks joined " +
                                 endpoint + within);
      }
      std::this_thread::sleep_for(Milliseconds(20));
      joined = impl->store->add("occplan/joined", 0);
    }
  } catch (const std::invalid_argument&) {
    throw;
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).rfind(prefix, 0) == 0) throw;
    throw std::runtime_error(prefix + ": the rendezvous at " + endpoint +
                             " failed: " + Reason(e.what()));
  } catch (const std::exception& e) {
    throw std::runtime_error(prefix + ": the rendezvous at " + endpoint +
                             " failed: " + Reason(e.what()));
  }

  try {
    auto gloo_options = c10d::ProcessGroupGloo::Options::create(impl->timeout);
    const char* interface = std::getenv("GLOO_SOCKET_IFNAME");
    if (interface != nullptr && *interface != '\0') {
      gloo_options->devices.push_back(
          c10d::ProcessGroupGloo::createDeviceForInterface(interface));
    } else if (IsLoopbackAddress(options.master_addr)) {
      gloo_options->devices.push_back(
          c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    gloo_options->threads = 2;
    impl->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(impl->store, options.rank,
                                                             options.world_size, gloo_options);
  } catch (const std::exception& e) {
    throw std::runtime_error(prefix + ": connecting the Gloo group through " + endpoint +
                             " failed: " + Reason(e.what()));
  }
  return std::unique_ptr<ProcessGroup>(new ProcessGroup(std::move(impl)));
}

void ProcessGroup::Broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what) {
  torch::NoGradGuard no_grad;
  const std::vector<std::vector<std::size_t>> buckets =
      MakeBuckets(tensors, impl_->options.bucket_bytes);
  for (const std::vector<std::size_t>& bucket : buckets) {
    std::vector<torch::Tensor> flat_parts;
    for (std::size_t i : bucket) flat_parts.push_back(tensors[i].detach().reshape({-1}));
    torch::Tensor flat = torch::cat(flat_parts);
    impl_->Run("the broadcast of " + what, [&] {
      std::vector<at::Tensor> list{flat};
      c10d::BroadcastOptions opts;
      opts.rootRank = 0;
      opts.timeout = impl_->timeout;
      return impl_->gloo->broadcast(list, opts);
    });
    std::int64_t offset = 0;
    for (std::size_t i : bucket) {
      const torch::Tensor& t = tensors[i];
      t.detach().copy_(flat.narrow(0, offset, t.numel()).view(t.sizes()));
      offset += t.numel();
    }
  }
}

std::string ProcessGroup::BroadcastBytes(const std::string& bytes, const std::string& what) {
  torch::Tensor size =
      torch::full({1}, static_cast<std::int64_t>(rank() == 0 ? bytes.size() : 0), torch::kInt64);
  Broadcast({size}, "the size of " + what);
  const std::int64_t n = size.item<std::int64_t>();
  if (n == 0) return {};
  torch::Tensor data = torch::empty({n}, torch::kUInt8);
  if (rank() == 0) std::copy(bytes.begin(), bytes.end(), data.data_ptr<std::uint8_t>());
  Broadcast({data}, what);
  const auto* begin = data.data_ptr<std::uint8_t>();
  return std::string(begin, begin + n);
}

void ProcessGroup::AllReduceSum(torch::Tensor& tensor, const std::string& what) {
  impl_->AllReduce(tensor, c10d::ReduceOp::SUM, "the all-reduce of " + what);
}

void ProcessGroup::AllReduceMax(torch::Tensor& tensor, const std::string& what) {
  impl_->AllReduce(tensor, c10d::ReduceOp::MAX, "the all-reduce of " + what);
}

void ProcessGroup::Barrier(const std::string& what) {
  impl_->Run("the barrier " + what, [&] {
    c10d::BarrierOptions opts;
    opts.timeout = impl_->timeout;
    return impl_->gloo->barrier(opts);
  });
}

void ProcessGroup::AverageGradients(const std::vector<torch::Tensor>& parameters) {
  torch::NoGradGuard no_grad;
  // Which gradients any rank has: the bucket layout must be the same on every rank.
  torch::Tensor used = torch::zeros({static_cast<std::int64_t>(parameters.size())}, torch::kFloat);
  {
    auto flags = used.accessor<float, 1>();
    for (std::size_t i = 0; i < parameters.size(); ++i)
      if (parameters[i].grad().defined()) flags[static_cast<std::int64_t>(i)] = 1.0f;
  }
  AllReduceSum(used, "the gradients in use");
  std::vector<std::size_t> index;
  std::vector<torch::Tensor> reduced;
  {
    const auto flags = used.accessor<float, 1>();
    for (std::size_t i = 0; i < parameters.size(); ++i) {
      if (flags[static_cast<std::int64_t>(i)] <= 0.0f) continue;
      index.push_back(i);
      reduced.push_back(parameters[i]);  // for the sizes and dtypes of the buckets
    }
  }
  const std::vector<std::vector<std::size_t>> buckets =
      MakeBuckets(reduced, impl_->options.bucket_bytes);
  // Every bucket's all-reduce is started before the first is waited for: Gloo's worker
  // threads then overlap them.
  std::vector<torch::Tensor> flats;
  std::vector<c10::intrusive_ptr<c10d::Work>> works;
  const std::string what = "the gradients";
  try {
    for (const std::vector<std::size_t>& bucket : buckets) {
      std::vector<torch::Tensor> parts;
      for (std::size_t k : bucket) {
        const torch::Tensor& p = parameters[index[k]];
        parts.push_back(p.grad().defined() ? p.grad().reshape({-1})
                                           : torch::zeros({p.numel()}, p.options()));
      }
      flats.push_back(torch::cat(parts));
      std::vector<at::Tensor> list{flats.back()};
      c10d::AllreduceOptions opts;
      opts.reduceOp = c10d::ReduceOp::SUM;
      opts.timeout = impl_->timeout;
      works.push_back(impl_->gloo->allreduce(list, opts));
    }
    for (auto& work : works) work->wait(impl_->timeout);
  } catch (const std::exception& e) {
    impl_->Fail("the all-reduce of " + what, e);
  }
  const double world = static_cast<double>(world_size());
  for (std::size_t b = 0; b < buckets.size(); ++b) {
    flats[b].div_(world);
    std::int64_t offset = 0;
    for (std::size_t k : buckets[b]) {
      torch::Tensor p = parameters[index[k]];
      const torch::Tensor slice = flats[b].narrow(0, offset, p.numel()).view(p.sizes());
      if (p.grad().defined())
        p.mutable_grad().copy_(slice);
      else
        p.mutable_grad() = slice.clone();
      offset += p.numel();
    }
  }
}

}  // namespace occplan::train
