// Tests of data-parallel training (include/occplan/train/distributed.h, docs/distributed.md):
// the bucketing and option checks; a two-rank group in two threads that broadcasts, reduces and
// averages gradients; ranks whose peer never comes, dies or stalls stop within the timeout with
// one line; and `occplan train` as two processes on localhost, whose weights after three steps
// equal one process's with the doubled batch, whose resume is exact, and whose bad flags and
// environment are refused before anything is written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <exception>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "occplan/model/config.h"
#include "occplan/train/checkpoint.h"
#include "occplan/train/distributed.h"
#include "occplan/train/trainer.h"
#include "test_utils.h"

extern char** environ;

namespace occplan::train {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

/// A TCP port that was free on 127.0.0.1 a moment ago (bound to port 0, then released).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  EXPECT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t length = sizeof addr;
  EXPECT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &length), 0);
  ::close(fd);
  return ntohs(addr.sin_port);
}

DistributedOptions Rank(int rank, int world, int port, double timeout_s) {
  DistributedOptions o;
  o.world_size = world;
  o.rank = rank;
  o.master_port = port;
  o.timeout_s = timeout_s;
  return o;
}

/// Runs `body(rank)` for ranks 0 and 1 in two threads and rethrows the first failure.
template <typename Body>
void TwoRanks(Body body) {
  std::exception_ptr errors[2];
  std::vector<std::thread> threads;
  for (int r = 0; r < 2; ++r) {
    threads.emplace_back([&, r] {
      try {
        body(r);
      } catch (...) {
        errors[r] = std::current_exception();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

/// Expects `f` to throw std::runtime_error whose one-line message holds every part.
template <typename F>
void ExpectOneLineRuntimeError(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    for (const std::string& part : parts)
      EXPECT_THAT(message, HasSubstr(part));
  }
}

// ---------------------------------------------------------------------------------------------
// Library pieces.

TEST(TrainDistributedTest, BucketsAreConsecutiveBoundedAndSplitByDtype) {
  const std::vector<torch::Tensor> tensors = {
      torch::zeros({10}),                 // 40 bytes
      torch::zeros({5}),                  // 20
      torch::zeros({100}),                // 400: larger than a bucket, alone
      torch::zeros({4}),                  // 16
      torch::zeros({2}, torch::kDouble),  // 16, another dtype
      torch::zeros({3})};                 // 12
  const auto buckets = MakeBuckets(tensors, 64);
  const std::vector<std::vector<std::size_t>> expected = {{0, 1}, {2}, {3}, {4}, {5}};
  EXPECT_EQ(buckets, expected);
  // One bucket when everything fits; one per tensor when nothing pairs.
  EXPECT_EQ(MakeBuckets({torch::zeros({4}), torch::zeros({4})}, 1 << 20).size(), 1u);
  EXPECT_EQ(MakeBuckets({torch::zeros({4}), torch::zeros({4})}, 1).size(), 2u);
  EXPECT_TRUE(MakeBuckets({}, 64).empty());
}

TEST(TrainDistributedTest, MasterAddressesParseOrFailNamingTheText) {
  std::string addr;
  int port = 0;
  ParseMasterAddress("127.0.0.1:29500", &addr, &port);
  EXPECT_EQ(addr, "127.0.0.1");
  EXPECT_EQ(port, 29500);
  ParseMasterAddress("node-3.cluster:1", &addr, &port);
  EXPECT_EQ(addr, "node-3.cluster");
  EXPECT_EQ(port, 1);
  ParseMasterAddress("[::1]:65535", &addr, &port);
  EXPECT_EQ(addr, "::1");
  EXPECT_EQ(port, 65535);
  for (const std::string bad : {"localhost", "host:", ":80", "host:0", "host:65536", "host:8x",
                                "::1:80", "[::1]80", "host:-1"}) {
    try {
      ParseMasterAddress(bad, &addr, &port);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("'" + bad + "'"));
    }
  }
  EXPECT_TRUE(IsLoopbackAddress("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackAddress("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackAddress("localhost"));
  EXPECT_TRUE(IsLoopbackAddress("::1"));
  EXPECT_FALSE(IsLoopbackAddress("10.0.0.1"));
  EXPECT_FALSE(IsLoopbackAddress("node-3"));
}

TEST(TrainDistributedTest, OptionsOutOfRangeAreRefusedNamingTheField) {
  EXPECT_NO_THROW(ValidateDistributedOptions({}));
  const auto expect = [](DistributedOptions o, const std::string& part) {
    try {
      ValidateDistributedOptions(o);
      ADD_FAILURE() << part << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(part));
    }
  };
  DistributedOptions o;
  o.world_size = 0;
  expect(o, "world_size = 0");
  o = {};
  o.world_size = 2;
  o.rank = 2;
  expect(o, "rank = 2");
  o.rank = -1;
  expect(o, "rank = -1");
  o = {};
  o.master_port = 0;
  expect(o, "master_port = 0");
  o.master_port = 70000;
  expect(o, "master_port = 70000");
  o = {};
  o.master_addr = "";
  expect(o, "master_addr");
  o = {};
  o.timeout_s = 0.0;
  expect(o, "timeout_s");
  o.timeout_s = std::nan("");
  expect(o, "timeout_s");
  o = {};
  o.bucket_bytes = 0;
  expect(o, "bucket_bytes = 0");

  // Train() checks them before it writes anything.
  TrainOptions t;
  t.config = model::LoadModelConfigYaml(occplan::testing::SourceDir() +
                                        "/configs/matchinformer-small.yaml");
  t.out_dir = occplan::testing::TempDir() + "/never";
  t.distributed.world_size = 2;
  t.distributed.rank = 5;
  EXPECT_THROW(Train(t), std::invalid_argument);
  t.distributed = {};
  t.device = TrainDevice::kCuda;
  if (!torch::cuda::is_available()) {
    try {
      Train(t);
      ADD_FAILURE() << "device cuda was accepted without CUDA";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("no CUDA"));
    }
  }
  EXPECT_FALSE(fs::exists(t.out_dir));
}

TEST(TrainDistributedTest, TwoRanksInThreadsBroadcastReduceAndAverageGradients) {
  const int port = FreePort();
  TwoRanks([&](int r) {
    DistributedOptions o = Rank(r, 2, port, 20.0);
    o.bucket_bytes = 8;  // several buckets
    const std::unique_ptr<ProcessGroup> group = ProcessGroup::Connect(o);
    EXPECT_EQ(group->rank(), r);
    EXPECT_EQ(group->world_size(), 2);

    torch::Tensor sum = torch::tensor({1.0 + r, 10.0 * r}, torch::kDouble);
    group->AllReduceSum(sum, "a test tensor");
    EXPECT_DOUBLE_EQ(sum[0].item<double>(), 3.0);
    EXPECT_DOUBLE_EQ(sum[1].item<double>(), 10.0);
    torch::Tensor high = torch::tensor({static_cast<float>(r), static_cast<float>(-r)});
    group->AllReduceMax(high, "a test tensor");
    EXPECT_EQ(high[0].item<float>(), 1.0f);
    EXPECT_EQ(high[1].item<float>(), 0.0f);

    // Rank 0's values reach rank 1; the tensors keep their shapes.
    torch::Tensor a = r == 0 ? torch::arange(6, torch::kFloat).view({2, 3}) : torch::zeros({2, 3});
    torch::Tensor b = r == 0 ? torch::full({5}, 7.0f) : torch::zeros({5});
    group->Broadcast({a, b}, "test tensors");
    EXPECT_TRUE(a.equal(torch::arange(6, torch::kFloat).view({2, 3})));
    EXPECT_TRUE(b.equal(torch::full({5}, 7.0f)));
    EXPECT_EQ(group->BroadcastBytes(r == 0 ? std::string("rank zero\0bytes", 15) : "", "bytes"),
              std::string("rank zero\0bytes", 15));
    EXPECT_EQ(group->BroadcastBytes("", "nothing"), "");

    // Gradients: p on both ranks, q on rank 1 only, u on neither.
    torch::Tensor p = torch::zeros({3}, torch::requires_grad());
    torch::Tensor q = torch::zeros({2, 2}, torch::requires_grad());
    torch::Tensor u = torch::zeros({4}, torch::requires_grad());
    p.mutable_grad() = r == 0 ? torch::tensor({1.0f, 2.0f, 3.0f}) : torch::tensor({3.0f, 4.0f, 9.0f});
    if (r == 1) q.mutable_grad() = torch::full({2, 2}, 4.0f);
    group->AverageGradients({p, q, u});
    EXPECT_TRUE(p.grad().equal(torch::tensor({2.0f, 3.0f, 6.0f}))) << p.grad();
    ASSERT_TRUE(q.grad().defined()) << "rank " << r;
    EXPECT_TRUE(q.grad().equal(torch::full({2, 2}, 2.0f))) << q.grad();
    EXPECT_FALSE(u.grad().defined()) << "rank " << r;
    group->Barrier("at the end of the test");
  });
}

// A rank alone: rank 0 waits for its peer, rank 1 for rank 0's store; each gives up after the
// timeout (3 s) with one line that says what was missing, not after the 300 s default.
TEST(TrainDistributedTest, ARankWhosePeerNeverComesStopsWithinTheTimeout) {
  const int port = FreePort();
  auto start = std::chrono::steady_clock::now();
  ExpectOneLineRuntimeError([&] { ProcessGroup::Connect(Rank(0, 2, port, 3.0)); },
                            {"rank 0 of 2", "only 1 of 2 ranks joined", std::to_string(port),
                             "3 s"});
  double waited = Seconds(start);
  EXPECT_GE(waited, 2.9);
  EXPECT_LT(waited, 8.0);

  start = std::chrono::steady_clock::now();
  ExpectOneLineRuntimeError([&] { ProcessGroup::Connect(Rank(1, 2, FreePort(), 3.0)); },
                            {"rank 1 of 2", "cannot reach rank 0's rendezvous store"});
  waited = Seconds(start);
  EXPECT_LT(waited, 8.0);
}

TEST(TrainDistributedTest, TwoProcessesClaimingOneRankAreRefused) {
  const int port = FreePort();
  std::mutex mutex;
  int connected = 0;
  std::vector<std::string> refusals;
  std::vector<std::thread> threads;
  std::condition_variable refused;
  for (const int rank : {0, 1, 1}) {
    threads.emplace_back([&, rank] {
      try {
        const std::unique_ptr<ProcessGroup> group =
            ProcessGroup::Connect(Rank(rank, 2, port, 10.0));
        std::unique_lock<std::mutex> lock(mutex);
        ++connected;
        // Rank 0's store must outlive the late rank 1's attempt.
        refused.wait_for(lock, std::chrono::seconds(10), [&] { return !refusals.empty(); });
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex);
        refusals.push_back(e.what());
        refused.notify_all();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(connected, 2);
  ASSERT_EQ(refusals.size(), 1u);
  EXPECT_THAT(refusals[0], HasSubstr("rank 1 of 2: another process already joined"));
}

TEST(TrainDistributedTest, RanksThatDisagreeOnTheWorldSizeAreRefused) {
  const int port = FreePort();
  std::string refusal;
  std::thread server([&] {
    try {
      ProcessGroup::Connect(Rank(0, 2, port, 3.0));
    } catch (const std::exception&) {
      // Times out: its peer left.
    }
  });
  try {
    ProcessGroup::Connect(Rank(1, 3, port, 3.0));
  } catch (const std::invalid_argument& e) {
    refusal = e.what();
  }
  server.join();
  EXPECT_THAT(refusal, HasSubstr("rank 1 of 3: rank 0 at 127.0.0.1:" + std::to_string(port) +
                                 " runs with world size 2, this rank with 3"));
}

// ---------------------------------------------------------------------------------------------
// `occplan train` as separate processes.

/// A child process of the occplan CLI with its stdout and stderr in files.
class Child {
 public:
  /// Starts the CLI with `args`; `env` entries ("NAME=value") are added to the environment,
  /// from which RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT are first removed.
  Child(const std::vector<std::string>& args, const std::vector<std::string>& env,
        const std::string& log_prefix)
      : out_path_(log_prefix + ".out"), err_path_(log_prefix + ".err") {
    std::vector<std::string> argv_strings = {OCCPLAN_CLI};
    argv_strings.insert(argv_strings.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_strings) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string entry = *e;
      bool drop = false;
      for (const char* name : {"RANK=", "WORLD_SIZE=", "MASTER_ADDR=", "MASTER_PORT="})
        drop = drop || entry.rfind(name, 0) == 0;
      if (!drop) env_strings.push_back(entry);
    }
    env_strings.insert(env_strings.end(), env.begin(), env.end());
    std::vector<char*> envp;
    for (std::string& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, out_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, err_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int status =
        posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (status != 0) throw std::runtime_error("posix_spawn failed for " + argv_strings[0]);
    start_ = std::chrono::steady_clock::now();
  }
  ~Child() {
    if (pid_ > 0 && exit_code_ == kRunning) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// Waits up to `timeout_s` from now; kills the child when it is still running then (exit
  /// code kHung).
  int Wait(double timeout_s) {
    const auto waiting = std::chrono::steady_clock::now();
    while (exit_code_ == kRunning) {
      int status = 0;
      const pid_t done = ::waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        seconds_ = Seconds(start_);
        break;
      }
      if (Seconds(waiting) > timeout_s) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
        exit_code_ = kHung;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return exit_code_;
  }
  void Signal(int signal) { ::kill(pid_, signal); }
  std::string out() const { return occplan::testing::ReadFile(out_path_); }
  std::string err() const { return occplan::testing::ReadFile(err_path_); }
  /// Seconds from the start to the exit.
  double seconds() const { return seconds_; }

  static constexpr int kRunning = -1000;
  static constexpr int kHung = -1001;

 private:
  std::string out_path_, err_path_;
  pid_t pid_ = -1;
  int exit_code_ = kRunning;
  double seconds_ = 0.0;
  std::chrono::steady_clock::time_point start_;
};

/// A MatchInformer small enough for a step in well under a second; no dropout unless asked
/// (its masks are drawn per rank, so they differ from one process's by construction).
model::ModelConfig TinyConfig(int batch_size, double dropout = 0.0) {
  model::ModelConfig c = testing::TinyTrainingConfig();
  c.dropout = dropout;
  c.train.steps = 3;
  c.train.batch_size = batch_size;
  c.train.warmup_steps = 1;
  return c;
}

std::string WriteConfig(const std::string& dir, const std::string& name, int batch_size,
                        double dropout = 0.0) {
  const std::string path = dir + "/" + name + ".yaml";
  occplan::testing::WriteFile(path, model::ModelConfigToYaml(TinyConfig(batch_size, dropout)));
  return path;
}

/// The train command line of one rank: the group given by flags, or (`port` < 0) left to the
/// environment.
std::vector<std::string> RankArgs(const std::string& config, const std::string& out, int rank,
                                  int port, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {"train", "--config", config, "--out", out};
  if (port > 0) {
    for (const std::string& a : {std::string("--world-size"), std::string("2"),
                                 std::string("--rank"), std::to_string(rank),
                                 std::string("--master"), "127.0.0.1:" + std::to_string(port)})
      args.push_back(a);
  }
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

/// Runs ranks 0 and 1 to the end (3 steps, validation on 4 samples) and expects both to
/// succeed. `via_environment`: RANK, WORLD_SIZE, MASTER_ADDR and MASTER_PORT instead of flags.
void RunTwoRanks(const std::string& dir, const std::string& name, const std::string& config,
                 const std::string& out, const std::vector<std::string>& more = {},
                 bool via_environment = false) {
  const int port = FreePort();
  std::vector<std::string> extra = {"--validation-samples", "4", "--dist-timeout", "30"};
  extra.insert(extra.end(), more.begin(), more.end());
  const auto env = [&](int rank) {
    if (!via_environment) return std::vector<std::string>{};
    return std::vector<std::string>{"RANK=" + std::to_string(rank), "WORLD_SIZE=2",
                                    "MASTER_ADDR=127.0.0.1",
                                    "MASTER_PORT=" + std::to_string(port)};
  };
  const int flag_port = via_environment ? -1 : port;
  Child rank0(RankArgs(config, out, 0, flag_port, extra), env(0), dir + "/" + name + "-rank0");
  // Rank 1 gets an output directory of its own: it must not create it.
  Child rank1(RankArgs(config, out + "-rank1", 1, flag_port, extra), env(1),
              dir + "/" + name + "-rank1");
  EXPECT_EQ(rank0.Wait(120), 0) << rank0.err();
  EXPECT_EQ(rank1.Wait(60), 0) << rank1.err();
  EXPECT_THAT(rank0.out(), HasSubstr("as rank 0 of 2"));
  EXPECT_THAT(rank1.out(), HasSubstr("rank 1 of 2: trained steps"));
  EXPECT_FALSE(fs::exists(out + "-rank1")) << "rank 1 wrote into its output directory";
}

/// One CSV column of the train rows of a log.
std::vector<double> TrainColumn(const std::string& log_path, int column) {
  std::vector<double> values;
  std::istringstream in(occplan::testing::ReadFile(log_path));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("train,", 0) != 0) continue;
    std::istringstream fields(line);
    std::string field;
    for (int k = 0; k <= column; ++k) std::getline(fields, field, ',');
    values.push_back(std::stod(field));
  }
  return values;
}

/// The train rows of a log without the elapsed-time column.
std::vector<std::string> TrainRows(const std::string& path) {
  std::vector<std::string> rows;
  std::istringstream in(occplan::testing::ReadFile(path));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("train,", 0) == 0) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

/// The validation row of `step`, split at the commas.
std::vector<std::string> ValidationRow(const std::string& path, int step) {
  std::istringstream in(occplan::testing::ReadFile(path));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("validation," + std::to_string(step) + ",", 0) != 0) continue;
    std::vector<std::string> fields;
    std::istringstream split(line);
    for (std::string f; std::getline(split, f, ',');) fields.push_back(f);
    return fields;
  }
  return {};
}

/// The largest |difference| between two checkpoints' parameters: over all of them, and over
/// the key-bias thirds of the attention layers' in_proj_bias alone (`key_biases`) and all but
/// those (`others`).
struct ParameterDifference {
  double all = 0.0;
  double key_biases = 0.0;
  double others = 0.0;
};
ParameterDifference CompareParameters(const std::string& a, const std::string& b) {
  InferenceModel ma = LoadModelForInference(a), mb = LoadModelForInference(b);
  const auto pa = ma.network->named_parameters(), pb = mb.network->named_parameters();
  EXPECT_EQ(pa.size(), pb.size());
  ParameterDifference d;
  for (std::size_t i = 0; i < pa.size() && i < pb.size(); ++i) {
    torch::Tensor diff = (pa[i].value() - pb[i].value()).abs();
    d.all = std::max(d.all, diff.max().item<double>());
    if (pa[i].key().find("in_proj_bias") != std::string::npos) {
      const std::int64_t third = diff.size(0) / 3;  // [query | key | value] biases
      d.key_biases = std::max(d.key_biases, diff.narrow(0, third, third).max().item<double>());
      diff = diff.clone();
      diff.narrow(0, third, third).zero_();
    }
    d.others = std::max(d.others, diff.max().item<double>());
  }
  return d;
}

double MaxParameterDifference(const std::string& a, const std::string& b) {
  return CompareParameters(a, b).all;
}

/// One process of `occplan train`'s defaults (threads 1, generated data) in this process.
TrainResult TrainInProcess(const std::string& config_path, const std::string& out) {
  TrainOptions o;
  o.config = model::LoadModelConfigYaml(config_path);
  o.out_dir = out;
  o.threads = 1;
  o.validation_samples = 4;
  o.progress = false;
  return Train(o);
}

// The core promise: 2 ranks of batch 2 train as 1 process of batch 4, up to float rounding.
// The two runs pad their batches differently (one batch of 4 against two of 2) and add the
// gradient up in another order, so float32 results differ in the last bits (the first step's
// gradients by ~1e-7 of the largest). Tolerance: 1e-5 on every weight after 3 AdamW steps
// (lr_peak 1e-3; measured: 7e-7), except the key-bias third of each attention in_proj_bias.
// Adding a constant to every key's logit of a query leaves the softmax unchanged, so those
// biases' exact gradient is zero and the computed one is rounding noise (~1e-9); AdamW divides
// by its running RMS and turns that noise into steps of up to about lr whose sign is chance
// (measured: 3.4e-4 there). They are held to 3 steps × lr_peak. The run of batch 2 on rank 0's
// shard alone must be far outside the tolerance (measured: 4.9e-3).
TEST(TrainDistributedCliTest, TwoRanksEqualOneProcessWithTheDoubledBatch) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config2 = WriteConfig(dir, "tiny-b2", 2);
  const std::string config4 = WriteConfig(dir, "tiny-b4", 4);
  RunTwoRanks(dir, "group", config2, dir + "/group");
  const TrainResult doubled = TrainInProcess(config4, dir + "/doubled");
  const TrainResult single = TrainInProcess(config2, dir + "/single");

  const std::string group_checkpoint = dir + "/group/checkpoint.pt";
  ASSERT_TRUE(fs::exists(group_checkpoint));
  EXPECT_TRUE(fs::exists(dir + "/group/config.yaml"));
  EXPECT_EQ(LoadModelForInference(group_checkpoint).step, 3);
  const double tolerance = 1e-5;
  const ParameterDifference to_doubled =
      CompareParameters(group_checkpoint, doubled.checkpoint_path);
  const ParameterDifference to_single = CompareParameters(group_checkpoint, single.checkpoint_path);
  EXPECT_LE(to_doubled.others, tolerance);
  EXPECT_LE(to_doubled.key_biases, 3 * 1e-3);
  EXPECT_GT(to_single.others, 100 * tolerance);
  std::printf("max |Δweight| (key biases apart): 2 ranks x 2 against 1 x 4: %.3g (%.3g), "
              "against 1 x 2: %.3g (%.3g)\n",
              to_doubled.others, to_doubled.key_biases, to_single.others, to_single.key_biases);

  // The log: the global batch's losses and gradient norms, 4 samples a step.
  const std::string log = dir + "/group/train_log.csv";
  const std::vector<double> loss = TrainColumn(log, 3), reference = TrainColumn(doubled.log_path, 3);
  const std::vector<double> norm = TrainColumn(log, 9), ref_norm = TrainColumn(doubled.log_path, 9);
  ASSERT_EQ(loss.size(), 3u);
  ASSERT_EQ(reference.size(), 3u);
  for (std::size_t k = 0; k < loss.size(); ++k) {
    EXPECT_NEAR(loss[k], reference[k], 1e-5 * std::abs(reference[k])) << "step " << k + 1;
    EXPECT_NEAR(norm[k], ref_norm[k], 1e-4 * std::abs(ref_norm[k])) << "step " << k + 1;
  }
  EXPECT_EQ(TrainColumn(log, 13), std::vector<double>(3, 4.0));
  // Validation over the same 4 samples: the same hidden agents, every sample once.
  const std::vector<std::string> v = ValidationRow(log, 3);
  const std::vector<std::string> v_ref = ValidationRow(doubled.log_path, 3);
  ASSERT_EQ(v.size(), 15u);
  ASSERT_EQ(v_ref.size(), 15u);
  EXPECT_EQ(v[13], "4");
  EXPECT_EQ(v[11], v_ref[11]) << "hidden agents";
}

// A group stopped at step 2 and resumed (every rank from rank 0's checkpoint) ends where an
// uninterrupted group does, bit for bit: the data position follows from the step, and with
// dropout each rank's masks follow from (seed, step, rank), not from a generator state that only
// rank 0's checkpoint could hold.
TEST(TrainDistributedCliTest, ResumedGroupEqualsUninterruptedGroup) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2-dropout", 2, /*dropout=*/0.1);
  // The uninterrupted group is launched the torchrun way, through the environment.
  RunTwoRanks(dir, "whole", config, dir + "/whole", {}, /*via_environment=*/true);
  RunTwoRanks(dir, "first", config, dir + "/split", {"--stop-at", "2"});
  EXPECT_EQ(LoadModelForInference(dir + "/split/checkpoint.pt").step, 2);
  RunTwoRanks(dir, "rest", config, dir + "/split", {"--resume"});
  EXPECT_EQ(MaxParameterDifference(dir + "/whole/checkpoint.pt", dir + "/split/checkpoint.pt"),
            0.0);
  EXPECT_EQ(TrainRows(dir + "/whole/train_log.csv"), TrainRows(dir + "/split/train_log.csv"));
  EXPECT_EQ(TrainRows(dir + "/split/train_log.csv").size(), 3u);
}

// --resume without a checkpoint: rank 0 says why, and rank 1 stops with rank 0's reason.
TEST(TrainDistributedCliTest, WhenRankZeroCannotStartTheOthersSayWhy) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  const int port = FreePort();
  const std::vector<std::string> extra = {"--resume", "--dist-timeout", "30"};
  Child rank0(RankArgs(config, dir + "/run", 0, port, extra), {}, dir + "/rank0");
  Child rank1(RankArgs(config, dir + "/run", 1, port, extra), {}, dir + "/rank1");
  EXPECT_EQ(rank0.Wait(60), 1);
  EXPECT_EQ(rank1.Wait(60), 1);
  const std::string missing = "checkpoint " + dir + "/run/checkpoint.pt: file does not exist";
  EXPECT_EQ(rank0.err(), "occplan: error: " + missing + "\n");
  EXPECT_EQ(rank1.err(), "occplan: error: train: rank 1 of 2: rank 0 could not start the run: " +
                             missing + "\n");
}

