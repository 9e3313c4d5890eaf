#include "autonomy/perception/vision/ground_homography.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace shark::autonomy {

namespace {

bool finite(double v) { return std::isfinite(v); }

double w_of(const Eigen::Matrix3d& h, double u, double v) {
  return h(2, 0) * u + h(2, 1) * v + h(2, 2);
}

cv::Mat camera_matrix(const HomographyCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx_px, 0.0, c.cx_px, 0.0, c.fy_px, c.cy_px, 0.0, 0.0, 1.0);
}
cv::Mat dist_coeffs(const HomographyCamera& c) {
  return (cv::Mat_<double>(1, 4) << c.k1, c.k2, c.p1, c.p2);
}

void validate_camera(const HomographyCamera& c) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("GroundHomography: camera: " + what);
  };
  if (c.width_px < 1 || c.height_px < 1) bad("image size must be positive");
  if (!(finite(c.fx_px) && c.fx_px > 0.0 && finite(c.fy_px) && c.fy_px > 0.0))
    bad("fx_px and fy_px must be positive");
  for (double v : {c.cx_px, c.cy_px, c.k1, c.k2, c.p1, c.p2, c.x_m, c.y_m, c.z_m, c.yaw_rad})
    if (!finite(v)) bad("non-finite value");
}

// Twice the signed area of the triangle abc.
double area2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

// No three of the four points on one line (relative to their spread).
void check_general_position(const std::vector<Eigen::Vector2d>& p, const char* what) {
  double span = 0.0;
  for (const auto& a : p)
    for (const auto& b : p) span = std::max(span, (a - b).norm());
  if (span <= 0.0)
    throw std::invalid_argument(std::string("GroundHomography: the ") + what + " points coincide");
  const std::size_t n = p.size();
  double best = 0.0;  // largest triangle: all collinear if ~0
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::size_t k = j + 1; k < n; ++k) {
        const double a = std::abs(area2(p[i], p[j], p[k]));
        best = std::max(best, a);
        if (n == 4 && a < 1e-6 * span * span)
          throw std::invalid_argument(std::string("GroundHomography: three of the four ") + what +
                                      " points are on one line");
      }
  if (best < 1e-6 * span * span)
    throw std::invalid_argument(std::string("GroundHomography: the ") + what +
                                " points are all on one line");
}

}  // namespace

GroundHomography::GroundHomography(const Eigen::Matrix3d& h, const HomographyCamera& camera,
                                   std::vector<GroundPointPair> pairs, std::string source)
    : camera_(camera), pairs_(std::move(pairs)), source_(std::move(source)) {
  validate_camera(camera_);
  if (!h.allFinite()) throw std::invalid_argument("GroundHomography: non-finite matrix");
  const double norm = h.norm();
  const double det = h.determinant();
  if (!(norm > 0.0) || !(std::abs(det) > 1e-12 * norm * norm * norm))
    throw std::invalid_argument("GroundHomography: singular matrix");
  h_ = h / norm;
  // Sign: the ground just in front of the camera (bottom-centre pixel) has w' > 0.
  const Eigen::Vector2d bottom = undistort_pixel(camera_.cx_px, camera_.height_px - 1.0);
  if (w_of(h_, bottom.x(), bottom.y()) < 0.0) h_ = -h_;
  h_inv_ = h_.inverse();
}

