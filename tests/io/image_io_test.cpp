#include "ecml/io/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <random>

#include "cloud_files.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;

Image RandomImage(int channels, int h, int w, unsigned seed) {
  Image img(channels, h, w);
  std::mt19937 rng(seed);
  for (float& v : img.data) v = static_cast<float>(rng() % 256) / 255.0f;
  return img;
}

TEST(ImageIo, RgbPngRoundTripIsLosslessAndStoredAsBgr) {
  TempDir dir;
  const Image img = RandomImage(3, 17, 23, 61);
  WriteImage(dir.file("rgb.png"), img);
  const Image back = ReadImage(dir.file("rgb.png"));
  ASSERT_EQ(back.channels, 3);
  ASSERT_EQ(back.height, 17);
  ASSERT_EQ(back.width, 23);
  for (std::size_t i = 0; i < img.data.size(); ++i) ASSERT_NEAR(back.data[i], img.data[i], 1e-6) << i;
  // OpenCV itself sees channel 0 (red) last: BGR order on its side.
  const cv::Mat raw = cv::imread(dir.file("rgb.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(raw.empty());
  const cv::Vec3b px = raw.at<cv::Vec3b>(4, 5);
  EXPECT_EQ(px[2], static_cast<int>(std::lround(img.at(0, 4, 5) * 255)));
  EXPECT_EQ(px[0], static_cast<int>(std::lround(img.at(2, 4, 5) * 255)));
}

TEST(ImageIo, GrayWithValueRangeAndClamping) {
  TempDir dir;
  Image img(1, 2, 3);
  const float values[] = {-5.0f, 0.0f, 5.0f, 10.0f, 20.0f, std::nanf("")};
  std::copy(std::begin(values), std::end(values), img.data.begin());
  WriteImage(dir.file("g.png"), img, 0.0f, 10.0f);
  const Image back = ReadImage(dir.file("g.png"));
  ASSERT_EQ(back.channels, 1);
  const float expected[] = {0.0f, 0.0f, 128.0f / 255.0f, 1.0f, 1.0f, 0.0f};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(back.data[static_cast<std::size_t>(i)], expected[i], 1e-6) << i;
}

TEST(ImageIo, ReadsGrayAlphaAnd16Bit) {
  TempDir dir;
  cv::Mat rgba(2, 2, CV_8UC4, cv::Scalar(10, 20, 30, 40));  // B, G, R, A
  ASSERT_TRUE(cv::imwrite(dir.file("a.png"), rgba));
  const Image a = ReadImage(dir.file("a.png"));
  ASSERT_EQ(a.channels, 3);
  EXPECT_NEAR(a.at(0, 1, 1), 30.0f / 255.0f, 1e-6);
  EXPECT_NEAR(a.at(2, 1, 1), 10.0f / 255.0f, 1e-6);
  cv::Mat g16(3, 1, CV_16UC1, cv::Scalar(65535));
  ASSERT_TRUE(cv::imwrite(dir.file("b.png"), g16));
  const Image b = ReadImage(dir.file("b.png"));
  ASSERT_EQ(b.channels, 1);
  EXPECT_NEAR(b.at(0, 2, 0), 1.0f, 1e-6);
}

TEST(ImageIo, BadInputsNameTheFileAndTheProblem) {
  TempDir dir;
  EXPECT_ERROR_WITH(WriteImage(dir.file("two.png"), Image(2, 4, 4)), "two.png", "2 channels");
  EXPECT_ERROR_WITH(WriteImage(dir.file("e.png"), Image(1, 0, 0)), "e.png", "empty image");
  EXPECT_ERROR_WITH(WriteImage(dir.file("r.png"), Image(1, 2, 2), 1.0f, 1.0f), "r.png", "range");
  EXPECT_ERROR_WITH(WriteImage(dir.file("noext"), Image(1, 2, 2)), "noext", "extension");
  EXPECT_ERROR_WITH(WriteImage(dir.file("x.notanimage"), Image(1, 2, 2)), "x.notanimage", "cannot encode");
  EXPECT_ERROR_WITH(WriteImage(dir.file("missing/x.png"), Image(1, 2, 2)), "x.png", "does not exist");
  EXPECT_ERROR_WITH(ReadImage(dir.file("none.png")), "none.png", "does not exist");
  testing::WriteBytes(dir.file("text.png"), "this is not a png");
  EXPECT_ERROR_WITH(ReadImage(dir.file("text.png")), "text.png", "not a readable image");
}

}  // namespace
}  // namespace ecml::io