// Ranks given different settings (here --steps) all stop before anything is written; the rank
// that differs names the difference.
TEST(TrainDistributedCliTest, RanksWithDifferentSettingsStopBeforeWriting) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  const int port = FreePort();
  Child rank0(RankArgs(config, dir + "/run", 0, port, {"--steps", "3"}), {}, dir + "/rank0");
  Child rank1(RankArgs(config, dir + "/run", 1, port, {"--steps", "4"}), {}, dir + "/rank1");
  EXPECT_EQ(rank0.Wait(60), 1);
  EXPECT_EQ(rank1.Wait(60), 1);
  EXPECT_EQ(rank1.err(),
            "occplan: error: train: rank 1 of 2: this rank's settings differ from rank 0's: "
            "'  steps: 4' here, '  steps: 3' on rank 0\n");
  const std::string err0 = rank0.err();
  EXPECT_THAT(err0, HasSubstr("occplan: error: train: rank 0 of 2: 1 rank(s) run other settings "
                              "than rank 0"));
  EXPECT_EQ(std::count(err0.begin(), err0.end(), '\n'), 1) << err0;
  EXPECT_FALSE(fs::exists(dir + "/run"));
}

/// Starts a long two-rank run, waits until rank 0 has logged a step, sends `signal` to rank 1
/// and expects rank 0 to stop within `within_s` with one line holding `reason`.
void ExpectRankZeroStopsWhenItsPeer(int signal, double timeout_s, double within_s,
                                    const std::string& reason) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  const int port = FreePort();
  char timeout_text[32];
  std::snprintf(timeout_text, sizeof timeout_text, "%g", timeout_s);
  const std::vector<std::string> extra = {"--steps", "100000", "--validation-samples", "0",
                                          "--dist-timeout", timeout_text};
  Child rank0(RankArgs(config, dir + "/run", 0, port, extra), {}, dir + "/rank0");
  Child rank1(RankArgs(config, dir + "/run", 1, port, extra), {}, dir + "/rank1");
  const auto start = std::chrono::steady_clock::now();
  while (TrainRows(dir + "/run/train_log.csv").empty() && Seconds(start) < 60.0)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_FALSE(TrainRows(dir + "/run/train_log.csv").empty()) << rank0.err() << rank1.err();
  const auto signalled = std::chrono::steady_clock::now();
  rank1.Signal(signal);
  EXPECT_EQ(rank0.Wait(within_s + 30.0), 1) << rank0.err();
  const double stopped_after = Seconds(signalled);
  EXPECT_LT(stopped_after, within_s);
  // Rank 0's stderr has its progress lines, then the error as the one last line.
  const std::string err = rank0.err();
  ASSERT_FALSE(err.empty());
  const std::size_t last = err.rfind('\n', err.size() - 2);
  const std::string last_line = err.substr(last == std::string::npos ? 0 : last + 1);
  EXPECT_EQ(last_line.rfind("occplan: error: train: rank 0 of 2: ", 0), 0u) << err;
  EXPECT_THAT(last_line, HasSubstr(reason));
  EXPECT_EQ(err.find("error"), err.size() - last_line.size() + std::string("occplan: ").size())
      << "an error before the last line: " << err;
  std::printf("rank 0 stopped %.2f s after the signal: %s", stopped_after, last_line.c_str());
}

