#include "render/image_io.h"

#include <png.h>
#include <zlib.h>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace shark::render {

namespace {

// libpng writes through these; errors long-jump back to encode_rows.
void append_bytes(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<unsigned char>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
void no_flush(png_structp) {}

// Only trivially destructible locals live between setjmp and a longjmp.
bool encode_rows(png_structp png, png_infop info, const autonomy::CameraImage& img, int level,
                 int strategy, std::vector<unsigned char>* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, append_bytes, no_flush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(img.width), static_cast<png_uint_32>(img.height),
               8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(png, level);
  png_set_compression_strategy(png, strategy);
  png_write_info(png, info);
  const std::size_t stride = static_cast<std::size_t>(img.width) * 3;
  for (int r = 0; r < img.height; ++r)
    png_write_row(png,
                  const_cast<png_bytep>(img.rgb.data() + static_cast<std::size_t>(r) * stride));
  png_write_end(png, info);
  return true;
}

}  // namespace

std::vector<unsigned char> encode_png(const autonomy::CameraImage& img, int compression,
                                      bool huffman_only) {
  if (compression < 0 || compression > 9)
    throw std::invalid_argument("png compression must be in 0..9");
  if (img.width <= 0 || img.height <= 0 ||
      img.rgb.size() != static_cast<std::size_t>(img.width) * img.height * 3)
    throw std::runtime_error("image: empty or inconsistent CameraImage");
  // libpng directly rather than cv::imencode: OpenCV has libpng try all five
  // row filters on every row, which took 2/3 of its 19-23 ms per noisy
  // 640 x 480 frame here. One fixed filter (Sub: each byte minus the one a
  // pixel to its left) costs a pass over the row and compresses the noisy
  // frames as well (bench_render BM_EncodePng).
  std::vector<unsigned char> buf;
  buf.reserve(img.rgb.size() + img.height + 4096);  // above the stored size: no regrowth
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  const bool ok = info && encode_rows(png, info, img, compression,
                                      huffman_only ? Z_HUFFMAN_ONLY : Z_DEFAULT_STRATEGY, &buf);
  png_destroy_write_struct(&png, &info);
  if (!ok) throw std::runtime_error("cannot encode PNG");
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
