// PNG files of camera frames (written with libpng, read with OpenCV
// imgcodecs, both kept inside render) and an overlay of label boxes for a
// person to check them.
#pragma once

#include <string>
#include <vector>

#include "autonomy/io.h"
#include "render/labels.h"

namespace shark::render {

// compression: zlib level 0..9 (rows Sub-filtered). huffman_only: zlib's
// Z_HUFFMAN_ONLY strategy (no string matching, which finds little in sensor
// noise): 7.7 ms CPU for a noisy 640 x 480 frame against 13.0 ms with the
// default strategy at level 1, and 8 % smaller (bench_render), the
// dataset's choice. Throws std::invalid_argument on a level outside 0..9,
// std::runtime_error on an empty image or a file that cannot be written.
void write_png(const std::string& path, const autonomy::CameraImage& img, int compression = 1,
               bool huffman_only = false);
// Throws std::runtime_error if the file cannot be read as an image.
autonomy::CameraImage read_png(const std::string& path);
// The PNG bytes in memory (for writing elsewhere, e.g. on another thread).
std::vector<unsigned char> encode_png(const autonomy::CameraImage& img, int compression = 1,
                                      bool huffman_only = false);

// A copy of img with each label's box (1 px, in a colour of its class) and
// contact point drawn.
autonomy::CameraImage draw_labels(const autonomy::CameraImage& img,
                                  const std::vector<ConeLabel>& labels);

}  // namespace shark::render
