// SPDX-License-Identifier: MIT
// Where the time of `calibctl solve` goes, stage by stage, on a recording (default: the Xsens
// CSV), against the floor of any process on this machine:
//   processes, spawned side by side in every run (same load for all three):
//     /bin/true                        the cost of fork + exec + exit alone
//     calibctl --help                  start-up: loading, relocation, static initialisers, CLI
//     calibctl solve --model m9 --method autocal --units counts --g G FILE   (issue 10's command)
//   in this process, as calibctl runs them: CSV parse, static detection, and the solve split
//   into the fit (floor iterations, uncertainty, verdict), the leave-one-pose-out refits and
//   the model advice (each measured as the difference of solves with and without it).
// Medians over N runs of wall time, CPU time (user + sys) and page faults: the machine is
// shared, so compare the figures of one run with each other, and CPU more than wall.
//   bench_offline_pipeline [FILE.csv] [N=21] [--g G]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "calib/solver_io/csv_recording.hpp"

namespace {

double cpu_now_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

long minor_faults() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_minflt;
}

// Wall time, CPU time and page faults (first touches of memory: on a virtual machine each costs
// about as much as 10 µs of arithmetic) of one stage over the runs.
struct Sample {
  std::vector<double> wall, cpu, faults;
  double wall_ms() const { return 1e3 * median(wall); }
  double cpu_ms() const { return 1e3 * median(cpu); }
  void print(const char* name) const {
    std::printf("%-34s wall %8.2f ms   cpu %8.2f ms   page faults %6.0f\n", name, wall_ms(), cpu_ms(), median(faults));
  }
};

// Times one in-process stage into `s`; returns what the stage returned.
template <typename F>
auto timed(Sample& s, F&& f) {
  const double w = wall_now_s(), c = cpu_now_s();
  const long pf = minor_faults();
  auto r = f();
  s.wall.push_back(wall_now_s() - w);
  s.cpu.push_back(cpu_now_s() - c);
  s.faults.push_back(static_cast<double>(minor_faults() - pf));
  return r;
}

// Wall and CPU (user + sys of the child) of one process run, its output to /dev/null.
bool spawn(const std::vector<std::string>& args, Sample& s) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const double w0 = wall_now_s();
  const pid_t pid = fork();
  if (pid == 0) {
    if (std::freopen("/dev/null", "w", stdout) == nullptr) _exit(127);
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  s.wall.push_back(wall_now_s() - w0);
  s.cpu.push_back(static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                  1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec));
  s.faults.push_back(static_cast<double>(ru.ru_minflt));
  // solve exits 1 when it rejects; 127 is a failed exec, and a signal is a crash.
  return WIFEXITED(status) && WEXITSTATUS(status) != 127;
}

// Median of the per-run differences a − b (stages measured as "with" minus "without").
Sample difference(const Sample& a, const Sample& b) {
  Sample d;
  for (std::size_t i = 0; i < a.wall.size() && i < b.wall.size(); ++i) {
    d.wall.push_back(a.wall[i] - b.wall[i]);
    d.cpu.push_back(a.cpu[i] - b.cpu[i]);
    d.faults.push_back(a.faults[i] - b.faults[i]);
  }
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calib;
  std::string file = std::string(CALIB_SOURCE_DIR) + "/tests/fixtures/real/xsens-mti/xsens_mti.csv";
  int n = 21;
  std::string g = "9.81744";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--g" && i + 1 < argc)
      g = argv[++i];
    else if (!a.empty() && a.find_first_not_of("0123456789") == std::string::npos)
      n = std::max(1, std::stoi(a));
    else
      file = a;
  }
  const std::string calibctl = std::string(CALIB_BINARY_DIR) + "/tools/calibctl";
  const std::vector<std::string> solve_cmd = {calibctl,  "solve",  "--model", "m9", "--method", "autocal",
                                              "--units", "counts", "--g",     g,    file};
  Sample bin_true, help, whole, parse, detect, fit, with_lopo, full;
  std::size_t poses = 0;
  for (int run = 0; run < n; ++run) {
    if (!spawn({"/bin/true"}, bin_true) || !spawn({calibctl, "--help"}, help) || !spawn(solve_cmd, whole)) {
      std::fprintf(stderr, "a spawned process failed (is %s built?)\n", calibctl.c_str());
      return 1;
    }
    auto rec = timed(parse, [&] { return solver_io::read_csv(file); });
    if (!rec) {
      std::fprintf(stderr, "%s\n", rec.error().message.c_str());
      return 1;
    }
    auto rep = timed(detect, [&] { return solver::detect_static(rec->rec, {}); });
    if (!rep) return 1;
    poses = rep->poses.size();
    solver::SolveOptions opt;  // as calibctl --units counts --g G: m9 autocal, quantum 1 count
    opt.g_mps2 = std::stod(g);
    opt.quantum_units = 1.0;
    solver::SolveOptions no_lopo = opt;
    no_lopo.compute_lopo = false;  // the model advice needs the LOPO errors: off too
    solver::SolveOptions no_advice = opt;
    no_advice.advise_models = false;
    if (!timed(fit, [&] { return solver::solve(rep->poses, no_lopo); }) ||
        !timed(with_lopo, [&] { return solver::solve(rep->poses, no_advice); }) ||
        !timed(full, [&] { return solver::solve(rep->poses, opt); }))
      return 1;
  }
  std::printf("%s: %zu still poses, medians of %d runs, m9 autocal --units counts --g %s\n", file.c_str(), poses, n,
              g.c_str());
  bin_true.print("/bin/true (process floor)");
  help.print("calibctl --help (start-up)");
  Sample startup = difference(help, bin_true);
  startup.print("  start-up above /bin/true");
  parse.print("CSV parse");
  detect.print("static detection");
  full.print("solve (as calibctl runs it)");
  fit.print("  fit, floor, uncertainty, verdict");
  difference(with_lopo, fit).print("  leave-one-pose-out refits");
  difference(full, with_lopo).print("  model advice");
  whole.print("calibctl solve (whole process)");
  std::printf("ratios in this run: solve/true %.2f, solve/help %.2f, help/true %.2f (wall)\n",
              whole.wall_ms() / bin_true.wall_ms(), whole.wall_ms() / help.wall_ms(),
              help.wall_ms() / bin_true.wall_ms());
  std::printf(
      "target (issue 10): whole process <= 23 ms (imu_tk's calibrateAcc alone: 230 ms on this machine "
      "class): wall %.1f ms (%s), cpu %.1f ms (%s)\n",
      whole.wall_ms(), whole.wall_ms() <= 23.0 ? "met" : "not met", whole.cpu_ms(),
      whole.cpu_ms() <= 23.0 ? "met" : "not met");
  return 0;
}
