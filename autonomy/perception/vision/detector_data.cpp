#include "autonomy/perception/vision/detector_data.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace shark::autonomy {

namespace {

[[noreturn]] void bad_line(const std::string& path, int line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

// The whole token must be a finite number.
bool parse_double(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return end == tok.c_str() + tok.size() && std::isfinite(out);
}

bool parse_int(const std::string& tok, int& out) {
  if (tok.empty() || tok.size() > 6) return false;
  for (char c : tok)
    if (c < '0' || c > '9') return false;
  out = std::atoi(tok.c_str());
  return true;
}

}  // namespace

std::vector<YoloLabel> read_yolo_labels(const std::string& path, int classes) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read label file " + path);
  std::vector<YoloLabel> out;
  std::string line;
  int lineno = 0;
  // Rounding of the 6-decimal text: a box may reach past an edge by this much.
  constexpr double kSlack = 2e-6;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::istringstream ss(line);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (tok.size() != 5)
      bad_line(path, lineno,
               "expected 'class cx cy w h' (5 fields), got " + std::to_string(tok.size()));
    YoloLabel l;
    if (!parse_int(tok[0], l.cls))
      bad_line(path, lineno, "class '" + tok[0] + "' is not a non-negative integer");
    if (l.cls >= classes)
      bad_line(path, lineno, "class " + tok[0] + " out of range 0.." + std::to_string(classes - 1));
    double* v[4] = {&l.cx, &l.cy, &l.w, &l.h};
    const char* names[4] = {"cx", "cy", "w", "h"};
    for (int k = 0; k < 4; ++k) {
      if (!parse_double(tok[static_cast<std::size_t>(k) + 1], *v[k]))
        bad_line(path, lineno, std::string(names[k]) + " '" + tok[k + 1] + "' is not a number");
      if (*v[k] < 0.0 || *v[k] > 1.0)
        bad_line(path, lineno, std::string(names[k]) + " = " + tok[k + 1] + " is outside [0, 1]");
    }
    if (!(l.w > 0.0 && l.h > 0.0)) bad_line(path, lineno, "empty box (w or h is 0)");
    if (l.cx - 0.5 * l.w < -kSlack || l.cx + 0.5 * l.w > 1.0 + kSlack ||
        l.cy - 0.5 * l.h < -kSlack || l.cy + 0.5 * l.h > 1.0 + kSlack)
      bad_line(path, lineno, "box reaches past the image edge");
    out.push_back(l);
  }
  if (in.bad()) throw std::runtime_error("error reading label file " + path);
  return out;
}

std::vector<std::string> read_image_list(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read image list " + path);
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto a = line.find_first_not_of(" \t");
    if (a == std::string::npos) continue;
    const auto b = line.find_last_not_of(" \t");
    out.push_back(line.substr(a, b - a + 1));
  }
  if (in.bad()) throw std::runtime_error("error reading image list " + path);
  return out;
}

std::string label_path_for(const std::string& image_path) {
  const std::string key = "images/";
  const auto at = image_path.rfind(key);
  if (at == std::string::npos || (at > 0 && image_path[at - 1] != '/'))
    throw std::runtime_error("image path " + image_path + " has no 'images/' folder for labels/");
  std::string p = image_path;
  p.replace(at, key.size(), "labels/");
  const auto dot = p.rfind('.');
  const auto slash = p.rfind('/');
  if (dot == std::string::npos || dot < slash) return p + ".txt";
  return p.substr(0, dot) + ".txt";
}

std::vector<YoloLabel> crop_yolo_labels(const std::vector<YoloLabel>& labels, int image_w,
                                        int image_h, int x0, int y0, int crop_w, int crop_h,
                                        double min_area_px) {
  if (image_w <= 0 || image_h <= 0 || crop_w <= 0 || crop_h <= 0 || x0 < 0 || y0 < 0 ||
      x0 + crop_w > image_w || y0 + crop_h > image_h)
    throw std::invalid_argument("crop " + std::to_string(crop_w) + "x" + std::to_string(crop_h) +
                                " at (" + std::to_string(x0) + ", " + std::to_string(y0) +
                                ") is not inside the " + std::to_string(image_w) + "x" +
                                std::to_string(image_h) + " image");
  std::vector<YoloLabel> out;
  const double cx0 = x0, cy0 = y0, cx1 = x0 + crop_w, cy1 = y0 + crop_h;
  for (const YoloLabel& l : labels) {
    // Pixel edges: 0 is the image's left (top) edge.
    const double l0 = std::max((l.cx - 0.5 * l.w) * image_w, cx0);
    const double l1 = std::min((l.cx + 0.5 * l.w) * image_w, cx1);
    const double t0 = std::max((l.cy - 0.5 * l.h) * image_h, cy0);
    const double t1 = std::min((l.cy + 0.5 * l.h) * image_h, cy1);
    if (!(l1 > l0 && t1 > t0) || (l1 - l0) * (t1 - t0) < min_area_px) continue;
    YoloLabel c;
    c.cls = l.cls;
    c.cx = (0.5 * (l0 + l1) - cx0) / crop_w;
    c.cy = (0.5 * (t0 + t1) - cy0) / crop_h;
    c.w = (l1 - l0) / crop_w;
    c.h = (t1 - t0) / crop_h;
    out.push_back(c);
  }
  return out;
}

void zoom_rgb(const std::uint8_t* rgb, int image_w, int image_h, int x0, int y0, int w, int h,
              int out_w, int out_h, std::uint8_t* out) {
  if (w <= 0 || h <= 0 || out_w <= 0 || out_h <= 0 || x0 < 0 || y0 < 0 || x0 + w > image_w ||
      y0 + h > image_h)
    throw std::invalid_argument("zoom_rgb: empty region or size, or a region outside the image");
  const cv::Mat src(
      h, w, CV_8UC3,
      const_cast<std::uint8_t*>(rgb) + (static_cast<std::size_t>(y0) * image_w + x0) * 3,
      static_cast<std::size_t>(image_w) * 3);
  cv::Mat dst(out_h, out_w, CV_8UC3, out);
  cv::resize(src, dst, dst.size(), 0.0, 0.0, cv::INTER_LINEAR);
}

}  // namespace shark::autonomy
