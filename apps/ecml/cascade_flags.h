#pragma once
/// The cascade's flags that `ecml localize`, `ecml eval` and `ecml train` share.
#include <CLI/CLI.hpp>

#include <string>

#include "ecml/search/cascade.h"

namespace ecml::app {

/// `--cascade-pose refined|proposal` into `pose`; `context` starts the help text (e.g.
/// "--search cascade: ").
inline CLI::Option* AddCascadePoseFlag(CLI::App* cmd, search::CascadePose* pose, const std::string& context) {
  return cmd
      ->add_option("--cascade-pose")
      ->description(context +
                       "the answer: refined (the refined pose of the lowest energy) or proposal (the proposal whose "
                       "neighbourhood holds the most refined posterior mass, at the proposal model's own pose: the "
                       "refining model picks the hypothesis, the dense model places it)")
      ->type_name("TEXT")
      ->check(CLI::IsMember({"refined", "proposal"}))
      ->each([pose](const std::string& name) { *pose = search::ParseCascadePose(name); })
      ->default_str(search::CascadePoseName(*pose));
}

}  // namespace ecml::app
