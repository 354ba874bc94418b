// fault_injection: kills `occplan train`, `occplan evaluate` and `occplan compare` with SIGKILL
// at random points (seeded, printed) and checks what the kills leave behind and what a rerun
// gives (docs/reliability.md, "Faults").
//
//   train     a tiny MatchInformer is trained once uninterrupted, then again with a kill at a
//             random time of each run, resumed with --resume, until it finishes. After every
//             kill every file in the run's directory must be complete (the checkpoint loads
//             with its optimiser state, config.yaml parses) and any other file must be a
//             temporary file of WriteFileAtomically (NAME.tmp.XXXXXX), never a final name.
//             At the end the two checkpoints must hold the same bits: every parameter,
//             buffer and AdamW state tensor, the step, the data position and the generator
//             state; and the logs the same rows (without the elapsed-time column).
//   evaluate  an evaluation of the trained model, killed at random times (each killed run
//             into an empty directory) and rerun in the directory the last kill left: after
//             each kill every result file present must be complete and identical to the
//             uninterrupted run's; the rerun's files must all be.
//   compare   the same for a comparison of three predictors on two scenes, with the measured
//             times left out of the comparison (they are the time the work took).
//
// One summary line per check; exit status 0 when every check passed, 1 otherwise, 2 for a
// bad command line or a run that could not be started. `--compare-checkpoints A B` only
// compares two checkpoints bit for bit (exit 0: identical, 1: different).
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../tests/tiny_model_config.h"
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/sim/compare.h"
#include "occplan/train/checkpoint.h"
#include "occplan/train/trainer.h"

namespace fs = std::filesystem;

