// The camera detector's network for inference, run on oneDNN directly (the
// library libtorch's own CPU convolutions use): each convolution with its
// batch norm folded in and its leaky ReLU as the convolution's post-op,
// activations kept channels-last from layer to layer, weights reordered once
// to the kernels' layout, primitives and buffers kept per input size.
// Through libtorch (mkldnn_convolution per layer) every call re-reordered
// the weights and ran the activation, the up-sampling and the concatenation
// as separate tensor ops. The same kernels, the same numbers: the leaky ReLU
// max(x, 0.1 x) of the post-op is the one torch applies to the same float
// (DetectorDnnl test: the raw outputs are bit for bit those of the libtorch
// path). Optionally in bfloat16 (Precision::Bf16: activations and weights
// rounded to bf16; sums, bias and heads in float), which CPUs with AVX-512
// BF16 run ~1.8x as fast. No torch here: the TU compiles in seconds.
#pragma once

#include <array>
#include <memory>
#include <vector>

namespace shark::autonomy {

// One convolution: weights OIHW (dense), bias per output channel, square
// kernel k with stride and zero padding pad on every side.
struct DnnlConv {
  std::vector<float> weights, bias;
  int out_channels = 0, in_channels = 0, kernel = 1, stride = 1, pad = 0;
  bool leaky_relu = true;  // slope 0.1 below zero after the bias
};

// The layers of YoloNet (yolo_detector.cpp): b1..b7, lat, fuse, head8,
// head16, in that order.
class DnnlYoloNet {
 public:
  static constexpr int kLayers = 11;
  // Bf16: activations and weights in bfloat16, bias, accumulation and the
  // heads in float (yolo_detector.h, DetectorPrecision).
  enum class Precision { F32, Bf16 };
  // Throws std::runtime_error if oneDNN cannot run the precision here.
  DnnlYoloNet(std::array<DnnlConv, kLayers> layers, int anchors, int depth,
              Precision precision = Precision::F32);
  // Whether this CPU has AVX-512 BF16 (oneDNN's avx512_core_bf16 or better).
  static bool cpu_has_bf16();
  ~DnnlYoloNet();
  DnnlYoloNet(DnnlYoloNet&&) noexcept;
  DnnlYoloNet& operator=(DnnlYoloNet&&) noexcept;

  // One head's output: [anchors, grid_h, grid_w, depth], contiguous.
  struct Head {
    const float* data = nullptr;
    int grid_h = 0, grid_w = 0;
  };
  // x: an RGB8 image [h, w, 3] (h and w multiples of 16), scaled to [0, 1]
  // as the network was trained. The heads' data stay valid until the next
  // call with the same size.
  std::array<Head, 2> forward(const unsigned char* rgb, int h, int w);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace shark::autonomy
