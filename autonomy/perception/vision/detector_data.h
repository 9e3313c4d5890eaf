// Training data of the camera cone detector as `shark dataset camera` writes
// it (docs/camera.md): DATA/train.txt and DATA/val.txt list image paths
// relative to DATA, one a line; the labels of DATA/images/<stem>.png are in
// DATA/labels/<stem>.txt, YOLO format, one "class cx cy w h" line per box,
// normalised so the image edges are 0 and 1. The readers are strict: a line
// that is not exactly that (a missing or extra field, a class out of range,
// a coordinate outside [0, 1], a box reaching past the image) is an error
// naming the file and line. autonomy cannot use render's writer/reader (it
// sits below render), hence its own reader of the same format.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace shark::autonomy {

struct YoloLabel {
  int cls = 0;
  double cx = 0.0, cy = 0.0, w = 0.0, h = 0.0;  // normalised, image edges at 0 and 1
};

// Throws std::runtime_error ("<path>:<line>: ...") on a malformed line or an
// unreadable file. Blank lines are skipped.
std::vector<YoloLabel> read_yolo_labels(const std::string& path, int classes);

// Image paths of a split list, relative to the list's folder as written, in
// file order; blank lines are skipped. Throws if the file cannot be read.
std::vector<std::string> read_image_list(const std::string& path);

// The label file of an image path: images/<stem>.<ext> -> labels/<stem>.txt
// (the last "images" component replaced); throws if there is none.
std::string label_path_for(const std::string& image_path);

// The labels of an image of image_w x image_h px as seen in its crop of
// crop_w x crop_h px from pixel (x0, y0): every box clipped to the crop and
// normalised to it (edges at 0 and 1), as the frame's own edge clips a
// truncated cone's box. A box whose clipped part covers less than
// min_area_px (px^2, in the image's pixels) is left out: what is left of it
// in the crop is too little to label, as the labelling floor leaves out a
// cone with too few visible pixels. Throws std::invalid_argument when the
// crop is empty or reaches outside the image.
std::vector<YoloLabel> crop_yolo_labels(const std::vector<YoloLabel>& labels, int image_w,
                                        int image_h, int x0, int y0, int crop_w, int crop_h,
                                        double min_area_px);

// The region [x0, x0 + w) x [y0, y0 + h) of an RGB8 image image_w x image_h px,
// upsampled bilinearly to out_w x out_h px into out (pixel centres aligned,
// OpenCV's INTER_LINEAR): how the detector zooms its far band
// (YoloDetectorConfig::far_band_zoom) and the trainer its zoomed crops, whose
// labels crop_yolo_labels(labels, ..., x0, y0, w, h, ...) gives unchanged,
// being normalised. Throws std::invalid_argument on an empty region or size.
void zoom_rgb(const std::uint8_t* rgb, int image_w, int image_h, int x0, int y0, int w, int h,
              int out_w, int out_h, std::uint8_t* out);

}  // namespace shark::autonomy
