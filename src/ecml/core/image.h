#pragma once
/// A planar float image, channel-major (C x H x W), the layout tensors use. Row 0 is north/top.
#include <cstddef>
#include <vector>

#include "ecml/core/error.h"

namespace ecml {

struct Image {
  int channels = 0, height = 0, width = 0;
  std::vector<float> data;  ///< size channels * height * width

  Image() = default;
  Image(int c, int h, int w, float fill = 0.0f)
      : channels(c), height(h), width(w),
        data(static_cast<std::size_t>(c) * static_cast<std::size_t>(h) * static_cast<std::size_t>(w), fill) {
    ECML_CHECK(c >= 0 && h >= 0 && w >= 0, "negative image size");
  }

  bool empty() const { return data.empty(); }
  std::size_t Index(int c, int y, int x) const {
    return (static_cast<std::size_t>(c) * static_cast<std::size_t>(height) + static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(width) + static_cast<std::size_t>(x);
  }
  float& at(int c, int y, int x) { return data[Index(c, y, x)]; }
  float at(int c, int y, int x) const { return data[Index(c, y, x)]; }
  float* plane(int c) { return data.data() + Index(c, 0, 0); }
  const float* plane(int c) const { return data.data() + Index(c, 0, 0); }
};

}  // namespace ecml