GroundHomography GroundHomography::fit(const std::vector<GroundPointPair>& pairs,
                                       const HomographyCamera& camera, std::string source) {
  validate_camera(camera);
  if (pairs.size() < 4)
    throw std::invalid_argument("GroundHomography: needs at least 4 point pairs, got " +
                                std::to_string(pairs.size()));
  for (const GroundPointPair& p : pairs)
    if (!(finite(p.u_px) && finite(p.v_px) && finite(p.x_m) && finite(p.y_m)))
      throw std::invalid_argument("GroundHomography: non-finite point pair");
  // Undistort the measured pixels with the stored camera (a temporary
  // identity homography carries the camera).
  const GroundHomography carrier(Eigen::Matrix3d::Identity(), camera);
  std::vector<Eigen::Vector2d> px, gd;
  for (const GroundPointPair& p : pairs) {
    px.push_back(carrier.undistort_pixel(p.u_px, p.v_px));
    gd.emplace_back(p.x_m, p.y_m);
  }
  check_general_position(px, "pixel");
  check_general_position(gd, "ground");
  cv::Mat hm;
  if (pairs.size() == 4) {
    std::vector<cv::Point2f> src, dst;
    for (std::size_t i = 0; i < 4; ++i) {
      src.emplace_back(static_cast<float>(px[i].x()), static_cast<float>(px[i].y()));
      dst.emplace_back(static_cast<float>(gd[i].x()), static_cast<float>(gd[i].y()));
    }
    hm = cv::getPerspectiveTransform(src, dst);
  } else {
    std::vector<cv::Point2d> src, dst;
    for (std::size_t i = 0; i < px.size(); ++i) {
      src.emplace_back(px[i].x(), px[i].y());
      dst.emplace_back(gd[i].x(), gd[i].y());
    }
    hm = cv::findHomography(src, dst, 0);  // least squares over all points
  }
  if (hm.empty() || hm.rows != 3 || hm.cols != 3)
    throw std::invalid_argument("GroundHomography: OpenCV found no homography for these points");
  Eigen::Matrix3d h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h(r, c) = hm.at<double>(r, c);
  GroundHomography out(h, camera, pairs, std::move(source));
  for (const Eigen::Vector2d& p : px)
    if (!(w_of(out.h_, p.x(), p.y()) > 0.0))
      throw std::invalid_argument(
          "GroundHomography: the points do not all map to the ground in front of the camera");
  return out;
}

Eigen::Vector2d GroundHomography::undistort_pixel(double u_px, double v_px) const {
  if (!camera_.has_distortion()) return {u_px, v_px};
  std::vector<cv::Point2d> in{{u_px, v_px}}, out;
  const cv::Mat k = camera_matrix(camera_);
  cv::undistortPoints(in, out, k, dist_coeffs(camera_), cv::noArray(), k);
  return {out[0].x, out[0].y};
}

std::optional<Eigen::Vector2d> GroundHomography::image_to_ground(double u_px, double v_px) const {
  if (!finite(u_px) || !finite(v_px)) return std::nullopt;
  const Eigen::Vector2d p = undistort_pixel(u_px, v_px);
  const Eigen::Vector3d g = h_ * Eigen::Vector3d(p.x(), p.y(), 1.0);
  // A small positive floor: points just under the horizon map to thousands of metres.
  if (!(g.z() > 1e-12)) return std::nullopt;
  const Eigen::Vector2d xy(g.x() / g.z(), g.y() / g.z());
  if (!xy.allFinite()) return std::nullopt;
  return xy;
}

std::optional<double> GroundHomography::horizon_top_px() const {
  const double top = -0.5, bottom = camera_.height_px - 0.5;
  std::optional<double> best;
  // Per column the ground is the rows below one boundary (w' grows downwards);
  // bisect it. Columns every 8 px and both edges: the undistorted horizon is a
  // line, so its highest point is at an edge; with distortion it bends
  // smoothly over hundreds of pixels.
  const double right = camera_.width_px - 0.5;
  for (double u = -0.5;; u = std::min(u + 8.0, right)) {
    if (image_to_ground(u, top)) return top;
    if (image_to_ground(u, bottom)) {
      double lo = top, hi = bottom;  // lo: sky, hi: ground
      while (hi - lo > 0.005) {
        const double mid = 0.5 * (lo + hi);
        (image_to_ground(u, mid) ? hi : lo) = mid;
      }
      if (!best || hi < *best) best = hi;
    }
    if (u >= right) break;
  }
  return best;
}

std::optional<Eigen::Matrix2d> GroundHomography::jacobian(double u_px, double v_px) const {
  constexpr double d = 0.25;
  const auto up = image_to_ground(u_px + d, v_px), um = image_to_ground(u_px - d, v_px);
  const auto vp = image_to_ground(u_px, v_px + d), vm = image_to_ground(u_px, v_px - d);
  if (!up || !um || !vp || !vm) return std::nullopt;
  Eigen::Matrix2d j;
  j.col(0) = (*up - *um) / (2.0 * d);
  j.col(1) = (*vp - *vm) / (2.0 * d);
  return j;
}