// A peer killed mid-run: its sockets close, and rank 0 stops at its next collective at once,
// long before the timeout.
TEST(TrainDistributedCliTest, APeerKilledMidRunStopsTheOtherWithOneLine) {
  ExpectRankZeroStopsWhenItsPeer(SIGKILL, 60.0, 15.0, "failed");
}

// A peer that stalls (stopped, its sockets open): rank 0 gives up after the timeout.
TEST(TrainDistributedCliTest, APeerThatStallsIsGivenUpAfterTheTimeout) {
  ExpectRankZeroStopsWhenItsPeer(SIGSTOP, 3.0, 3.0 + 10.0, "imed out");
}

// Rank 0 started alone from the command line stops after --dist-timeout, before it writes.
TEST(TrainDistributedCliTest, ARankStartedAloneStopsAfterTheTimeoutAndWritesNothing) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  const int port = FreePort();
  Child alone(RankArgs(config, dir + "/out", 0, port, {"--dist-timeout", "3"}), {},
              dir + "/alone");
  EXPECT_EQ(alone.Wait(30), 1);
  EXPECT_GE(alone.seconds(), 2.9);
  EXPECT_LT(alone.seconds(), 10.0);
  const std::string err = alone.err();
  EXPECT_THAT(err, HasSubstr("occplan: error: train: rank 0 of 2: only 1 of 2 ranks joined "
                             "127.0.0.1:" + std::to_string(port) + " within 3 s"));
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(dir + "/out"));
}

