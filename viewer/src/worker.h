// One background job at a time (re-identification, refits, exports) with a progress fraction; the
// UI thread polls it and runs the job's finishing step itself, so results are applied between
// frames and never under the UI's feet.
#ifndef STRIDE_VIEWER_WORKER_H_
#define STRIDE_VIEWER_WORKER_H_

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

namespace stride::viewer {

class Worker {
 public:
  // `job` runs on the worker thread and returns the function the UI thread runs when it is done.
  using Job = std::function<std::function<void()>(std::atomic<double>* progress)>;

  ~Worker() { Join(); }
  // Waits for a running job to end (its finishing step is not run).
  void Join() {
    if (thread_.joinable()) thread_.join();
  }
  bool busy() const { return running_; }
  double progress() const { return progress_; }
  const std::string& label() const { return label_; }

  // Starts `job`; false if one is already running.
  bool Start(const std::string& label, Job job) {
    if (running_) return false;
    if (thread_.joinable()) thread_.join();
    label_ = label;
    progress_ = 0.0;
    done_ = false;
    running_ = true;
    thread_ = std::thread([this, job = std::move(job)] {
      std::function<void()> finish;
      try {
        finish = job(&progress_);
      } catch (const std::exception& e) {
        const std::string what = e.what();
        finish = [this, what] { error_ = what; };
      }
      finish_ = std::move(finish);
      done_ = true;
    });
    return true;
  }
  // Runs the finishing step of a finished job on the calling (UI) thread.
  void Poll() {
    if (!running_ || !done_) return;
    thread_.join();
    running_ = false;
    if (finish_) finish_();
    finish_ = nullptr;
  }
  // The last job's exception message, if it threw; cleared by reading.
  std::string TakeError() {
    std::string e;
    e.swap(error_);
    return e;
  }

 private:
  std::thread thread_;
  std::atomic<bool> running_{false}, done_{false};
  std::atomic<double> progress_{0.0};
  std::function<void()> finish_;
  std::string label_, error_;
};

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_WORKER_H_