std::optional<Eigen::Vector2d> GroundHomography::ground_to_image(double x_m, double y_m) const {
  if (!finite(x_m) || !finite(y_m)) return std::nullopt;
  const Eigen::Vector3d q = h_inv_ * Eigen::Vector3d(x_m, y_m, 1.0);
  // The inverse's w has the sign of the forward map's: keep the front side.
  const Eigen::Vector3d back = h_ * q;
  if (!(std::abs(q.z()) > 1e-15) || !(back.z() * q.z() > 0.0)) return std::nullopt;
  Eigen::Vector2d uv(q.x() / q.z(), q.y() / q.z());
  if (!(w_of(h_, uv.x(), uv.y()) > 0.0)) return std::nullopt;
  if (camera_.has_distortion()) {
    // Undistorted pixel -> normalised -> distorted (render/camera.h's model).
    const double x = (uv.x() - camera_.cx_px) / camera_.fx_px;
    const double y = (uv.y() - camera_.cy_px) / camera_.fy_px;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + camera_.k1 * r2 + camera_.k2 * r2 * r2;
    const double xd = x * radial + 2.0 * camera_.p1 * x * y + camera_.p2 * (r2 + 2.0 * x * x);
    const double yd = y * radial + camera_.p1 * (r2 + 2.0 * y * y) + 2.0 * camera_.p2 * x * y;
    uv = {camera_.fx_px * xd + camera_.cx_px, camera_.fy_px * yd + camera_.cy_px};
  }
  return uv;
}

std::vector<MarkBlob> find_mark_blobs(const CameraImage& img, int threshold_dn, int min_px) {
  if (img.width <= 0 || img.height <= 0 ||
      img.rgb.size() != static_cast<std::size_t>(img.width) * img.height * 3)
    throw std::invalid_argument("find_mark_blobs: image size does not match its data");
  const cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.rgb.data()));
  std::vector<cv::Mat> ch;
  cv::split(rgb, ch);
  cv::Mat darkest;
  cv::min(ch[0], ch[1], darkest);
  cv::min(darkest, ch[2], darkest);
  cv::Mat mask;
  cv::threshold(darkest, mask, threshold_dn - 0.5, 255, cv::THRESH_BINARY);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<MarkBlob> out;
  for (int i = 1; i < n; ++i) {  // 0: the background
    MarkBlob b;
    b.left = stats.at<int>(i, cv::CC_STAT_LEFT);
    b.top = stats.at<int>(i, cv::CC_STAT_TOP);
    b.width = stats.at<int>(i, cv::CC_STAT_WIDTH);
    b.height = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    b.area_px = stats.at<int>(i, cv::CC_STAT_AREA);
    if (b.area_px < min_px) continue;
    if (b.left == 0 || b.top == 0 || b.left + b.width == img.width ||
        b.top + b.height == img.height)
      continue;
    b.centroid_px = {centroids.at<double>(i, 0), centroids.at<double>(i, 1)};
    out.push_back(b);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const MarkBlob& a, const MarkBlob& b) { return a.area_px > b.area_px; });
  return out;
}

Eigen::Vector2d base_centre_from_contact(const Eigen::Vector2d& contact,
                                         const HomographyCamera& camera, double base_offset_m) {
  const Eigen::Vector2d ray = contact - Eigen::Vector2d(camera.x_m, camera.y_m);
  const double n = ray.norm();
  if (!(n > 1e-9)) return contact;
  const Eigen::Vector2d dir = ray / n;
  const double c = dir.dot(Eigen::Vector2d(std::cos(camera.yaw_rad), std::sin(camera.yaw_rad)));
  return contact + dir * (base_offset_m / std::max(c, 0.5));
}

// ---- file IO ---------------------------------------------------------------

namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s(buf);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // read back as a real
  return s;
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += (c == '\n' ? ' ' : c);
  }
  return out + "\"";
}