TEST(TrainDistributedCliTest, BadFlagsAndEnvironmentGiveOneLineErrorsAndWriteNothing) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  const std::string out = dir + "/out";
  struct Case {
    std::vector<std::string> flags;
    std::vector<std::string> env;
    std::string expected;
  };
  std::vector<Case> cases = {
      {{"--world-size", "0"}, {}, "--world-size 0: the world size must be >= 1"},
      {{"--world-size", "two"}, {}, "--world-size two: not an integer"},
      {{"--world-size", "2", "--rank", "2"}, {},
       "--rank 2: the rank must be in [0, 2) (--world-size 2)"},
      {{"--rank", "1"}, {}, "--rank 1: the rank must be in [0, 1) (world size 1 (default))"},
      {{"--world-size", "2", "--master", "127.0.0.1:70000"}, {},
       "--master '127.0.0.1:70000': the port '70000' is not an integer in [1, 65535]"},
      {{"--world-size", "2", "--master", "127.0.0.1"}, {},
       "--master '127.0.0.1': expected ADDR:PORT"},
      {{"--dist-timeout", "0"}, {}, "--dist-timeout 0"},
      {{"--device", "gpu"}, {}, "--device gpu: expected cpu or cuda"},
      {{}, {"WORLD_SIZE=2", "RANK=2"}, "RANK=2: the rank must be in [0, 2) (WORLD_SIZE=2)"},
      {{}, {"WORLD_SIZE=2", "RANK=0", "MASTER_PORT=abc"},
       "MASTER_PORT=abc: the port must be an integer in [1, 65535]"},
      // Flags win over the environment, also when the flags are the wrong ones.
      {{"--world-size", "2", "--rank", "2"}, {"WORLD_SIZE=4", "RANK=3"},
       "--rank 2: the rank must be in [0, 2) (--world-size 2)"},
  };
  if (!torch::cuda::is_available())
    cases.push_back({{"--device", "cuda"}, {}, "--device cuda: this LibTorch build has no CUDA"});
  for (const Case& c : cases) {
    SCOPED_TRACE(c.expected);
    std::vector<std::string> args = {"train", "--config", config, "--out", out};
    args.insert(args.end(), c.flags.begin(), c.flags.end());
    Child child(args, c.env, dir + "/case");
    EXPECT_EQ(child.Wait(30), 1);
    const std::string err = child.err();
    EXPECT_THAT(err, HasSubstr("occplan: error: " + c.expected));
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(TrainDistributedCliTest, FlagsWinOverABrokenEnvironment) {
  const std::string dir = occplan::testing::TempDir();
  const std::string config = WriteConfig(dir, "tiny-b2", 2);
  Child child({"train", "--config", config, "--out", dir + "/out", "--world-size", "1", "--rank",
               "0", "--master", "127.0.0.1:1", "--steps", "1", "--validation-samples", "0"},
              {"WORLD_SIZE=3", "RANK=7", "MASTER_ADDR=", "MASTER_PORT=bad"}, dir + "/run");
  EXPECT_EQ(child.Wait(60), 0) << child.err();
  EXPECT_TRUE(fs::exists(dir + "/out/checkpoint.pt"));
}

}  // namespace
}  // namespace occplan::train
