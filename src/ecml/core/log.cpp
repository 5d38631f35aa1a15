#include "ecml/core/log.h"

#include <memory>
#include <mutex>

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

namespace ecml::log {
namespace {

spdlog::logger& Logger() {
  // stderr unbuffered, one line per message; thread-safe (training warns from its loader thread).
  static const std::shared_ptr<spdlog::logger> logger = [] {
    auto l = std::make_shared<spdlog::logger>("ecml", std::make_shared<spdlog::sinks::stderr_sink_mt>());
    l->set_pattern("%l: %v");
    l->set_level(spdlog::level::info);
    l->flush_on(spdlog::level::info);
    return l;
  }();
  return *logger;
}

std::mutex& RewriteMutex() {
  static std::mutex m;
  return m;
}
std::function<std::string(const std::string&)>& Rewrite() {
  static std::function<std::string(const std::string&)> rewrite;
  return rewrite;
}
std::string Rewritten(const std::string& message) {
  std::lock_guard<std::mutex> lock(RewriteMutex());
  return Rewrite() ? Rewrite()(message) : message;
}

}  // namespace

void SetRewrite(std::function<std::string(const std::string&)> rewrite) {
  std::lock_guard<std::mutex> lock(RewriteMutex());
  Rewrite() = std::move(rewrite);
}

void SetLevel(Level level) {
  Logger().set_level(level == Level::kInfo      ? spdlog::level::info
                     : level == Level::kWarning ? spdlog::level::warn
                                                : spdlog::level::off);
}

void WriteWarning(const std::string& message) { Logger().warn("{}", Rewritten(message)); }
void WriteInfo(const std::string& message) { Logger().info("{}", Rewritten(message)); }

}  // namespace ecml::log