struct Reader {
  std::string file;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::runtime_error(file + ": " + key + ": " + what);
  }
  double real(const cv::FileNode& n, const std::string& key) const {
    if (n.empty() || n.isNone()) fail(key, "missing");
    if (!n.isReal() && !n.isInt()) fail(key, "wrong type: expected a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) fail(key, "not a finite number");
    return v;
  }
  int integer(const cv::FileNode& n, const std::string& key, int lo, int hi) const {
    if (n.empty() || n.isNone()) fail(key, "missing");
    if (!n.isInt()) fail(key, "wrong type: expected an integer");
    const int v = static_cast<int>(n);
    if (v < lo || v > hi)
      fail(key, "value " + std::to_string(v) + " out of range [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
    return v;
  }
  // Keys of a map, each once and all known.
  void keys(const cv::FileNode& map, const std::string& where,
            const std::vector<std::string>& known, const std::vector<std::string>& required) const {
    if (!map.isMap()) fail(where, "wrong type: expected a mapping of keys");
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      const std::string k = (*it).name();
      const std::string dk = where.empty() ? k : where + "." + k;
      if (std::find(known.begin(), known.end(), k) == known.end()) {
        std::string list;
        for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
        fail(dk, "unknown key; known: " + list);
      }
      if (!seen.insert(k).second) fail(dk, "given twice");
    }
    for (const auto& r : required)
      if (!seen.count(r)) fail(where.empty() ? r : where + "." + r, "missing");
  }
};

}  // namespace

void GroundHomography::save(const std::string& path) const {
  std::ostringstream os;
  os << "%YAML:1.0\n";
  os << "# Ground homography (paper eq. 10-11, shark autonomy/perception/vision/"
        "ground_homography.h):\n";
  os << "# [x', y', w']^T = H [u, v, 1]^T on undistorted pixels, (x, y) = (x'/w', y'/w') in the\n";
  os << "# body frame (x forward, y left, origin the CoG on the ground) [m]. H row-major.\n";
  if (!source_.empty()) os << "source: " << quoted(source_) << "\n";
  os << "homography: [";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) os << num(h_(r, c)) << (r == 2 && c == 2 ? "" : ", ");
  os << "]\n";
  os << "# The camera it was made for: image size, intrinsics [px], OpenCV distortion.\n";
  os << "image_width_px: " << camera_.width_px << "\n";
  os << "image_height_px: " << camera_.height_px << "\n";
  os << "fx_px: " << num(camera_.fx_px) << "\n";
  os << "fy_px: " << num(camera_.fy_px) << "\n";
  os << "cx_px: " << num(camera_.cx_px) << "\n";
  os << "cy_px: " << num(camera_.cy_px) << "\n";
  os << "k1: " << num(camera_.k1) << "\n";
  os << "k2: " << num(camera_.k2) << "\n";
  os << "p1: " << num(camera_.p1) << "\n";
  os << "p2: " << num(camera_.p2) << "\n";
  os << "# Camera position [m] and heading [rad] in the body frame.\n";
  os << "camera_x_m: " << num(camera_.x_m) << "\n";
  os << "camera_y_m: " << num(camera_.y_m) << "\n";
  os << "camera_z_m: " << num(camera_.z_m) << "\n";
  os << "camera_yaw_rad: " << num(camera_.yaw_rad) << "\n";
  os << "# The pixel (as measured) / ground point pairs H was made from.\n";
  os << "points:\n";
  for (const GroundPointPair& p : pairs_)
    os << "  - { u_px: " << num(p.u_px) << ", v_px: " << num(p.v_px) << ", x_m: " << num(p.x_m)
       << ", y_m: " << num(p.y_m) << " }\n";
  if (pairs_.empty()) os << "  []\n";
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write ground homography '" + path + "'");
  out << os.str();
  if (!out) throw std::runtime_error("cannot write ground homography '" + path + "'");
}

