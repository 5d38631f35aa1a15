#include "ecml/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace ecml {
namespace {

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0) || seconds > 1e7) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%02ld:%02ld", s / 60, s % 60);
  return buf;
}

}  // namespace

ProgressBar::ProgressBar(std::string label, std::size_t total, std::string unit, bool enabled)
    : label_(std::move(label)), unit_(std::move(unit)), total_(std::max<std::size_t>(total, 1)),
      enabled_(enabled), tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  if (!finished_) Finish();
}

double ProgressBar::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressBar::Advance(std::size_t n, const std::string& status) {
  done_ = std::min(total_, done_ + n);
  if (!status.empty()) status_ = status;
  Draw(false);
}

void ProgressBar::Finish() {
  if (finished_) return;
  finished_ = true;
  Draw(true);
  if (enabled_ && tty_) std::fputc('\n', stderr);
}

void ProgressBar::Draw(bool force) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const double fraction = static_cast<double>(done_) / static_cast<double>(total_);
  const double elapsed = ElapsedSeconds();
  const double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total_ - done_) / rate : -1.0;
  if (!tty_) {
    // Non-interactive: one line per 10 %.
    const std::size_t percent = static_cast<std::size_t>(fraction * 100.0);
    if (!force && percent < last_logged_percent_ + 10) return;
    last_logged_percent_ = percent;
    std::fprintf(stderr, "%s: %zu/%zu %s (%3.0f%%) %.1f %s/s ETA %s %s\n", label_.c_str(), done_,
                 total_, unit_.c_str(), fraction * 100.0, rate, unit_.c_str(),
                 FormatDuration(eta).c_str(), status_.c_str());
    return;
  }
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  constexpr int kWidth = 28;
  const int filled = static_cast<int>(fraction * kWidth);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '-');
  std::fprintf(stderr, "\r%s [%s] %zu/%zu %s %.1f/s ETA %s %s\033[K", label_.c_str(), bar.c_str(),
               done_, total_, unit_.c_str(), rate, FormatDuration(eta).c_str(), status_.c_str());
  std::fflush(stderr);
}

}  // namespace ecml
