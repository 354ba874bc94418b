#include "test_utils.h"

#include <sys/wait.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace occplan::testing {
namespace fs = std::filesystem;

std::string SourceDir() { return OCCPLAN_SOURCE_DIR; }

std::string SharedDir() {
  const fs::path shared = fs::path(OCCPLAN_SHARED_DIR);
  std::error_code ec;
  if (fs::is_directory(shared / "data", ec)) return fs::weakly_canonical(shared).string();
  return "";
}

AgentState MakeState(double x, double y, double heading, double length, double width, double vx,
                     double vy) {
  AgentState s;
  s.x = x;
  s.y = y;
  s.heading = heading;
  s.length = length;
  s.width = width;
  s.vx = vx;
  s.vy = vy;
  s.valid = true;
  return s;
}

Track MakeStaticTrack(std::int64_t id, AgentType type, const AgentState& state, int num_steps) {
  Track t;
  t.id = id;
  t.type = type;
  t.states.assign(num_steps, state);
  return t;
}

SceneData MakeSceneData(const std::vector<Track>& others, int num_steps) {
  SceneData d;
  d.scenario_id = "test";
  d.timestamps_s = UniformTimestamps(num_steps);
  d.current_index = std::min(kWomdCurrentIndex, num_steps - 1);
  d.sdc_index = 0;
  d.tracks.push_back(MakeStaticTrack(0, AgentType::kVehicle, MakeState(0, 0), num_steps));
  for (const Track& t : others) d.tracks.push_back(t);
  return d;
}

std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

std::vector<std::string> ScenarioFiles() {
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(SourceDir() + "/scenarios"))
    if (entry.path().extension() == ".yaml") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

namespace {

/// This process's scratch directories under the system's temporary directory: TempDir()'s parent
/// and RunCli()'s captured output.
fs::path ProcessTempRoot() {
  return fs::temp_directory_path() / ("occplan-test-" + std::to_string(::getpid()));
}
fs::path ProcessCliDir() {
  return fs::temp_directory_path() / ("occplan-cli-" + std::to_string(::getpid()));
}

/// Removes the process's scratch directories once its tests have run, so that repeated test runs
/// do not fill the temporary directory (CTest starts one process per test). After a failure the
/// tests' files are kept for inspection and their place printed.
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(ProcessCliDir(), ec);
    const fs::path root = ProcessTempRoot();
    if (!fs::exists(root, ec)) return;
    if (::testing::UnitTest::GetInstance()->Passed())
      fs::remove_all(root, ec);
    else
      std::fprintf(stderr, "occplan tests: the failed run's files are kept in %s\n",
                   root.string().c_str());
  }
};

[[maybe_unused]] ::testing::Environment* const kScratchCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

}  // namespace

std::string TempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "occplan";
  for (char& c : name)
    if (c == '/') c = '_';
  const fs::path dir = ProcessTempRoot() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
}

CliResult RunCli(const std::vector<std::string>& args) {
  const std::string dir = ProcessCliDir().string();
  fs::create_directories(dir);
  const std::string out_path = dir + "/out.txt", err_path = dir + "/err.txt";
  std::string cmd = ShellQuote(OCCPLAN_CLI);
  for (const auto& a : args) cmd += " " + ShellQuote(a);
  cmd += " >" + ShellQuote(out_path) + " 2>" + ShellQuote(err_path) + " </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  if (status != -1 && WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
    // /bin/sh reports a child killed by signal N as exit code 128+N.
  } else if (status != -1 && WIFSIGNALED(status)) {
    r.exit_code = 128 + WTERMSIG(status);
  }
  r.out = ReadFile(out_path);
  r.err = ReadFile(err_path);
  return r;
}

void ExpectOneLineErrorsAndNoOutput(
    const std::vector<std::string>& base,
    const std::vector<std::pair<std::vector<std::string>, std::string>>& cases,
    const std::string& output) {
  for (const auto& [flags, expected] : cases) {
    std::vector<std::string> args = base;
    args.insert(args.end(), flags.begin(), flags.end());
    const CliResult run = RunCli(args);
    SCOPED_TRACE(expected);
    EXPECT_NE(run.exit_code, 0);
    EXPECT_NE(run.err.find(expected), std::string::npos) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_FALSE(fs::exists(output)) << output;
  }
}

}  // namespace occplan::testing