GroundHomography GroundHomography::load(const std::string& path) {
  const Reader rd{path};
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw std::runtime_error("cannot open ground homography '" + path + "'");
    std::string first;
    std::getline(probe, first);
    if (first.rfind("%YAML:1.0", 0) != 0)
      throw std::runtime_error(path + ": the first line must be '%YAML:1.0' (OpenCV FileStorage)");
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML))
      throw std::runtime_error("cannot open ground homography '" + path + "'");
  } catch (const cv::Exception& e) {
    // OpenCV's parser puts "file(line): what" in the function field.
    throw std::runtime_error(path + ": YAML syntax error: " + e.func + " (" + e.err + ")");
  }
  const cv::FileNode root = fs.root();
  rd.keys(
      root, "",
      {"source", "homography", "image_width_px", "image_height_px", "fx_px", "fy_px", "cx_px",
       "cy_px", "k1", "k2", "p1", "p2", "camera_x_m", "camera_y_m", "camera_z_m", "camera_yaw_rad",
       "points"},
      {"homography", "image_width_px", "image_height_px", "fx_px", "fy_px", "cx_px", "cy_px", "k1",
       "k2", "p1", "p2", "camera_x_m", "camera_y_m", "camera_z_m", "camera_yaw_rad", "points"});
  std::string source;
  if (!root["source"].empty()) {
    if (!root["source"].isString()) rd.fail("source", "wrong type: expected text");
    source = static_cast<std::string>(root["source"]);
  }
  const cv::FileNode hn = root["homography"];
  if (!hn.isSeq() || hn.size() != 9)
    rd.fail("homography", "expected a list of 9 numbers (row-major 3 x 3)");
  Eigen::Matrix3d h;
  for (int i = 0; i < 9; ++i)
    h(i / 3, i % 3) = rd.real(hn[i], "homography[" + std::to_string(i) + "]");
  HomographyCamera cam;
  cam.width_px = rd.integer(root["image_width_px"], "image_width_px", 1, 100000);
  cam.height_px = rd.integer(root["image_height_px"], "image_height_px", 1, 100000);
  cam.fx_px = rd.real(root["fx_px"], "fx_px");
  cam.fy_px = rd.real(root["fy_px"], "fy_px");
  if (!(cam.fx_px > 0.0)) rd.fail("fx_px", "must be positive");
  if (!(cam.fy_px > 0.0)) rd.fail("fy_px", "must be positive");
  cam.cx_px = rd.real(root["cx_px"], "cx_px");
  cam.cy_px = rd.real(root["cy_px"], "cy_px");
  cam.k1 = rd.real(root["k1"], "k1");
  cam.k2 = rd.real(root["k2"], "k2");
  cam.p1 = rd.real(root["p1"], "p1");
  cam.p2 = rd.real(root["p2"], "p2");
  cam.x_m = rd.real(root["camera_x_m"], "camera_x_m");
  cam.y_m = rd.real(root["camera_y_m"], "camera_y_m");
  cam.z_m = rd.real(root["camera_z_m"], "camera_z_m");
  cam.yaw_rad = rd.real(root["camera_yaw_rad"], "camera_yaw_rad");
  const cv::FileNode pn = root["points"];
  std::vector<GroundPointPair> pairs;
  if (!pn.isSeq()) rd.fail("points", "wrong type: expected a list of {u_px, v_px, x_m, y_m}");
  for (std::size_t i = 0; i < pn.size(); ++i) {
    const std::string k = "points[" + std::to_string(i) + "]";
    const cv::FileNode item = pn[static_cast<int>(i)];
    const std::vector<std::string> fields = {"u_px", "v_px", "x_m", "y_m"};
    rd.keys(item, k, fields, fields);
    pairs.push_back({rd.real(item["u_px"], k + ".u_px"), rd.real(item["v_px"], k + ".v_px"),
                     rd.real(item["x_m"], k + ".x_m"), rd.real(item["y_m"], k + ".y_m")});
  }
  std::optional<GroundHomography> g;
  try {
    g.emplace(h, cam, pairs, source);
  } catch (const std::invalid_argument& e) {
    rd.fail("homography", e.what());
  }
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const auto p = g->image_to_ground(pairs[i].u_px, pairs[i].v_px);
    const double range = std::hypot(pairs[i].x_m, pairs[i].y_m);
    const double err = p ? std::hypot(p->x() - pairs[i].x_m, p->y() - pairs[i].y_m) : 1e30;
    if (!(err <= 0.25 + 0.05 * range)) {
      std::ostringstream os;
      os << "the homography maps this pixel ";
      if (p)
        os << "to (" << p->x() << ", " << p->y() << ") m, " << err << " m";
      else
        os << "above the horizon, far";
      os << " from its ground point (" << pairs[i].x_m << ", " << pairs[i].y_m << ") m";
      rd.fail("points[" + std::to_string(i) + "]", os.str());
    }
  }
  return *g;
}

}  // namespace shark::autonomy