namespace occplan::tools {
namespace {

struct Flags {
  std::string occplan = OCCPLAN_CLI;
  std::string source_dir = OCCPLAN_SOURCE_DIR;
  std::string work_parent;  ///< Where the work directory is made ("": the system's temp dir).
  std::uint64_t seed = 1;
  int train_kills = 10;
  int evaluate_kills = 3;
  int compare_kills = 3;
  int steps = 40;
  int evaluate_samples = 24;
  bool keep = false;
};

void Usage() {
  std::fprintf(stderr,
               "usage: fault_injection [--seed S] [--train-kills N] [--evaluate-kills N] "
               "[--compare-kills N] [--steps N] [--evaluate-samples N] [--work DIR] [--keep] "
               "[--occplan PATH] [--source-dir DIR]\n"
               "       fault_injection --compare-checkpoints A.pt B.pt\n");
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

std::string Fixed(double value, int digits = 2) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

/// How one run of the CLI ended.
struct RunOutcome {
  bool killed = false;  ///< We sent SIGKILL before it exited.
  int exit_code = -1;   ///< Its exit status (128 + N for a signal N).
  double seconds = 0.0;
  double first_file_s = -1.0;  ///< When the watched directory first held a file (-1: never).
  double killed_at_s = -1.0;   ///< When SIGKILL was sent (-1: never).
  double last_change_s = -1.0; ///< When the watched directory's entries last changed.
};

/// When to kill a running command: polled every few milliseconds with the seconds since its
/// start; returns the delay [s] from now after which to send SIGKILL (< 0: not yet known).
using KillRule = std::function<double(double elapsed_s)>;

/// A kill `seconds` after the start.
KillRule After(double seconds) {
  return [seconds](double elapsed_s) { return std::max(0.0, seconds - elapsed_s); };
}

/// Runs the CLI with `args` in `cwd` (stdout and stderr to `log`); sends SIGKILL when `kill`
/// says so (null: never). With `watch`, notes when that directory first holds a file.
RunOutcome RunCli(const Flags& flags, const std::vector<std::string>& args, const std::string& cwd,
                  const std::string& log, const KillRule& kill, const std::string& watch = "") {
  std::vector<std::string> strings = {flags.occplan};
  strings.insert(strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : strings) argv.push_back(s.data());
  argv.push_back(nullptr);
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    // Only async-signal-safe calls between fork and exec.
    if (::chdir(cwd.c_str()) != 0) ::_exit(126);
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (in < 0 || out < 0) ::_exit(126);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(out, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  RunOutcome outcome;
  double kill_at = -1.0;
  std::size_t watched_entries = 0;
  for (;;) {
    int status = 0;
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) {
      outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      break;
    }
    if (kill && kill_at < 0.0) {
      const double elapsed = Seconds(start);
      const double delay = kill(elapsed);
      if (delay >= 0.0) kill_at = elapsed + delay;
    }
    if (kill_at >= 0.0 && Seconds(start) >= kill_at) {
      outcome.killed_at_s = Seconds(start);
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      // It may have exited on its own between the poll and the signal.
      outcome.killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
      outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      break;
    }
    if (!watch.empty()) {
      std::error_code error;
      std::size_t entries = 0;
      if (fs::is_directory(watch, error))
        for (auto it = fs::directory_iterator(watch, error); !error && it != fs::directory_iterator();
             it.increment(error))
          ++entries;
      if (entries > 0 && outcome.first_file_s < 0.0) outcome.first_file_s = Seconds(start);
      if (entries != watched_entries) outcome.last_change_s = Seconds(start);
      watched_entries = entries;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  outcome.seconds = Seconds(start);
  return outcome;
}

/// The last line of a log file, for messages.
std::string LastLine(const std::string& path) {
  std::string text;
  try {
    text = ReadWholeFile(path);
  } catch (const std::exception&) {
    return "";
  }
  while (!text.empty() && text.back() == '\n') text.pop_back();
  return text.substr(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1);
}

/// A check's outcome: its failures (empty: passed).
struct Check {
  std::string name;
  std::vector<std::string> failures;
  void Fail(const std::string& what) {
    failures.push_back(what);
    std::fprintf(stderr, "  %s: FAILED: %s\n", name.c_str(), what.c_str());
  }
};

/// Whether `name` is a temporary file of WriteFileAtomically for one of `finals`: FINAL.tmp.XXXXXX
/// with six letters or digits. (Matched by hand: <regex> sets off GCC's -Wmaybe-uninitialized
/// in libstdc++ under the asan preset, a false positive that -Werror makes a build failure.)
bool IsTemporaryOf(const std::string& name, const std::set<std::string>& finals) {
  constexpr std::size_t kSuffix = 6;
  const std::string marker = ".tmp.";
  if (name.size() < marker.size() + kSuffix + 1) return false;
  const std::size_t at = name.size() - kSuffix - marker.size();
  if (name.compare(at, marker.size(), marker) != 0) return false;
  for (std::size_t i = name.size() - kSuffix; i < name.size(); ++i)
    if (!std::isalnum(static_cast<unsigned char>(name[i]))) return false;
  return finals.count(name.substr(0, at)) > 0;
}

/// "CHECK: kill points: A, B, ...", one line.
void PrintKillPoints(const std::string& check, const std::vector<std::string>& points) {
  std::printf("%s: kill points: ", check.c_str());
  for (std::size_t i = 0; i < points.size(); ++i)
    std::printf("%s%s", i ? ", " : "", points[i].c_str());
  std::printf("\n");
}

// ---------------------------------------------------------------------------------------------
// Training.

/// The tests' tiny MatchInformer (tests/tiny_model_config.h) with a checkpoint every other
/// step.
model::ModelConfig TinyConfig(int steps) {
  model::ModelConfig c = testing::TinyModelArchitecture();
  c.train.steps = steps;
  c.train.batch_size = 2;
  c.train.lr_peak = 1e-3;
  c.train.warmup_steps = 3;
  c.train.validation_interval = 5;
  c.train.checkpoint_interval = 2;
  c.train.seed = 7;
  return c;
}

/// Everything a checkpoint holds, loaded the way --resume loads it.
struct LoadedCheckpoint {
  model::ModelConfig config;
  model::Informer network{nullptr};
  std::unique_ptr<torch::optim::AdamW> optimizer;
  train::TrainingProgress progress;
  torch::Tensor rng_state;
};

LoadedCheckpoint LoadWhole(const std::string& path) {
  LoadedCheckpoint c;
  c.config = train::ReadCheckpointConfig(path);
  c.network = model::Informer(c.config);
  c.optimizer =
      std::make_unique<torch::optim::AdamW>(train::MakeOptimizer(c.config, c.network));
  c.progress = train::LoadCheckpoint(path, c.config, c.network, c.optimizer.get());
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  std::lock_guard<std::mutex> lock(generator.mutex());
  c.rng_state = generator.get_state();
  return c;
}

/// Whether two tensors hold the same dtype, shape and bytes.
bool SameBits(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.defined() != b.defined()) return false;
  if (!a.defined()) return true;
  if (a.scalar_type() != b.scalar_type() || !a.sizes().equals(b.sizes())) return false;
  const torch::Tensor ca = a.detach().cpu().contiguous(), cb = b.detach().cpu().contiguous();
  return std::memcmp(ca.data_ptr(), cb.data_ptr(), ca.nbytes()) == 0;
}

/// Compares two checkpoints bit for bit; returns "" when they are the same, else the first
/// difference. `tensors` counts the tensors compared.
std::string CompareCheckpoints(const std::string& a_path, const std::string& b_path,
                               int* tensors) {
  LoadedCheckpoint a = LoadWhole(a_path), b = LoadWhole(b_path);
  *tensors = 0;
  if (model::ModelConfigToYaml(a.config) != model::ModelConfigToYaml(b.config))
    return "the stored configurations differ";
  if (a.progress.step != b.progress.step || a.progress.next_sample != b.progress.next_sample)
    return "progress differs: step " + std::to_string(a.progress.step) + " vs " +
           std::to_string(b.progress.step);
  ++*tensors;
  if (!SameBits(a.rng_state, b.rng_state)) return "the generator states differ";
  const auto pa = a.network->named_parameters(), pb = b.network->named_parameters();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    ++*tensors;
    if (!SameBits(pa[i].value(), pb[i].value())) {
      const double diff = (pa[i].value() - pb[i].value()).abs().max().item<double>();
      char text[32];
      std::snprintf(text, sizeof text, "%.3g", diff);
      return "parameter " + pa[i].key() + " differs (max |difference| " + text + ")";
    }
  }
  const auto ba = a.network->named_buffers(), bb = b.network->named_buffers();
  for (std::size_t i = 0; i < ba.size(); ++i) {
    ++*tensors;
    if (!SameBits(ba[i].value(), bb[i].value())) return "buffer " + ba[i].key() + " differs";
  }
  // AdamW's state, parameter by parameter.
  const auto& ga = a.optimizer->param_groups(), & gb = b.optimizer->param_groups();
  for (std::size_t g = 0; g < ga.size(); ++g) {
    for (std::size_t i = 0; i < ga[g].params().size(); ++i) {
      const auto key = [](const torch::Tensor& p) {
        return c10::guts::to_string(p.unsafeGetTensorImpl());
      };
      const auto ia = a.optimizer->state().find(key(ga[g].params()[i]));
      const auto ib = b.optimizer->state().find(key(gb[g].params()[i]));
      const bool has_a = ia != a.optimizer->state().end(), has_b = ib != b.optimizer->state().end();
      const std::string which = "optimiser state of parameter " + pa[i].key();
      if (has_a != has_b) return which + ": present in one checkpoint only";
      if (!has_a) continue;
      const auto& sa = static_cast<const torch::optim::AdamWParamState&>(*ia->second);
      const auto& sb = static_cast<const torch::optim::AdamWParamState&>(*ib->second);
      *tensors += 3;
      if (sa.step() != sb.step()) return which + ": step differs";
      if (!SameBits(sa.exp_avg(), sb.exp_avg())) return which + ": exp_avg differs";
      if (!SameBits(sa.exp_avg_sq(), sb.exp_avg_sq())) return which + ": exp_avg_sq differs";
      if (!SameBits(sa.max_exp_avg_sq(), sb.max_exp_avg_sq()))
        return which + ": max_exp_avg_sq differs";
    }
  }
  return "";
}

/// The rows of a training log without the elapsed-time column (the last).
std::vector<std::string> LogRows(const std::string& path) {
  std::vector<std::string> rows;
  std::istringstream in(ReadWholeFile(path));
  for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

/// After a kill: what is in the training directory. Returns the checkpoint's step (-1: none).
std::int64_t CheckTrainingDirectory(const std::string& dir, const std::string& config_yaml,
                                    Check& check, std::set<std::string>* temporaries,
                                    const std::string& when) {
  static const std::set<std::string> finals = {"checkpoint.pt", "config.yaml", "train_log.csv"};
  std::int64_t step = -1;
  if (!fs::exists(dir)) return step;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const std::string path = entry.path().string();
    if (IsTemporaryOf(name, finals)) {
      temporaries->insert(name);
      continue;
    }
    if (!finals.count(name)) {
      check.Fail(when + ": unexpected file " + path);
      continue;
    }
    try {
      if (name == "checkpoint.pt") {
        step = LoadWhole(path).progress.step;
      } else if (name == "config.yaml") {
        if (model::ModelConfigToYaml(model::LoadModelConfigYaml(path)) != config_yaml)
          check.Fail(when + ": " + path + " is not the run's configuration");
      } else {
        // The log is appended row by row (docs/training.md): its last row may be cut by a
        // kill, and --resume drops every row after the checkpoint. Its header must be whole.
        const std::string text = ReadWholeFile(path);
        if (text.rfind("kind,step,", 0) != 0) check.Fail(when + ": " + path + " has no header");
      }
    } catch (const std::exception& e) {
      check.Fail(when + ": " + e.what());
    }
  }
  return step;
}

Check TrainCheck(const Flags& flags, const std::string& work, std::mt19937_64& rng) {
  Check check{"train", {}};
  const std::string dir = work + "/train";
  fs::create_directories(dir);
  const model::ModelConfig config = TinyConfig(flags.steps);
  const std::string config_yaml = model::ModelConfigToYaml(config);
  WriteFileAtomically(dir + "/tiny.yaml", config_yaml);
  const std::vector<std::string> base = {"train",   "--config", "tiny.yaml", "--threads",
                                         "1",       "--validation-samples", "4"};
  std::vector<std::string> args = base;
  args.insert(args.end(), {"--out", "whole"});
  const RunOutcome whole = RunCli(flags, args, dir, dir + "/whole.log", nullptr);
  if (whole.exit_code != 0) {
    check.Fail("the uninterrupted run failed: " + LastLine(dir + "/whole.log"));
    return check;
  }
  // The run's start-up (LibTorch, the first samples) and per-step times, from its log.
  const std::vector<std::string> rows = LogRows(dir + "/whole/train_log.csv");
  double training_s = 0.0;
  {
    std::istringstream in(ReadWholeFile(dir + "/whole/train_log.csv"));
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) training_s = std::atof(line.substr(line.rfind(',') + 1).c_str());
  }
  const double startup_s = std::max(0.05, whole.seconds - training_s);
  const double step_s = training_s / flags.steps;
  std::printf("train: uninterrupted run of %d steps took %.2f s (start-up %.2f s, %.3f s/step)\n",
              flags.steps, whole.seconds, startup_s, step_s);

  // Killed and resumed until it finishes. Kills 2, 5, 8, ... come at a time drawn uniformly
  // over the uninterrupted run's start-up (LibTorch, reading the checkpoint, rewriting
  // config.yaml and the log); the others once the run has logged a step, plus a delay drawn
  // uniformly over one step's time: they land in steps, validation passes and checkpoint
  // writes. Those steps are drawn uniformly from 1 .. steps beforehand and taken in order
  // (a step the run's checkpoint has passed is replaced by the next one after it).
  const int step_kills = flags.train_kills - (flags.train_kills + 1) / 3;
  std::vector<std::int64_t> targets;
  for (int k = 0; k < step_kills; ++k)
    targets.push_back(std::uniform_int_distribution<std::int64_t>(1, flags.steps)(rng));
  std::sort(targets.begin(), targets.end());
  std::size_t next_target = 0;
  int kills = 0, runs = 0, resumes = 0;
  std::set<std::string> temporaries;
  std::vector<std::string> points;
  std::int64_t step = -1;
  const std::string log_path = dir + "/killed/train_log.csv";
  for (;;) {
    args = base;
    args.insert(args.end(), {"--out", "killed"});
    if (fs::exists(dir + "/killed/checkpoint.pt")) {
      args.push_back("--resume");
      ++resumes;
    }
    KillRule rule;
    std::string point;
    if (kills < flags.train_kills) {
      if ((kills + 1) % 3 == 2) {
        const double at = std::uniform_real_distribution<double>(0.0, startup_s)(rng);
        rule = After(at);
        point = "start-up + " + Fixed(at) + " s";
      } else {
        const std::int64_t from = std::max<std::int64_t>(step, 0);
        const std::int64_t target =
            std::min<std::int64_t>(flags.steps, std::max(targets.at(next_target++), from + 1));
        const double delay = std::uniform_real_distribution<double>(0.0, step_s)(rng);
        point = "step " + std::to_string(target) + " + " + Fixed(delay, 3) + " s";
        // The log of an earlier run holds rows this run will drop: wait for this run's log
        // (WriteFileAtomically gives it a new inode) to reach the step.
        std::error_code error;
        struct stat before_stat {};
        const ino_t before = ::stat(log_path.c_str(), &before_stat) == 0 ? before_stat.st_ino : 0;
        const std::string row = "\ntrain," + std::to_string(target) + ",";
        rule = [log_path, before, row, delay](double) {
          struct stat now {};
          if (::stat(log_path.c_str(), &now) != 0 || now.st_ino == before) return -1.0;
          std::string text;
          try {
            text = ReadWholeFile(log_path);
          } catch (const std::exception&) {
            return -1.0;
          }
          return text.find(row) != std::string::npos ? delay : -1.0;
        };
      }
    }
    ++runs;
    const RunOutcome run = RunCli(flags, args, dir, dir + "/killed.log", rule);
    if (!run.killed) {
      if (run.exit_code != 0) check.Fail("run " + std::to_string(runs) + " failed: " +
                                         LastLine(dir + "/killed.log"));
      if (rule) points.push_back(point + ": the run finished first");
      break;
    }
    ++kills;
    const std::int64_t before = step;
    step = CheckTrainingDirectory(dir + "/killed", config_yaml, check, &temporaries,
                                  "after kill " + std::to_string(kills));
    points.push_back(point + " (" + Fixed(run.killed_at_s) + " s; " +
                     (before < 0 ? std::string("fresh") : "from " + std::to_string(before)) +
                     " -> " + (step < 0 ? std::string("no checkpoint") : std::to_string(step)) +
                     ")");
    std::printf("train: kill %d at %s (%.2f s after the start of run %d); checkpoint at step %s\n",
                kills, point.c_str(), run.killed_at_s, runs,
                step < 0 ? "none" : std::to_string(step).c_str());
    std::fflush(stdout);
    if (runs > 20 * std::max(1, flags.train_kills)) {
      check.Fail("no end after " + std::to_string(runs) + " runs");
      return check;
    }
  }
  if (kills < flags.train_kills)
    check.Fail("only " + std::to_string(kills) + " kills landed before the run finished (of " +
               std::to_string(flags.train_kills) + "); give more --steps");
  if (flags.train_kills > 0 && resumes == 0)
    check.Fail("no kill came after a checkpoint: --resume was never exercised");
  int tensors = 0;
  std::string difference;
  try {
    difference = CompareCheckpoints(dir + "/whole/checkpoint.pt", dir + "/killed/checkpoint.pt",
                                    &tensors);
  } catch (const std::exception& e) {
    difference = e.what();
  }
  if (!difference.empty()) check.Fail("final checkpoints: " + difference);
  const bool same_bytes = ReadWholeFile(dir + "/whole/checkpoint.pt") ==
                          ReadWholeFile(dir + "/killed/checkpoint.pt");
  if (LogRows(dir + "/killed/train_log.csv") != rows)
    check.Fail("the logs' rows differ (elapsed time left out)");
  if (ReadWholeFile(dir + "/killed/config.yaml") != ReadWholeFile(dir + "/whole/config.yaml"))
    check.Fail("config.yaml differs");
  PrintKillPoints("train", points);
  std::printf(
      "SUMMARY train: %s: %d kills over %d runs (%d resumed from a checkpoint), every file "
      "complete after each kill; %s; final "
      "checkpoint %s (%d tensors: parameters, buffers, AdamW state, generator), files %s; log "
      "rows %s; %d temporary files left by kills during a write\n",
      check.failures.empty() ? "PASS" : "FAIL", kills, runs, resumes,
      check.failures.empty() ? "no failure" : (std::to_string(check.failures.size()) + " failures").c_str(),
      difference.empty() ? "identical bit for bit" : "DIFFERENT", tensors,
      same_bytes ? "byte-identical" : "not byte-identical",
      LogRows(dir + "/killed/train_log.csv") == rows ? "identical" : "DIFFERENT",
      static_cast<int>(temporaries.size()));
  return check;
}

// ---------------------------------------------------------------------------------------------
// Evaluation and comparison: killed runs rerun in the same directory.

/// How a result file is compared with the uninterrupted run's.
using Normalizer = std::function<std::string(const std::string& name, const std::string& text)>;

/// A PNG whose signature and final IEND chunk are present.
bool CompletePng(const std::string& bytes) {
  static const std::string signature = "\x89PNG\r\n\x1a\n";
  static const std::string iend("IEND\xae\x42\x60\x82", 8);
  return bytes.size() > signature.size() + iend.size() && bytes.rfind(signature, 0) == 0 &&
         bytes.compare(bytes.size() - iend.size(), iend.size(), iend) == 0;
}

/// Checks the files in `out` against the reference's: each one present must be complete and
/// (normalised) equal to the reference's; with `all`, every reference file must be present.
void CheckResults(const std::string& out, const std::string& reference,
                  const std::set<std::string>& finals, const std::set<std::string>& unchecked,
                  const Normalizer& normalize, bool all, Check& check,
                  std::set<std::string>* temporaries,
                  int* present, const std::string& when) {
  *present = 0;
  if (fs::exists(out)) {
    for (const auto& entry : fs::directory_iterator(out)) {
      const std::string name = entry.path().filename().string();
      if (IsTemporaryOf(name, finals)) {
        temporaries->insert(out + "/" + name);
        continue;
      }
      if (!finals.count(name)) {
        check.Fail(when + ": unexpected file " + entry.path().string());
        continue;
      }
      ++*present;
      const std::string text = ReadWholeFile(entry.path().string());
      const std::string expected = ReadWholeFile(reference + "/" + name);
      const bool png = name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0;
      if (png && !CompletePng(text)) {
        check.Fail(when + ": " + name + " is not a complete PNG");
        continue;
      }
      if (name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0) {
        if (!nlohmann::json::accept(text)) {
          check.Fail(when + ": " + name + " does not parse as JSON");
          continue;
        }
      }
      if (unchecked.count(name)) continue;
      if (normalize(name, text) != normalize(name, expected))
        check.Fail(when + ": " + name + " differs from the uninterrupted run's");
    }
  }
  if (all) {
    for (const std::string& name : finals)
      if (!fs::exists(out + "/" + name)) check.Fail(when + ": " + name + " is missing");
  }
}

Check KilledRerunCheck(const Flags& flags, const std::string& name, const std::string& root,
                       const std::vector<std::string>& args, int kills,
                       const std::set<std::string>& finals, const std::set<std::string>& unchecked,
                       const Normalizer& normalize, const std::string& excluded,
                       std::mt19937_64& rng) {
  Check check{name, {}};
  // The same relative --out in two directories: the recorded command lines are the same.
  const std::string whole_dir = root + "/whole", killed_dir = root + "/killed";
  fs::create_directories(whole_dir);
  fs::create_directories(killed_dir);
  const RunOutcome whole =
      RunCli(flags, args, whole_dir, whole_dir + "/run.log", nullptr, whole_dir + "/out");
  if (whole.exit_code != 0) {
    check.Fail("the uninterrupted run failed: " + LastLine(whole_dir + "/run.log"));
    return check;
  }
  for (const std::string& f : finals)
    if (!fs::exists(whole_dir + "/out/" + f)) check.Fail("the uninterrupted run wrote no " + f);
  std::printf("%s: uninterrupted run took %.2f s, wrote its results from %.2f s to %.2f s\n",
              name.c_str(), whole.seconds, whole.first_file_s, whole.last_change_s);
  // The results are written at the end, over `writing` seconds (the first file's appearance
  // to the last change of out/'s entries).
  const double writing = std::max(0.0, whole.last_change_s - whole.first_file_s);
  int killed = 0, with_files = 0;
  std::set<std::string> temporaries;
  std::vector<std::string> points;
  for (int k = 0; k < kills; ++k) {
    // Odd kills at a time drawn uniformly over the uninterrupted run's; even ones once this
    // run has begun writing into out/ (a file newer than its start), plus a delay drawn
    // uniformly over the uninterrupted run's writing time.
    KillRule rule;
    std::string point;
    if (k % 2 == 0) {
      const double at = std::uniform_real_distribution<double>(0.0, whole.seconds)(rng);
      rule = After(at);
      point = Fixed(at) + " s";
    } else {
      const double delay = std::uniform_real_distribution<double>(0.0, writing)(rng);
      point = "first write + " + Fixed(delay, 3) + " s";
      const std::string out = killed_dir + "/out";
      const auto launched = fs::file_time_type::clock::now();
      rule = [out, launched, delay](double) {
        std::error_code error;
        if (!fs::is_directory(out, error)) return -1.0;
        for (const auto& entry : fs::directory_iterator(out, error)) {
          const auto written = fs::last_write_time(entry.path(), error);
          if (!error && written >= launched) return delay;
        }
        return -1.0;
      };
    }
    // Each killed run starts without results, so that what it leaves is its own; the rerun
    // starts from what the last kill left.
    fs::remove_all(killed_dir + "/out");
    const RunOutcome run = RunCli(flags, args, killed_dir, killed_dir + "/run.log", rule);
    int present = 0;
    const std::string when = "after kill " + std::to_string(k + 1);
    CheckResults(killed_dir + "/out", whole_dir + "/out", finals, unchecked, normalize, false,
                 check, &temporaries, &present, when);
    if (run.killed) {
      ++killed;
      if (present > 0) ++with_files;
    } else if (run.exit_code != 0) {
      check.Fail("run " + std::to_string(k + 1) + " failed: " + LastLine(killed_dir + "/run.log"));
    }
    points.push_back(point + (run.killed ? " (" + Fixed(run.killed_at_s) + " s)" : " (finished first)") +
                     ": " + std::to_string(present) + " result files");
    std::printf("%s: kill %d at %s: %s; %d result files present\n", name.c_str(), k + 1,
                point.c_str(),
                run.killed ? ("killed at " + Fixed(run.killed_at_s) + " s").c_str()
                           : "finished before the kill",
                present);
    std::fflush(stdout);
  }
  const RunOutcome rerun = RunCli(flags, args, killed_dir, killed_dir + "/run.log", nullptr);
  if (rerun.exit_code != 0) check.Fail("the rerun failed: " + LastLine(killed_dir + "/run.log"));
  int present = 0;
  CheckResults(killed_dir + "/out", whole_dir + "/out", finals, unchecked, normalize, true, check,
               &temporaries, &present, "after the rerun");
  PrintKillPoints(name, points);
  std::printf(
      "SUMMARY %s: %s: %d of %d runs killed (result files present after %d of the kills), "
      "every result file present after a kill complete and equal to the uninterrupted run's; "
      "rerun's %d files equal%s; %d temporary files left by kills during a write\n",
      name.c_str(), check.failures.empty() ? "PASS" : "FAIL", killed, kills, with_files, present,
      excluded.c_str(), static_cast<int>(temporaries.size()));
  return check;
}

/// The measured times, which differ from run to run, are left out of the comparison's files:
/// the JSON's sim::MeasuredTimeKeys() (rows and scenarios; episodes have planning_ms_median
/// only), the same CSV columns, the Markdown tables' "[ms]" columns.
std::string WithoutMeasuredTimes(const std::string& name, const std::string& text) {
  static const std::set<std::string> keys(sim::MeasuredTimeKeys().begin(),
                                          sim::MeasuredTimeKeys().end());
  if (name == "compare.json") {
    nlohmann::json j = nlohmann::json::parse(text);
    for (const char* table : {"rows", "scenarios", "episodes"})
      for (nlohmann::json& row : j[table])
        for (const std::string& key : keys) {
          // Episodes record the median planning time only.
          if (!row.contains(key) && std::string(table) != "episodes")
            throw std::runtime_error("compare.json: a row lacks " + key);
          row.erase(key);
        }
    return j.dump(1);
  }
  const auto split = [](const std::string& line, char separator) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream in(line);
    while (std::getline(in, cell, separator)) cells.push_back(cell);
    return cells;
  };
  std::ostringstream kept;
  std::istringstream in(text);
  std::set<std::size_t> drop;
  for (std::string line; std::getline(in, line);) {
    if (name == "compare.csv" || (name == "compare.md" && line.rfind("|", 0) == 0)) {
      const char separator = name == "compare.csv" ? ',' : '|';
      const std::vector<std::string> cells = split(line, separator);
      const bool header = name == "compare.csv" ? line.rfind("predictor,", 0) == 0
                                                : line.find("| predictor |") != std::string::npos;
      if (header) {
        drop.clear();
        for (std::size_t i = 0; i < cells.size(); ++i)
          if (keys.count(cells[i]) || cells[i].find("[ms]") != std::string::npos) drop.insert(i);
      }
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (!drop.count(i)) kept << cells[i] << separator;
      kept << '\n';
    } else {
      kept << line << '\n';
    }
  }
  return kept.str();
}

int Main(int argc, char** argv) {
  Flags flags;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": needs a value");
      return argv[++i];
    };
    const auto count = [&](int minimum) {
      const std::string v = value();
      std::size_t used = 0;
      int n = 0;
      try {
        n = std::stoi(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != v.size() || n < minimum)
        throw std::invalid_argument(a + " " + v + ": must be an integer >= " +
                                    std::to_string(minimum));
      return n;
    };
    if (a == "--seed") flags.seed = static_cast<std::uint64_t>(count(0));
    else if (a == "--train-kills") flags.train_kills = count(0);
    else if (a == "--evaluate-kills") flags.evaluate_kills = count(0);
    else if (a == "--compare-kills") flags.compare_kills = count(0);
    else if (a == "--steps") flags.steps = count(2);
    else if (a == "--evaluate-samples") flags.evaluate_samples = count(1);
    else if (a == "--work") flags.work_parent = value();
    else if (a == "--occplan") flags.occplan = value();
    else if (a == "--source-dir") flags.source_dir = value();
    else if (a == "--keep") flags.keep = true;
    else if (a == "--compare-checkpoints") {
      // Only this: two checkpoints compared bit for bit.
      const std::string first = value(), second = value();
      torch::set_num_threads(1);
      int tensors = 0;
      const std::string difference = CompareCheckpoints(first, second, &tensors);
      if (difference.empty())
        std::printf("identical bit for bit: %d tensors (parameters, buffers, AdamW state, "
                    "generator), step and data position\n", tensors);
      else
        std::printf("different: %s\n", difference.c_str());
      return difference.empty() ? 0 : 1;
    }
    else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      throw std::invalid_argument(a + ": unknown flag");
    }
  }
  flags.occplan = fs::absolute(flags.occplan).string();
  flags.source_dir = fs::absolute(flags.source_dir).string();
  if (!fs::exists(flags.occplan)) throw std::invalid_argument(flags.occplan + ": no such program");
  std::string parent = flags.work_parent.empty() ? fs::temp_directory_path().string()
                                                 : fs::absolute(flags.work_parent).string();
  fs::create_directories(parent);
  std::string work = parent + "/fault-injection-XXXXXX";
  if (::mkdtemp(work.data()) == nullptr)
    throw std::runtime_error(parent + ": cannot make a work directory: " + std::strerror(errno));
  torch::set_num_threads(1);
  std::printf("fault_injection: seed %llu, %d training kills (%d steps), %d evaluate kills, %d "
              "compare kills, in %s\n",
              static_cast<unsigned long long>(flags.seed), flags.train_kills, flags.steps,
              flags.evaluate_kills, flags.compare_kills, work.c_str());
  std::fflush(stdout);
  std::mt19937_64 rng(flags.seed);
  std::vector<Check> checks;
  const auto started = std::chrono::steady_clock::now();

  checks.push_back(TrainCheck(flags, work, rng));
  std::fflush(stdout);
  const std::string model = work + "/train/whole/checkpoint.pt";
  if (flags.evaluate_kills > 0 && fs::exists(model)) {
    const std::vector<std::string> args = {
        "evaluate", "--model", model, "--levels", "0.5,1", "--samples",
        std::to_string(flags.evaluate_samples), "--threads", "2", "--out", "out"};
    checks.push_back(KilledRerunCheck(
        flags, "evaluate", work + "/evaluate", args, flags.evaluate_kills,
        {"results.json", "results.csv", "results.md", "mcc_2m_by_level.png",
         "mcc_by_distance.png", "positives_per_hidden.png"},
        {}, [](const std::string&, const std::string& text) { return text; },
        " byte for byte (no field left out: an evaluation records no measured time)", rng));
    std::fflush(stdout);
  }
  if (flags.compare_kills > 0) {
    const std::vector<std::string> args = {
        "compare", "--scenarios",
        flags.source_dir + "/scenarios/pedestrian-behind-construction-wall.yaml", "--generated",
        "1", "--seed", "5", "--predictors", "none,oracle,matchinformer", "--models",
        flags.source_dir + "/models", "--duration", "1", "--threads", "2", "--out", "out"};
    checks.push_back(KilledRerunCheck(
        flags, "compare", work + "/compare", args, flags.compare_kills,
        {"compare.json", "compare.csv", "compare.md", "load_hypotheses.png",
         "load_collision_objects.png", "load_planning_ms.png", "collision_vs_progress.png"},
        {"load_planning_ms.png"}, WithoutMeasuredTimes,
        " apart from the measured times (planning_ms_median, planning_ms_p95, "
        "prediction_ms_median and the planning time's parts in compare.json and .csv, the [ms] "
        "columns of compare.md, load_planning_ms.png: checked complete only)",
        rng));
  }
  int failed = 0;
  for (const Check& c : checks) failed += c.failures.empty() ? 0 : 1;
  std::printf("fault_injection: %zu checks, %d failed, %.1f s\n", checks.size(), failed,
              Seconds(started));
  if (failed == 0 && !flags.keep) fs::remove_all(work);
  else std::printf("fault_injection: kept %s\n", work.c_str());
  return failed == 0 ? 0 : 1;
}

}  // namespace
}  // namespace occplan::tools

int main(int argc, char** argv) {
  try {
    return occplan::tools::Main(argc, argv);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "fault_injection: error: %s\n", e.what());
    occplan::tools::Usage();
    return 2;
  } catch (const std::exception& e) {
    std::string message = e.what();
    std::fprintf(stderr, "fault_injection: error: %s\n", message.substr(0, message.find('\n')).c_str());
    return 2;
  }
}
