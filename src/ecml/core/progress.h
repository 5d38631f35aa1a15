#pragma once
/// A terminal progress bar on stderr: fraction, ETA, rate and a free-form status text.
/// Redraws at most every 100 ms; prints plain lines when stderr is not a terminal.
#include <chrono>
#include <cstddef>
#include <string>

namespace ecml {

class ProgressBar {
 public:
  /// `total` steps of `unit` (e.g. "frames"); `enabled` = false makes it silent.
  ProgressBar(std::string label, std::size_t total, std::string unit = "it", bool enabled = true);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// Advances by `n` steps and sets the status text shown after the bar.
  void Advance(std::size_t n = 1, const std::string& status = "");
  /// Final redraw and newline.
  void Finish();
  double ElapsedSeconds() const;

 private:
  void Draw(bool force);
  std::string label_, unit_, status_;
  std::size_t total_, done_ = 0;
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::size_t last_logged_percent_ = 0;
};

}  // namespace ecml
