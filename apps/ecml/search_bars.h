#pragma once
/// Progress bars on stderr for the search library's progress reports (search::SearchProgressFn):
/// one bar per stage, finished when the stage is complete or the next one starts.
#include <cstddef>
#include <memory>
#include <string>

#include "ecml/core/progress.h"
#include "ecml/search/search.h"

namespace ecml::app {

/// A SearchProgressFn that draws the stages as progress bars.
inline search::SearchProgressFn SearchBars() {
  struct State {
    std::string stage;
    std::unique_ptr<ProgressBar> bar;
    std::size_t shown = 0;
  };
  auto state = std::make_shared<State>();
  return [state](const std::string& stage, std::size_t done, std::size_t total) {
    if (!state->bar || stage != state->stage) {
      if (state->bar) state->bar->Finish();
      state->stage = stage;
      state->bar = std::make_unique<ProgressBar>(stage, total, "poses", true);
      state->shown = 0;
    }
    state->bar->Advance(done - state->shown);
    state->shown = done;
    if (done >= total) {
      state->bar->Finish();
      state->bar.reset();
    }
  };
}

}  // namespace ecml::app
