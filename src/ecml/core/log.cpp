#include "ecml/core/log.h"

#include <memory>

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

}  // namespace

void SetLevel(Level level) {
  Logger().set_level(level == Level::kInfo      ? spdlog::level::info
                     : level == Level::kWarning ? spdlog::level::warn
                                                : spdlog::level::off);
}

void WriteWarning(const std::string& message) { Logger().warn("{}", message); }
void WriteInfo(const std::string& message) { Logger().info("{}", message); }

}  // namespace ecml::log
