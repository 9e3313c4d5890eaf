// PNG files of camera frames (OpenCV imgcodecs, kept inside render) and an
// overlay of label boxes for a person to check them.
#pragma once

#include <string>
#include <vector>

#include "autonomy/io.h"
#include "render/labels.h"

namespace shark::render {

// compression: zlib level 0..9. huffman_only: zlib's Z_HUFFMAN_ONLY strategy
// (no string matching, which finds little in sensor noise): about 40 %
// faster than the default strategy at level 1 with smaller files on noisy
// frames (measured here), the dataset's choice. Throws std::runtime_error if
// the file cannot be written.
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
