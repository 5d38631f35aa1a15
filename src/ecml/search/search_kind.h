#pragma once
/// The searches a user picks by name, one enum for `ecml localize`, training-time validation,
/// `ecml eval` and the Python module (names at the edges only, core/enum_names.h):
///   cascade     a dense model proposes over every pose, the scorer refines the best neighbourhoods;
///   two-stage   the paper's coarse grid, then the best cells at 1 px and 1 degree (Sec. III-D);
///   exhaustive  every pose (a dense model scores them all at once).
/// A dense scorer alone is searched exhaustively under cascade: it proposes to nobody.
/// Header only, without LibTorch: the torch-free config parser reads it.
#include <string>
#include <utility>
#include <vector>

#include "ecml/core/enum_names.h"

namespace ecml::search {

enum class SearchKind { kTwoStage, kExhaustive, kCascade };

/// How a model answers precision "auto": bf16 where the CPU has it natively (AVX512-BF16, AMX),
/// else fp32; or as named.
enum class PrecisionChoice { kAuto, kFp32, kBf16 };

}  // namespace ecml::search

namespace ecml {

template <>
struct EnumNames<search::SearchKind> {
  static const std::vector<std::pair<search::SearchKind, std::string>>& Table() {
    static const std::vector<std::pair<search::SearchKind, std::string>> table{
        {search::SearchKind::kTwoStage, "two-stage"},
        {search::SearchKind::kExhaustive, "exhaustive"},
        {search::SearchKind::kCascade, "cascade"}};
    return table;
  }
};

template <>
struct EnumNames<search::PrecisionChoice> {
  static const std::vector<std::pair<search::PrecisionChoice, std::string>>& Table() {
    static const std::vector<std::pair<search::PrecisionChoice, std::string>> table{
        {search::PrecisionChoice::kAuto, "auto"},
        {search::PrecisionChoice::kFp32, "fp32"},
        {search::PrecisionChoice::kBf16, "bf16"}};
    return table;
  }
};

}  // namespace ecml
