#include "render/image_io.h"

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace shark::render {

namespace {

cv::Mat to_bgr(const autonomy::CameraImage& img) {
  if (img.width <= 0 || img.height <= 0 ||
      img.rgb.size() != static_cast<std::size_t>(img.width) * img.height * 3)
    throw std::runtime_error("image: empty or inconsistent CameraImage");
  const cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

std::vector<unsigned char> encode_png(const autonomy::CameraImage& img, int compression,
                                      bool huffman_only) {
  if (compression < 0 || compression > 9)
    throw std::invalid_argument("png compression must be in 0..9");
  std::vector<unsigned char> buf;
  const int strategy =
      huffman_only ? cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY : cv::IMWRITE_PNG_STRATEGY_DEFAULT;
  if (!cv::imencode(".png", to_bgr(img), buf,
                    {cv::IMWRITE_PNG_COMPRESSION, compression, cv::IMWRITE_PNG_STRATEGY, strategy}))
    throw std::runtime_error("cannot encode PNG");
  return buf;
}

void write_png(const std::string& path, const autonomy::CameraImage& img, int compression,
               bool huffman_only) {
  const std::vector<unsigned char> buf = encode_png(img, compression, huffman_only);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  if (!out) throw std::runtime_error("cannot write " + path);
}

autonomy::CameraImage read_png(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error("cannot read image " + path);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  autonomy::CameraImage img;
  img.width = rgb.cols;
  img.height = rgb.rows;
  img.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return img;
}

autonomy::CameraImage draw_labels(const autonomy::CameraImage& img,
                                  const std::vector<ConeLabel>& labels) {
  autonomy::CameraImage out = img;
  cv::Mat m(out.height, out.width, CV_8UC3, out.rgb.data());
  const cv::Scalar colours[] = {
      {40, 110, 255}, {255, 230, 0}, {255, 40, 40}, {255, 140, 0}, {255, 0, 255}};  // RGB per class
  for (const ConeLabel& l : labels) {
    const cv::Scalar c = colours[l.cls % 5];
    const cv::Point a(static_cast<int>(std::lround(l.box.left + 0.5)),
                      static_cast<int>(std::lround(l.box.top + 0.5)));
    const cv::Point b(static_cast<int>(std::lround(l.box.right - 0.5)),
                      static_cast<int>(std::lround(l.box.bottom - 0.5)));
    cv::rectangle(m, a, b, c, 1);
    cv::circle(m,
               cv::Point(static_cast<int>(std::lround(l.contact_px.x())),
                         static_cast<int>(std::lround(l.contact_px.y()))),
               2, cv::Scalar(0, 255, 0), cv::FILLED);
  }
  return out;
}

}  // namespace shark::render
