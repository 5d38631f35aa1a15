#include "ecml/model/canny_energy.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <vector>

#include "ecml/core/error.h"

namespace ecml::model {
namespace {

/// A [H, W] float CPU tensor as an 8-bit grey image (values in [0, 1] -> 0..255).
cv::Mat ToGrey8(const torch::Tensor& plane) {
  const torch::Tensor t = (plane.to(torch::kCPU, torch::kFloat).clamp(0, 1) * 255.0f).round().to(torch::kUInt8).contiguous();
  cv::Mat m(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_8UC1, const_cast<uint8_t*>(t.data_ptr<uint8_t>()));
  return m.clone();
}

torch::Tensor FromFloatMat(const cv::Mat& m) {
  cv::Mat f;
  m.convertTo(f, CV_32F);
  return torch::from_blob(f.data, {1, f.rows, f.cols}, torch::kFloat32).clone();
}

/// Median grey level of an 8-bit image.
double Median(const cv::Mat& grey) {
  std::vector<uint8_t> v(grey.begin<uint8_t>(), grey.end<uint8_t>());
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// Canny on `grey` (smoothed first), then dilated and smoothed edges in [0, 1].
cv::Mat SmoothEdges(const cv::Mat& grey, double low, double high, double sigma) {
  cv::Mat blurred = grey, edges;
  if (sigma > 0) cv::GaussianBlur(grey, blurred, cv::Size(0, 0), sigma);
  cv::Canny(blurred, edges, low, high);
  cv::dilate(edges, edges, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  cv::Mat f;
  edges.convertTo(f, CV_32F, 1.0 / 255.0);
  if (sigma > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), sigma);
  return f;
}

/// Zero-shift normalised correlation of two same-size float images; 0 when either is empty.
double Cosine(const cv::Mat& a, const cv::Mat& b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na <= 1e-12 || nb <= 1e-12) return 0;
  return a.dot(b) / (na * nb);
}

cv::Mat PlaneMat(const torch::Tensor& plane) {  // [H, W] float contiguous CPU -> cv::Mat view
  return cv::Mat(static_cast<int>(plane.size(0)), static_cast<int>(plane.size(1)), CV_32F,
                 const_cast<float*>(plane.data_ptr<float>()));
}

}  // namespace

CannyEnergy::CannyEnergy(CannyEnergyOptions options) : options_(options) {
  if (options_.tile_px < 8) Fail("canny: tile of ", options_.tile_px, " px: must be at least 8");
}

torch::Tensor CannyEnergy::SatelliteEdges(const torch::Tensor& rgb) const {
  ECML_CHECK(rgb.dim() == 3 && rgb.size(0) == 3, "satellite image ", rgb.sizes(), ": [3, H, W] expected");
  // ITU-R BT.601 luma.
  const torch::Tensor c = rgb.to(torch::kCPU, torch::kFloat);
  const cv::Mat grey = ToGrey8(0.299f * c[0] + 0.587f * c[1] + 0.114f * c[2]);
  const double median = std::max(1.0, Median(grey));
  return FromFloatMat(SmoothEdges(grey, options_.low_ratio * median, std::min(255.0, options_.high_ratio * median),
                                  options_.blur_sigma_px));
}

torch::Tensor CannyEnergy::BevEdges(const torch::Tensor& bev) const {
  ECML_CHECK(bev.dim() == 3 && bev.size(0) >= 1, "BEV ", bev.sizes(), ": [C, d, d] expected");
  const cv::Mat grey = ToGrey8(bev[0]);
  return FromFloatMat(SmoothEdges(grey, 0.2 * 255, 0.5 * 255, options_.blur_sigma_px));
}

torch::Tensor CannyEnergy::Score(const torch::Tensor& lidar, const torch::Tensor& sat) {
  ECML_CHECK(lidar.dim() == 4 && sat.dim() == 4 && lidar.size(0) == sat.size(0), "canny: lidar ", lidar.sizes(),
             " and sat ", sat.sizes(), " must be [B, C, d, d] with the same B");
  std::vector<float> scores;
  for (int64_t b = 0; b < lidar.size(0); ++b) {
    const torch::Tensor el = BevEdges(lidar[b])[0].contiguous(), es = SatelliteEdges(sat[b])[0].contiguous();
    scores.push_back(static_cast<float>(Cosine(PlaneMat(el), PlaneMat(es))));
  }
  return torch::tensor(scores).to(lidar.device());
}

torch::Tensor CannyEnergy::MapFeatures(const torch::Tensor& map) { return SatelliteEdges(map); }

torch::Tensor CannyEnergy::ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& features) {
  ECML_CHECK(lidar.dim() == 4 && features.dim() == 3 && features.size(0) == 1, "canny: lidar ", lidar.sizes(),
             " must be [T, 1, d, d] and features ", features.sizes(), " [1, H, W]");
  const int64_t d = lidar.size(-1);
  ECML_CHECK(features.size(1) >= d && features.size(2) >= d, "canny: map ", features.sizes(), " smaller than a tile");
  const torch::Tensor map = features[0].to(torch::kCPU, torch::kFloat).contiguous();
  const cv::Mat image = PlaneMat(map);
  std::vector<torch::Tensor> out;
  for (int64_t t = 0; t < lidar.size(0); ++t) {
    const torch::Tensor edges = BevEdges(lidar[t])[0].contiguous();
    cv::Mat result;
    if (cv::norm(PlaneMat(edges)) <= 1e-12) {  // no edge in the BEV: no evidence anywhere
      out.push_back(torch::zeros({features.size(1) - d + 1, features.size(2) - d + 1}));
      continue;
    }
    cv::matchTemplate(image, PlaneMat(edges), result, cv::TM_CCORR_NORMED);
    // Windows without any edge have a zero norm: OpenCV leaves their value undefined.
    out.push_back(torch::nan_to_num(FromFloatMat(result)[0], 0.0, 0.0, 0.0));
  }
  return torch::stack(out).to(lidar.device());
}

}  // namespace ecml::model
