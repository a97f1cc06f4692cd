// gradcomp.run: RunExperiment (experiments/run/runner.hpp) on a thread of its own, so
// that Python's main thread stays free to report progress and to take Ctrl-C.
//
// Stopping. The runner stops cleanly on SIGINT/SIGTERM: while its worker loop runs it
// installs its own handler, finishes the trials in flight, commits them and returns
// 128 + signal (`gradcomp run` then exits with that status; --resume continues). A
// Ctrl-C in that window reaches the runner's handler, so the run stops by itself; the
// package turns the status into KeyboardInterrupt. Outside that window (preparing,
// writing the tables) Python's handler takes it and the package's wait loop asks the
// handle to stop. Stop() has no other way into the runner than its signal: it sends
// SIGINT to this process while the runner's handler is installed (Python's is not),
// until the run has returned.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <exception>
#include <filesystem>
#include <mutex>
#include <signal.h>
#include <thread>
#include <unistd.h>

#include "experiments/config/config.hpp"
#include "experiments/results/html_report.hpp"
#include "experiments/results/run_dir.hpp"
#include "experiments/results/tables.hpp"
#include "experiments/run/runner.hpp"
#include "python/bindings.hpp"

namespace gradcomp::python {

namespace {

class RunHandle {
 public:
  RunHandle(const std::string& experiment, RunOptions options, bool report) {
    // The run directory now, for the progress loop (RunExperiment decides the same).
    if (options.out_dir.empty()) options.out_dir = DefaultRunDir(LoadExperiment(experiment).name, options.shard);
    dir_ = options.out_dir;
    sigaction(SIGINT, nullptr, &saved_int_);
    sigaction(SIGTERM, nullptr, &saved_term_);
    thread_ = std::thread([this, experiment, options, report]() {
      try {
        const RunResult r = RunExperiment(experiment, options);
        status_ = r.exit_status;
        if (report) report_ = WriteRunReport(r.dir, (std::filesystem::path(r.dir) / "report.html").string());
      } catch (...) {
        error_ = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> g(mu_);
        done_ = true;
      }
      cv_.notify_all();
    });
  }
  ~RunHandle() {
    if (thread_.joinable()) {
      py::gil_scoped_release unlocked;
      StopUnlocked();
      thread_.join();
      RestoreSignals();
    }
  }
  RunHandle(const RunHandle&) = delete;
  RunHandle& operator=(const RunHandle&) = delete;

  const std::string& dir() const { return dir_; }

  // True when the run has returned; waits at most timeout_s, without the GIL.
  bool Wait(double timeout_s) {
    py::gil_scoped_release unlocked;
    std::unique_lock<std::mutex> l(mu_);
    return cv_.wait_for(l, std::chrono::duration<double>(std::max(0.0, timeout_s)), [this] { return done_; });
  }

  // Asks the runner to stop (the trials in flight finish) and waits until it returned.
  void Stop() {
    py::gil_scoped_release unlocked;
    StopUnlocked();
  }

  // (run directory, exit status, report path or ""); rethrows the run's exception
  // (InputError: bad input, nothing run).
  py::tuple Finish() {
    {
      py::gil_scoped_release unlocked;
      if (thread_.joinable()) thread_.join();
      RestoreSignals();
    }
    if (error_) std::rethrow_exception(error_);
    return py::make_tuple(dir_, status_, report_);
  }

 private:
  void StopUnlocked() {
    std::unique_lock<std::mutex> l(mu_);
    while (!done_) {
      struct sigaction current {};
      sigaction(SIGINT, nullptr, &current);
      // Only while the runner's handler is installed: Python's would raise a
      // KeyboardInterrupt of its own. (The runner may restore Python's between this
      // check and kill(): then Python sees one SIGINT, which it turns into the
      // KeyboardInterrupt this stop is usually for.)
      if (current.sa_handler != saved_int_.sa_handler) kill(getpid(), SIGINT);
      cv_.wait_for(l, std::chrono::milliseconds(20), [this] { return done_; });
    }
  }
  // The runner restores the previous handlers with std::signal; put back the exact
  // sigaction Python installed (its flags included).
  void RestoreSignals() {
    sigaction(SIGINT, &saved_int_, nullptr);
    sigaction(SIGTERM, &saved_term_, nullptr);
  }

  std::string dir_, report_;
  int status_ = 0;
  std::exception_ptr error_;
  struct sigaction saved_int_ {}, saved_term_ {};
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace

void BindRun(py::module_& m) {
  py::class_<RunHandle>(m, "_RunHandle")
      .def(py::init([](const std::string& experiment, const std::string& out, int threads, bool resume,
                       const std::string& shard, bool quiet, bool report) {
             if (threads < 0) throw InputError("threads: expected a non-negative integer");
             RunOptions opt;
             opt.out_dir = out;
             opt.threads = threads;
             opt.resume = resume;
             opt.quiet = quiet;
             if (!shard.empty()) opt.shard = ParseShard(shard, "shard");
             return std::make_unique<RunHandle>(experiment, opt, report);
           }),
           py::arg("experiment"), py::arg("out"), py::arg("threads"), py::arg("resume"), py::arg("shard"),
           py::arg("quiet"), py::arg("report"))
      .def_property_readonly("dir", &RunHandle::dir)
      .def("wait", &RunHandle::Wait, py::arg("timeout_s"))
      .def("stop", &RunHandle::Stop)
      .def("finish", &RunHandle::Finish);
  m.def(
      "_run_table",
      [](const std::string& dir, const std::string& format) {
        if (format != "markdown" && format != "latex")
          throw InputError(fmt::format("format '{}': expected markdown or latex", format));
        return RunTable(dir, format == "markdown" ? TableFormat::kMarkdown : TableFormat::kLatex);
      },
      py::arg("dir"), py::arg("format"));
  m.def(
      "_plan",
      [](const std::string& experiment, const std::string& shard) {
        ShardSpec s;
        if (!shard.empty()) s = ParseShard(shard, "shard");
        return PlanText(PrepareExperiment(experiment), s);
      },
      py::arg("experiment"), py::arg("shard"));
}

}  // namespace gradcomp::python
