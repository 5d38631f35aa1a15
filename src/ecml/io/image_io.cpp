/// Image files through OpenCV: planar float RGB in, BGR bytes on disk (and back).
#include "ecml/io/image_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/io/file_bytes.h"

namespace ecml::io {

void WriteImage(const std::string& path, const Image& image, float lo, float hi) {
  if (image.channels != 1 && image.channels != 3)
    Fail("file ", path, ": cannot write an image of ", image.channels, " channels (1 or 3)");
  if (image.height <= 0 || image.width <= 0) Fail("file ", path, ": cannot write an empty image");
  if (!(hi > lo)) Fail("file ", path, ": image value range [", lo, ", ", hi, "] is empty");
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext.empty()) Fail("file ", path, ": needs an extension (.png, .jpg, ...) to choose the image format");
  cv::Mat mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3);
  const float scale = 255.0f / (hi - lo);
  for (int y = 0; y < image.height; ++y) {
    auto* row = mat.ptr<std::uint8_t>(y);
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < image.channels; ++c) {
        const float v = (image.at(c, y, x) - lo) * scale;
        const float clamped = std::isfinite(v) ? std::clamp(v, 0.0f, 255.0f) : 0.0f;
        const int dst = image.channels == 1 ? 0 : 2 - c;  // RGB -> OpenCV's BGR
        row[x * image.channels + dst] = static_cast<std::uint8_t>(std::lround(clamped));
      }
  }
  std::vector<std::uint8_t> encoded;
  try {
    if (!cv::imencode(ext, mat, encoded)) Fail("file ", path, ": OpenCV cannot encode ", ext, " images");
  } catch (const cv::Exception& e) {
    Fail("file ", path, ": OpenCV cannot encode ", ext, " images (", e.what(), ")");
  }
  detail::WriteFileAtomically(path, encoded.data(), encoded.size());
}

Image ReadImage(const std::string& path) {
  const std::vector<std::uint8_t> bytes = detail::ReadFileBytes(path);
  cv::Mat mat;
  try {
    mat = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail("file ", path, ": is not a readable image (", e.what(), ")");
  }
  if (mat.empty()) Fail("file ", path, ": is not a readable image");
  double scale = 1.0;
  switch (mat.depth()) {
    case CV_8U: scale = 1.0 / 255.0; break;
    case CV_16U: scale = 1.0 / 65535.0; break;
    case CV_32F: case CV_64F: break;
    default: Fail("file ", path, ": image pixel depth is not supported");
  }
  const int in_channels = mat.channels();
  const int channels = in_channels >= 3 ? 3 : 1;  // gray(+alpha) -> 1, BGR(A) -> 3 RGB
  cv::Mat f;
  mat.convertTo(f, CV_MAKETYPE(CV_32F, in_channels), scale);
  Image image(channels, f.rows, f.cols);
  for (int y = 0; y < f.rows; ++y) {
    const float* row = f.ptr<float>(y);
    for (int x = 0; x < f.cols; ++x)
      for (int c = 0; c < channels; ++c) {
        const int src = channels == 1 ? 0 : 2 - c;  // BGR -> RGB
        image.at(c, y, x) = row[x * in_channels + src];
      }
  }
  return image;
}

}  // namespace ecml::io
