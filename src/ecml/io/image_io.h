#pragma once
/// PNG (and any OpenCV-writable format) output of planar float images, for BEVs, tiles,
/// heatmaps and overlays. Values are mapped from [lo, hi] to 0..255.
#include <string>

#include "ecml/core/image.h"

namespace ecml::io {

/// Writes a 1- or 3-channel image (3 = RGB); throws ecml::Error on failure.
void WriteImage(const std::string& path, const Image& image, float lo = 0.0f, float hi = 1.0f);
/// Reads an image file into 1 or 3 channels in [0, 1]; throws ecml::Error when unreadable.
Image ReadImage(const std::string& path);

}  // namespace ecml::io
