#include "autonomy/perception/vision/camera_cone_perception.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "autonomy/perception/vision/yolo_decode.h"

namespace shark::autonomy {

namespace {

constexpr int kBlue = 0, kYellow = 1, kRed = 2, kOrange = 3, kBigOrange = 4;

}  // namespace

void validate(const CameraPerceptionConfig& c) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("CameraPerceptionConfig: " + what);
  };
  if (!(c.min_score >= 0.0 && c.min_score <= 1.0)) bad("min_score must be in [0, 1]");
  if (!(c.max_range_m > 0.0) || !std::isfinite(c.max_range_m)) bad("max_range_m must be > 0");
  if (!std::isfinite(c.min_forward_m)) bad("min_forward_m must be finite");
  if (!(c.pixel_sigma_px >= 0.0) || !std::isfinite(c.pixel_sigma_px))
    bad("pixel_sigma_px must be >= 0");
  if (!(c.box_sigma_fraction >= 0.0) || !std::isfinite(c.box_sigma_fraction))
    bad("box_sigma_fraction must be >= 0");
  if (!(c.min_std_m > 0.0) || !std::isfinite(c.min_std_m)) bad("min_std_m must be > 0");
  if (!(c.small_base_offset_m >= 0.0 && c.small_base_offset_m < 1.0))
    bad("small_base_offset_m must be in [0, 1)");
  if (!(c.big_base_offset_m >= 0.0 && c.big_base_offset_m < 1.0))
    bad("big_base_offset_m must be in [0, 1)");
  if (!(c.min_colour_probability >= 0.0 && c.min_colour_probability <= 1.0))
    bad("min_colour_probability must be in [0, 1]");
  if (!(c.cross_class_iou > 0.0 && c.cross_class_iou <= 1.0))
    bad("cross_class_iou must be in (0, 1]");
  if (!(c.roi_margin_px >= 0.0 && c.roi_margin_px <= 10000.0))
    bad("roi_margin_px must be in [0, 10000]");
}

int detector_roi_first_row(const GroundHomography& h, double margin_px) {
  const std::optional<double> horizon = h.horizon_top_px();
  if (!horizon || !std::isfinite(margin_px)) return 0;  // no ground in view: look at all of it
  // Pixel row r spans [r - 0.5, r + 0.5]: the row holding horizon - margin.
  const double v = *horizon - margin_px;
  return std::clamp(static_cast<int>(std::floor(v + 0.5)), 0, h.camera().height_px - 1);
}

CameraConePerception::CameraConePerception(const CameraPerceptionConfig& cfg,
                                           GroundHomography homography,
                                           std::unique_ptr<ConeDetector> detector)
    : cfg_(cfg), homography_(std::move(homography)), owned_(std::move(detector)) {
  validate(cfg_);
  if (!owned_) throw std::invalid_argument("CameraConePerception: no detector");
  detector_ = owned_.get();
  roi_first_row_ = cfg_.detector_roi ? detector_roi_first_row(homography_, cfg_.roi_margin_px) : 0;
}

CameraConePerception::CameraConePerception(const CameraPerceptionConfig& cfg,
                                           GroundHomography homography, ConeDetector& detector)
    : cfg_(cfg), homography_(std::move(homography)), detector_(&detector) {
  validate(cfg_);
  roi_first_row_ = cfg_.detector_roi ? detector_roi_first_row(homography_, cfg_.roi_margin_px) : 0;
}

CameraConePerception::~CameraConePerception() = default;

std::optional<ConeObservation> CameraConePerception::observe(const ImageDetection& d) {
  if (!(d.score >= cfg_.min_score)) {
    ++debug_.low_score;
    return std::nullopt;
  }
  const double u = d.contact_u_px(), v = d.contact_v_px();
  const auto contact = homography_.image_to_ground(u, v);
  const auto jac = homography_.jacobian(u, v);
  if (!contact || !jac) {
    ++debug_.off_ground;
    return std::nullopt;
  }
  const HomographyCamera& cam = homography_.camera();
  const double offset = d.cls == kBigOrange ? cfg_.big_base_offset_m : cfg_.small_base_offset_m;
  const Eigen::Vector2d p = base_centre_from_contact(*contact, cam, offset);
  const double range = (p - Eigen::Vector2d(cam.x_m, cam.y_m)).norm();
  if (!(range <= cfg_.max_range_m) || !(p.x() >= cfg_.min_forward_m) || !(p.x() > cam.x_m)) {
    ++debug_.out_of_range;
    return std::nullopt;
  }
  const double s = cfg_.pixel_sigma_px + cfg_.box_sigma_fraction * (d.bottom_px - d.top_px);
  const Eigen::Matrix2d cov = (*jac) * (s * s) * jac->transpose() +
                              Eigen::Matrix2d::Identity() * (cfg_.min_std_m * cfg_.min_std_m);
  ConeObservation o;
  o.x_m = p.x();
  o.y_m = p.y();
  o.var_x_m2 = cov(0, 0);
  o.var_y_m2 = cov(1, 1);
  o.cov_xy_m2 = 0.5 * (cov(0, 1) + cov(1, 0));
  o.confidence = std::clamp(d.score, 0.0, 1.0);
  const bool fsac = cfg_.scheme == ConeColourScheme::Fsac;
  const int left = fsac ? kRed : kBlue, right = fsac ? kBlue : kYellow;
  o.p_left = d.class_prob[left];
  o.p_right = d.class_prob[right];
  if (d.cls == kOrange)
    o.color = ObservedColor::SmallOrange;
  else if (d.cls == kBigOrange)
    o.color = ObservedColor::BigOrange;
  else if (d.cls == left && o.p_left >= cfg_.min_colour_probability)
    o.color = ObservedColor::Left;
  else if (d.cls == right && o.p_right >= cfg_.min_colour_probability)
    o.color = ObservedColor::Right;
  else
    o.color = ObservedColor::Unknown;  // e.g. yellow on an FSAC track
  ++debug_.kept;
  return o;
}

ConeObservations CameraConePerception::process(const CameraImage& image) {
  debug_ = CameraPerceptionDebug{};
  detections_.clear();
  ConeObservations out;
  out.stamp_s = image.stamp_s;
  const HomographyCamera& cam = homography_.camera();
  if (image.width != cam.width_px || image.height != cam.height_px) {
    debug_.size_mismatch = true;
    return out;
  }
  try {
    detections_ = roi_first_row_ > 0 ? detector_->detect_rows(image, roi_first_row_)
                                     : detector_->detect(image);
  } catch (const std::exception&) {
    return out;  // the hot loop never throws: no cones this frame
  }
  debug_.detections = detections_.size();
  // The boxes come best first (ConeDetector::detect), so each is judged
  // against the better-scored boxes of other classes already kept.
  kept_.clear();
  for (const ImageDetection& d : detections_) {
    if (d.score >= cfg_.min_score && cfg_.cross_class_iou < 1.0 &&
        std::any_of(kept_.begin(), kept_.end(), [&](const ImageDetection* k) {
          return k->cls != d.cls && box_iou(*k, d) > cfg_.cross_class_iou;
        })) {
      ++debug_.cross_class;
      continue;
    }
    if (auto o = observe(d)) {
      out.cones.push_back(*o);
      kept_.push_back(&d);
    }
  }
  return out;
}

}  // namespace shark::autonomy
