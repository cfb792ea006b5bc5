// SPDX-License-Identifier: MIT
// Where the time of `calibctl solve` goes, stage by stage, on a recording (default: the Xsens
// CSV): process start-up (`calibctl --help`, spawned), CSV parse, static detection, solve (with
// the leave-one-pose-out refits, the floor iterations and the model advice, as calibctl runs it)
// and the whole `calibctl solve` process. Medians over N runs of wall time and CPU time (CPU is
// the fair figure on a machine shared with other jobs).
//   bench_offline_pipeline [FILE.csv] [N=15] [--g G]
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

struct Sample {
  std::vector<double> wall, cpu;
  void print(const char* name) const {
    std::printf("%-28s wall %8.2f ms   cpu %8.2f ms\n", name, 1e3 * median(wall), 1e3 * median(cpu));
  }
};

// Wall and CPU (user + sys of the child) of one process run.
void spawn(const std::vector<std::string>& args, Sample& s) {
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
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calib;
  std::string file = std::string(CALIB_SOURCE_DIR) + "/tests/fixtures/real/xsens-mti/xsens_mti.csv";
  int n = 15;
  std::string g = "9.81744";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--g" && i + 1 < argc)
      g = argv[++i];
    else if (!a.empty() && a.find_first_not_of("0123456789") == std::string::npos)
      n = std::stoi(a);
    else
      file = a;
  }
  const std::string calibctl = std::string(CALIB_BINARY_DIR) + "/tools/calibctl";
  Sample startup, parse, detect, solve_s, whole;
  std::size_t poses = 0;
  for (int run = 0; run < n; ++run) {
    spawn({calibctl, "--help"}, startup);
    spawn({calibctl, "solve", "--g", g, file}, whole);
    double w = wall_now_s(), c = cpu_now_s();
    auto rec = solver_io::read_csv(file);
    parse.wall.push_back(wall_now_s() - w);
    parse.cpu.push_back(cpu_now_s() - c);
    if (!rec) {
      std::fprintf(stderr, "%s\n", rec.error().message.c_str());
      return 1;
    }
    w = wall_now_s();
    c = cpu_now_s();
    auto rep = solver::detect_static(rec->rec, {});
    detect.wall.push_back(wall_now_s() - w);
    detect.cpu.push_back(cpu_now_s() - c);
    if (!rep) return 1;
    poses = rep->poses.size();
    solver::SolveOptions opt;
    opt.g_mps2 = std::stod(g);
    opt.quantum_units = 1.0;
    w = wall_now_s();
    c = cpu_now_s();
    auto r = solver::solve(rep->poses, opt);
    solve_s.wall.push_back(wall_now_s() - w);
    solve_s.cpu.push_back(cpu_now_s() - c);
    if (!r) return 1;
  }
  std::printf("%s: %zu still poses, medians of %d runs (m9 autocal)\n", file.c_str(), poses, n);
  startup.print("start-up (calibctl --help)");
  parse.print("CSV parse");
  detect.print("static detection");
  solve_s.print("solve (lopo, floor, advice)");
  whole.print("calibctl solve (process)");
  std::printf(
      "imu_tk calibrateAcc alone on this file: 230 ms on this machine class (issue 10);"
      " ratio %.1fx (cpu), %.1fx (wall)\n",
      0.230 / median(whole.cpu), 0.230 / median(whole.wall));
  return 0;
}
