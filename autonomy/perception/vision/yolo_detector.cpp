// The YOLO-style camera cone detector in libtorch: network, inference,
// model file and training. The only translation unit of the detector that
// includes torch (a torch TU costs ~18 s and 1.2 GB to compile).
#include "autonomy/perception/vision/yolo_detector.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "autonomy/perception/vision/detector_data.h"
#include "autonomy/perception/vision/detector_metrics.h"
#include "autonomy/perception/vision/dnnl_yolo.h"
#include "autonomy/perception/vision/yolo_decode.h"
#include "autonomy/perception/vision/yolo_targets.h"
#include "common/rng.h"

namespace shark::autonomy {

namespace {

constexpr std::int64_t kModelVersion = 1;
constexpr int kDepth = 5 + kConeClasses;  // tx ty tw th obj + class logits
constexpr const auto& kStrides = kYoloStrides;

struct ConvBnImpl : torch::nn::Module {
  ConvBnImpl(int in, int out, int k, int stride)
      : conv(register_module(
            "conv",
            torch::nn::Conv2d(
                torch::nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2).bias(false)))),
        bn(register_module("bn", torch::nn::BatchNorm2d(out))) {}
  torch::Tensor forward(const torch::Tensor& x) {
    return torch::leaky_relu(bn->forward(conv->forward(x)), 0.1);
  }
  torch::nn::Conv2d conv;
  torch::nn::BatchNorm2d bn;
};
TORCH_MODULE(ConvBn);

// See yolo_detector.h for the layer list.
struct YoloNetImpl : torch::nn::Module {
  explicit YoloNetImpl(int c)
      : b1(register_module("b1", ConvBn(3, c, 3, 2))),
        b2(register_module("b2", ConvBn(c, 2 * c, 3, 2))),
        b3(register_module("b3", ConvBn(2 * c, 2 * c, 3, 1))),
        b4(register_module("b4", ConvBn(2 * c, 4 * c, 3, 2))),
        b5(register_module("b5", ConvBn(4 * c, 4 * c, 3, 1))),
        b6(register_module("b6", ConvBn(4 * c, 8 * c, 3, 2))),
        b7(register_module("b7", ConvBn(8 * c, 8 * c, 3, 1))),
        lat(register_module("lat", ConvBn(8 * c, 4 * c, 1, 1))),
        fuse(register_module("fuse", ConvBn(8 * c, 4 * c, 3, 1))),
        head8(register_module("head8", torch::nn::Conv2d(torch::nn::Conv2dOptions(
                                           4 * c, kYoloAnchorsPerHead * kDepth, 1)))),
        head16(register_module("head16", torch::nn::Conv2d(torch::nn::Conv2dOptions(
                                             8 * c, kYoloAnchorsPerHead * kDepth, 1)))) {
    // Objectness prior ~1 % (YOLOv5's trick, there by image area): without it
    // every cell starts at 0.5 and the first epochs go into unlearning that.
    for (torch::nn::Conv2d* h : {&head8, &head16}) {
      torch::NoGradGuard no_grad;
      torch::Tensor b = (*h)->bias.view({kYoloAnchorsPerHead, kDepth});
      b.select(1, 4).fill_(std::log(0.01 / 0.99));
    }
  }

  // x: [B, 3, H, W] in [0, 1] -> heads [B, A, gh, gw, 5 + C], stride 8 then 16.
  std::vector<torch::Tensor> forward(const torch::Tensor& x) {
    const torch::Tensor p3 = b5->forward(b4->forward(b3->forward(b2->forward(b1->forward(x)))));
    const torch::Tensor p4 = b7->forward(b6->forward(p3));
    torch::Tensor up = torch::upsample_nearest2d(lat->forward(p4), {p3.size(2), p3.size(3)});
    const torch::Tensor f3 = fuse->forward(torch::cat({up, p3}, 1));
    return {layout(head8->forward(f3)), layout(head16->forward(p4))};
  }

  static torch::Tensor layout(const torch::Tensor& h) {
    return h.view({h.size(0), kYoloAnchorsPerHead, kDepth, h.size(2), h.size(3)})
        .permute({0, 1, 3, 4, 2})
        .contiguous();
  }

  ConvBn b1, b2, b3, b4, b5, b6, b7, lat, fuse;
  torch::nn::Conv2d head8, head16;
};
TORCH_MODULE(YoloNet);

// The network for inference: each convolution with its batch norm folded in
// (w' = w g / sqrt(var + eps), b' = beta - mean g / sqrt(var + eps), Ioffe &
// Szegedy 2015 in eval mode), run by oneDNN (mkldnn_convolution) with the
// leaky ReLU in place. Same function as YoloNet in eval mode up to float
// rounding; it saves the batch-norm passes over every feature map, and
// libtorch would send the 1 x 1 convolutions of a batch of one on one thread
// to its im2col path on the system BLAS (the reference BLAS here).
struct FusedConv {
  torch::Tensor w, b;
  std::int64_t stride = 1, pad = 0;
  bool act = true;  // leaky ReLU 0.1 after

  static FusedConv fold(ConvBn& m) {
    FusedConv f;
    const auto& bn = m->bn;
    const torch::Tensor scale = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());
    f.w = (m->conv->weight * scale.view({-1, 1, 1, 1})).contiguous();
    f.b = (bn->bias - bn->running_mean * scale).contiguous();
    f.stride = m->conv->options.stride()->at(0);
    f.pad = f.w.size(3) / 2;  // ConvBn pads k / 2
    return f;
  }
  static FusedConv plain(torch::nn::Conv2d& c) {
    FusedConv f;
    f.w = c->weight.contiguous();
    f.b = c->bias.contiguous();
    f.act = false;
    return f;
  }
  torch::Tensor operator()(const torch::Tensor& x) const {
    torch::Tensor y = torch::mkldnn_convolution(x, w, b, {pad, pad}, {stride, stride}, {1, 1}, 1);
    if (act) torch::leaky_relu_(y, 0.1);
    return y;
  }
};

struct FusedNet {
  std::array<FusedConv, 9> c;  // b1..b7, lat, fuse
  FusedConv head8, head16;

  explicit FusedNet(YoloNet& n) {
    torch::NoGradGuard no_grad;
    std::size_t i = 0;
    for (ConvBn* m : {&n->b1, &n->b2, &n->b3, &n->b4, &n->b5, &n->b6, &n->b7, &n->lat, &n->fuse})
      c[i++] = FusedConv::fold(*m);
    head8 = FusedConv::plain(n->head8);
    head16 = FusedConv::plain(n->head16);
  }

  // The same layers for DnnlYoloNet.
  std::array<DnnlConv, DnnlYoloNet::kLayers> layers() const {
    std::array<DnnlConv, DnnlYoloNet::kLayers> out;
    auto put = [](const FusedConv& f, DnnlConv& d) {
      const torch::Tensor w = f.w.to(torch::kFloat32).contiguous();
      const torch::Tensor b = f.b.to(torch::kFloat32).contiguous();
      d.weights.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
      d.bias.assign(b.data_ptr<float>(), b.data_ptr<float>() + b.numel());
      d.out_channels = static_cast<int>(w.size(0));
      d.in_channels = static_cast<int>(w.size(1));
      d.kernel = static_cast<int>(w.size(3));
      d.stride = static_cast<int>(f.stride);
      d.pad = static_cast<int>(f.pad);
      d.leaky_relu = f.act;
    };
    for (std::size_t i = 0; i < c.size(); ++i) put(c[i], out[i]);
    put(head8, out[9]);
    put(head16, out[10]);
    return out;
  }
  FusedNet() = default;

  // As YoloNetImpl::forward.
  std::vector<torch::Tensor> forward(const torch::Tensor& x) const {
    const torch::Tensor p3 = c[4](c[3](c[2](c[1](c[0](x)))));
    const torch::Tensor p4 = c[6](c[5](p3));
    torch::Tensor up = torch::upsample_nearest2d(c[7](p4), {p3.size(2), p3.size(3)});
    const torch::Tensor f3 = c[8](torch::cat({up, p3}, 1));
    return {YoloNetImpl::layout(head8(f3)), YoloNetImpl::layout(head16(p4))};
  }
};

void check_arch(const YoloArch& a, const std::string& where) {
  auto bad = [&](const std::string& what) { throw std::runtime_error(where + ": " + what); };
  if (a.input_w < 32 || a.input_h < 32 || a.input_w > 4096 || a.input_h > 4096 ||
      a.input_w % 16 != 0 || a.input_h % 16 != 0)
    bad("input size " + std::to_string(a.input_w) + "x" + std::to_string(a.input_h) +
        " must be multiples of 16 in 32..4096");
  if (a.base_channels < 1 || a.base_channels > 256) bad("base channels must be in 1..256");
  if (a.classes != kConeClasses) bad("classes must be " + std::to_string(kConeClasses));
  for (const auto& head : a.anchors)
    for (const auto& wh : head)
      if (!(wh[0] > 0.0 && wh[1] > 0.0 && std::isfinite(wh[0]) && std::isfinite(wh[1])))
        bad("anchors must be positive");
}

// Area-averaged resize of an RGB8 frame to the network input (the same in
// training and inference, so the network sees the same pixels).
void resize_rgb(const std::uint8_t* rgb, int w, int h, int in_w, int in_h, std::uint8_t* out) {
  const cv::Mat src(h, w, CV_8UC3, const_cast<std::uint8_t*>(rgb));
  cv::Mat dst(in_h, in_w, CV_8UC3, out);
  if (w == in_w && h == in_h)
    src.copyTo(dst);
  else
    cv::resize(src, dst, dst.size(), 0.0, 0.0, cv::INTER_AREA);
}

// [N, H, W, 3] uint8 -> [N, 3, H, W] float in [0, 1].
torch::Tensor to_float(const torch::Tensor& u8) {
  return u8.permute({0, 3, 1, 2}).to(torch::kFloat32).div(255.0);
}

void save_model(YoloNet& net, const YoloArch& a, const std::string& path) {
  try {
    torch::serialize::OutputArchive archive;
    net->save(archive);
    archive.write("shark_yolo_version", torch::tensor(kModelVersion));
    archive.write("shark_yolo_arch",
                  torch::tensor(std::vector<std::int64_t>{a.input_w, a.input_h, a.base_channels,
                                                          a.classes, kYoloAnchorsPerHead}));
    std::vector<double> anchors;
    for (const auto& head : a.anchors)
      for (const auto& wh : head) anchors.insert(anchors.end(), {wh[0], wh[1]});
    archive.write(
        "shark_yolo_anchors",
        torch::tensor(anchors, torch::kFloat64).view({kYoloHeads, kYoloAnchorsPerHead, 2}));
    archive.save_to(path);
  } catch (const c10::Error& e) {
    throw std::runtime_error("cannot write detector model " + path + ": " +
                             e.what_without_backtrace());
  }
}

std::vector<YoloHead> head_views(const std::vector<torch::Tensor>& heads, const YoloArch& a,
                                 std::int64_t batch_index) {
  std::vector<YoloHead> v;
  for (int l = 0; l < kYoloHeads; ++l) {
    const torch::Tensor& t = heads[static_cast<std::size_t>(l)];
    YoloHead h;
    h.data = t.data_ptr<float>() + batch_index * t.stride(0);
    h.anchors = kYoloAnchorsPerHead;
    h.grid_h = static_cast<int>(t.size(2));
    h.grid_w = static_cast<int>(t.size(3));
    h.stride = kStrides[l];
    for (const auto& wh : a.anchors[static_cast<std::size_t>(l)]) h.anchor_wh.push_back(wh);
    v.push_back(std::move(h));
  }
  return v;
}

// Reads a model file written by save_model: its architecture and weights.
void load_model(const std::string& model_path, YoloArch& a, YoloNet& net) {
  const std::string what = "detector model " + model_path;
  if (!std::filesystem::is_regular_file(model_path)) throw std::runtime_error(what + " not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(model_path);
    torch::Tensor version, arch_t, anchors_t;
    if (!archive.try_read("shark_yolo_version", version) || version.numel() != 1 ||
        version.item<std::int64_t>() != kModelVersion)
      throw std::runtime_error(what + ": not a shark YOLO cone detector v" +
                               std::to_string(kModelVersion));
    if (!archive.try_read("shark_yolo_arch", arch_t) || arch_t.numel() != 5 ||
        !archive.try_read("shark_yolo_anchors", anchors_t) ||
        anchors_t.numel() != kYoloHeads * kYoloAnchorsPerHead * 2)
      throw std::runtime_error(what + ": architecture record missing or malformed");
    arch_t = arch_t.to(torch::kInt64).contiguous();
    const auto* ap = arch_t.data_ptr<std::int64_t>();
    if (ap[4] != kYoloAnchorsPerHead)
      throw std::runtime_error(what + ": " + std::to_string(ap[4]) +
                               " anchors per head, expected " +
                               std::to_string(kYoloAnchorsPerHead));
    a.input_w = static_cast<int>(ap[0]);
    a.input_h = static_cast<int>(ap[1]);
    a.base_channels = static_cast<int>(ap[2]);
    a.classes = static_cast<int>(ap[3]);
    anchors_t = anchors_t.to(torch::kFloat64).contiguous();
    const double* an = anchors_t.data_ptr<double>();
    for (int l = 0; l < kYoloHeads; ++l)
      for (int k = 0; k < kYoloAnchorsPerHead; ++k)
        for (int j = 0; j < 2; ++j)
          a.anchors[static_cast<std::size_t>(l)][static_cast<std::size_t>(k)]
                   [static_cast<std::size_t>(j)] = an[(l * kYoloAnchorsPerHead + k) * 2 + j];
    check_arch(a, what);
    net = YoloNet(a.base_channels);
    net->load(archive);
  } catch (const c10::Error& e) {
    throw std::runtime_error(what + " unreadable: " + e.what_without_backtrace());
  }
}

}  // namespace

struct YoloConeDetector::Impl {
  YoloArch arch;
  YoloDetectorConfig cfg;
  YoloNet net{nullptr};
  FusedNet fused;                       // cfg.fused_inference through libtorch
  std::unique_ptr<DnnlYoloNet> direct;  // cfg.fused_inference on oneDNN (onednn_direct)
  bool bf16 = false;                    // direct runs in bfloat16
  std::vector<std::uint8_t> resized;
  std::vector<std::uint8_t> mirrored;  // flip_tta's mirror image of `resized`
  std::vector<std::uint8_t> band_px;   // the far band's rows, blurred
  std::vector<std::uint8_t> zoom_px;   // ... upsampled far_band_zoom times

  // The part of the frame the network sees: frame rows [frame_row, H) resized
  // to input rows [input_row, input_h) of the full frame's input.
  struct Window {
    int frame_row = 0, input_row = 0;
  };

  // The window for boxes from frame row first_row down: cfg.roi_context_px
  // input rows above first_row, its first input row a multiple of the
  // coarsest stride (16), so both heads' cells are the full frame's cells and
  // the area resize averages the same pixel blocks; the convolutions' zero
  // padding at the cut reaches only the context rows.
  Window window(int image_h, int first_row) const {
    constexpr int kStep = static_cast<int>(kStrides[kYoloHeads - 1]);
    if (first_row <= 0 || image_h <= 0) return {};
    const double in_row =
        static_cast<double>(first_row) * arch.input_h / image_h - cfg.roi_context_px;
    int in0 = static_cast<int>(std::floor(in_row / kStep)) * kStep;
    in0 = std::min(in0, arch.input_h - 2 * kStep);  // the network needs >= 32 input rows
    // Whole frame rows only (any input row does for 480 -> 240).
    while (in0 > 0 && (static_cast<std::int64_t>(in0) * image_h) % arch.input_h != 0) in0 -= kStep;
    if (in0 <= 0) return {};
    return {static_cast<int>(static_cast<std::int64_t>(in0) * image_h / arch.input_h), in0};
  }

  std::vector<torch::Tensor> run(const CameraImage& image, const Window& win) {
    const int in_rows = arch.input_h - win.input_row;
    const int frame_rows = image.height - win.frame_row;
    resized.resize(static_cast<std::size_t>(arch.input_w) * in_rows * 3);
    resize_rgb(image.rgb.data() + static_cast<std::size_t>(win.frame_row) * image.width * 3,
               image.width, frame_rows, arch.input_w, in_rows, resized.data());
    return forward(resized.data(), in_rows, arch.input_w);
  }

  // The network on an RGB8 image [rows, cols, 3]: the heads [1, A, gh, gw, D].
  std::vector<torch::Tensor> forward(std::uint8_t* rgb, int rows, int cols) {
    if (direct) {
      std::vector<torch::Tensor> heads;
      for (const DnnlYoloNet::Head& h : direct->forward(rgb, rows, cols))
        heads.push_back(torch::from_blob(const_cast<float*>(h.data),
                                         {1, kYoloAnchorsPerHead, h.grid_h, h.grid_w, kDepth},
                                         torch::kFloat32));
      return heads;
    }
    const torch::Tensor u8 = torch::from_blob(rgb, {1, rows, cols, 3}, torch::kUInt8);
    const torch::Tensor x = to_float(u8);
    return cfg.fused_inference ? fused.forward(x) : net->forward(x);
  }

  std::vector<ImageDetection> detect(const CameraImage& image, const Window& win) {
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
      return {};
    const c10::InferenceMode inference;
    const std::vector<torch::Tensor> heads = run(image, win);
    const int in_rows = arch.input_h - win.input_row;
    std::vector<ImageDetection> dets =
        decode_yolo(head_views(heads, arch, 0), arch.classes, arch.input_w, in_rows, image.width,
                    image.height - win.frame_row, cfg.score_threshold);
    if (cfg.flip_tta) {
      for (ImageDetection& d : mirror_pass(resized.data(), in_rows, arch.input_w, image.width,
                                           image.height - win.frame_row, cfg.score_threshold))
        dets.push_back(d);
      dets = fuse_boxes(std::move(dets), cfg.tta_fuse_iou, 2);
      std::erase_if(dets, [&](const ImageDetection& d) { return d.score < cfg.score_threshold; });
    }
    for (ImageDetection& d : dets) {  // back to full-frame rows
      d.top_px += win.frame_row;
      d.bottom_px += win.frame_row;
    }
    return nms_per_class(std::move(dets), cfg.nms_iou, cfg.max_detections);
  }

  // The network on the mirror image of rgb [rows, cols, 3] (the area resize
  // and the zoom commute with it), its boxes, decoded to an image_w x image_h
  // frame, mirrored back: x -> image_w - 1 - x on pixel centres.
  std::vector<ImageDetection> mirror_pass(const std::uint8_t* rgb, int rows, int cols, int image_w,
                                          int image_h, double threshold) {
    const std::size_t row = static_cast<std::size_t>(cols) * 3;
    mirrored.resize(row * rows);
    for (int y = 0; y < rows; ++y) {
      const std::uint8_t* src = rgb + y * row;
      std::uint8_t* dst = mirrored.data() + y * row;
      for (int x = 0; x < cols; ++x) std::copy_n(src + 3 * (cols - 1 - x), 3, dst + 3 * x);
    }
    const std::vector<torch::Tensor> heads = forward(mirrored.data(), rows, cols);
    std::vector<ImageDetection> m = decode_yolo(head_views(heads, arch, 0), arch.classes, cols,
                                                rows, image_w, image_h, threshold);
    const double w1 = image_w - 1.0;
    for (ImageDetection& d : m) {
      const double l = w1 - d.right_px, r = w1 - d.left_px;
      d.left_px = l;
      d.right_px = r;
    }
    return m;
  }

  // Frame rows [first, last) of the band pass for boxes from first_row down:
  // the band's rows plus the context, out to multiples of the coarsest stride
  // (whole cells for both heads), inside the frame.
  std::pair<int, int> band(int image_w, int image_h, int first_row) const {
    constexpr int kStep = static_cast<int>(kStrides[kYoloHeads - 1]);
    if (cfg.far_band_rows <= 0 || first_row <= 0 || image_w < 2 * kStep || image_w % kStep != 0 ||
        image_h < 2 * kStep)
      return {0, 0};
    // A network that takes the frame at its own size is at full resolution
    // already: a band pass would only repeat it.
    if (cfg.far_band_zoom <= 1.0 && arch.input_w >= image_w && arch.input_h >= image_h)
      return {0, 0};
    int lo = std::max(0, (first_row - cfg.far_band_context_px) / kStep * kStep);
    const int want = first_row + cfg.far_band_rows + cfg.far_band_context_px;
    const int hi = std::min((want + kStep - 1) / kStep * kStep, image_h / kStep * kStep);
    lo = std::min(lo, hi - 2 * kStep);  // the network needs >= 32 rows
    if (lo < 0) return {0, 0};
    return {lo, hi};
  }

  // The network on frame rows [lo, hi) at full resolution, boxes in
  // full-frame pixels (score threshold and per-class NMS as detect()).
  std::vector<ImageDetection> detect_band(const CameraImage& image, int lo, int hi) {
    const int rows = hi - lo;
    band_px.resize(static_cast<std::size_t>(image.width) * rows * 3);
    const cv::Mat frame(image.height, image.width, CV_8UC3,
                        const_cast<std::uint8_t*>(image.rgb.data()));
    cv::Mat out(rows, image.width, CV_8UC3, band_px.data());
    const cv::Mat src = frame.rowRange(lo, hi);  // a view: the blur reads the rows around it
    if (cfg.far_band_blur_sigma_px > 0.0)
      cv::GaussianBlur(src, out, cv::Size(0, 0), cfg.far_band_blur_sigma_px);
    else
      src.copyTo(out);
    // The zoomed band's size: n x zoom rounded to whole cells of the coarsest
    // stride, at least `least` px.
    constexpr int kStep = static_cast<int>(kStrides[kYoloHeads - 1]);
    const bool zoom = cfg.far_band_zoom > 1.0;
    auto zoomed = [&](int n, int least) {
      if (!zoom) return n;
      return std::max(least, static_cast<int>(std::lround(n * cfg.far_band_zoom / kStep)) * kStep);
    };
    const int zw = zoomed(image.width, kStep), zh = zoomed(rows, 2 * kStep);
    std::uint8_t* px = band_px.data();
    if (zoom) {
      zoom_px.resize(static_cast<std::size_t>(zw) * zh * 3);
      zoom_rgb(band_px.data(), image.width, rows, 0, 0, image.width, rows, zw, zh, zoom_px.data());
      px = zoom_px.data();
    }
    const std::vector<torch::Tensor> heads = forward(px, zh, zw);
    // Scores times far_band_score_scale, then the detector's threshold.
    const double scale = cfg.far_band_score_scale;
    const double threshold = std::min(1.0, cfg.score_threshold / scale);
    std::vector<ImageDetection> dets =
        decode_yolo(head_views(heads, arch, 0), arch.classes, zw, zh, image.width, rows, threshold);
    if (cfg.far_band_flip) {  // as flip_tta for the band
      for (ImageDetection& d : mirror_pass(px, zh, zw, image.width, rows, threshold))
        dets.push_back(d);
      dets = fuse_boxes(std::move(dets), cfg.tta_fuse_iou, 2);
    }
    std::vector<ImageDetection> kept;
    for (ImageDetection& d : dets) {
      d.score *= scale;
      if (d.score < cfg.score_threshold) continue;
      d.top_px += lo;
      d.bottom_px += lo;
      kept.push_back(d);
    }
    dets.swap(kept);
    return nms_per_class(std::move(dets), cfg.nms_iou, cfg.max_detections);
  }

  bool valid(const CameraImage& image) const {
    return image.width > 0 && image.height > 0 &&
           image.rgb.size() == static_cast<std::size_t>(image.width) * image.height * 3;
  }

  // detect_rows(): the half-resolution pass on the window, and the band pass.
  std::vector<ImageDetection> detect_rows(const CameraImage& image, int first_row) {
    std::vector<ImageDetection> half = detect(image, window(image.height, first_row));
    const auto [lo, hi] =
        valid(image) ? band(image.width, image.height, first_row) : std::pair<int, int>{0, 0};
    if (hi <= lo) return half;
    const c10::InferenceMode inference;
    std::vector<ImageDetection> far = detect_band(image, lo, hi);
    // The seam: a contact above it is the band pass's, below it the
    // half-resolution pass's (pixel row r spans [r - 0.5, r + 0.5]).
    const double seam = first_row + cfg.far_band_rows - 0.5;
    std::vector<ImageDetection> all;
    all.reserve(half.size() + far.size());
    for (ImageDetection& d : far)
      if (cfg.far_band_union || d.bottom_px < seam) all.push_back(d);
    for (ImageDetection& d : half)
      if (cfg.far_band_union || d.bottom_px >= seam) all.push_back(d);
    return nms_per_class(std::move(all), cfg.nms_iou, cfg.max_detections);
  }
};

YoloConeDetector::YoloConeDetector(const std::string& model_path, const YoloDetectorConfig& cfg)
    : impl_(std::make_unique<Impl>()) {
  if (!(cfg.score_threshold >= 0.0 && cfg.score_threshold <= 1.0))
    throw std::runtime_error("detector: score_threshold must be in [0, 1]");
  if (!(cfg.nms_iou > 0.0 && cfg.nms_iou <= 1.0))
    throw std::runtime_error("detector: nms_iou must be in (0, 1]");
  if (cfg.max_detections < 1) throw std::runtime_error("detector: max_detections must be >= 1");
  if (cfg.roi_context_px < 0 || cfg.roi_context_px > 4096)
    throw std::runtime_error("detector: roi_context_px must be in 0..4096");
  if (cfg.far_band_rows < 0 || cfg.far_band_rows > 4096)
    throw std::runtime_error("detector: far_band_rows must be in 0..4096");
  if (!(cfg.far_band_zoom >= 1.0 && cfg.far_band_zoom <= 4.0))
    throw std::runtime_error("detector: far_band_zoom must be in [1, 4]");
  if (!(cfg.tta_fuse_iou > 0.0 && cfg.tta_fuse_iou <= 1.0))
    throw std::runtime_error("detector: tta_fuse_iou must be in (0, 1]");
  if (cfg.far_band_context_px < 0 || cfg.far_band_context_px > 4096)
    throw std::runtime_error("detector: far_band_context_px must be in 0..4096");
  if (!(cfg.far_band_score_scale > 0.0 && cfg.far_band_score_scale <= 1.0))
    throw std::runtime_error("detector: far_band_score_scale must be in (0, 1]");
  if (!(cfg.far_band_blur_sigma_px >= 0.0 && cfg.far_band_blur_sigma_px <= 10.0))
    throw std::runtime_error("detector: far_band_blur_sigma_px must be in [0, 10]");
  // The stack runs in one thread: OpenCV's pool (the frame's resize) would only
  // contend with it.
  cv::setNumThreads(1);
  impl_->cfg = cfg;
  load_model(model_path, impl_->arch, impl_->net);
  impl_->net->eval();
  if (cfg.fused_inference) {
    // One copy of the folded weights: oneDNN's, or libtorch's.
    FusedNet folded(impl_->net);
    if (cfg.onednn_direct) {
      const bool bf16 = cfg.precision == DetectorPrecision::Bf16 ||
                        (cfg.precision == DetectorPrecision::Auto && DnnlYoloNet::cpu_has_bf16());
      impl_->bf16 = bf16;
      impl_->direct = std::make_unique<DnnlYoloNet>(
          folded.layers(), kYoloAnchorsPerHead, kDepth,
          bf16 ? DnnlYoloNet::Precision::Bf16 : DnnlYoloNet::Precision::F32);
    } else
      impl_->fused = std::move(folded);
  }
  // One intra-op thread: the detector's budget is one core, and results do
  // not depend on the machine's core count.
  torch::set_num_threads(1);
}

YoloConeDetector::~YoloConeDetector() = default;

const YoloArch& YoloConeDetector::arch() const { return impl_->arch; }
const YoloDetectorConfig& YoloConeDetector::config() const { return impl_->cfg; }

const char* YoloConeDetector::precision() const { return impl_->bf16 ? "bf16" : "f32"; }

std::vector<ImageDetection> YoloConeDetector::detect(const CameraImage& image) {
  return impl_->detect(image, Impl::Window{});
}

std::vector<ImageDetection> YoloConeDetector::detect_rows(const CameraImage& image, int first_row) {
  return impl_->detect_rows(image, first_row);
}

std::pair<int, int> YoloConeDetector::band_rows(int image_w, int image_h, int first_row) const {
  return impl_->band(image_w, image_h, first_row);
}

std::vector<ImageDetection> YoloConeDetector::detect_band(const CameraImage& image, int first_row) {
  if (!impl_->valid(image)) return {};
  const auto [lo, hi] = impl_->band(image.width, image.height, first_row);
  if (hi <= lo) return {};
  const c10::InferenceMode inference;
  return impl_->detect_band(image, lo, hi);
}

int YoloConeDetector::window_first_row(int image_h, int first_row) const {
  return impl_->window(image_h, first_row).frame_row;
}

std::vector<float> YoloConeDetector::raw_output(const CameraImage& image) {
  std::vector<float> out;
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    return out;
  const c10::InferenceMode inference;
  for (const torch::Tensor& h : impl_->run(image, Impl::Window{})) {
    const float* p = h.data_ptr<float>();
    out.insert(out.end(), p, p + h.numel());
  }
  return out;
}

void YoloConeDetector::save(const std::string& path) const {
  save_model(impl_->net, impl_->arch, path);
}

// ---------------------------------------------------------------- training

namespace {

struct Split {
  torch::Tensor images;  // [N, in_h, in_w, 3] uint8
  std::vector<std::vector<YoloLabel>> labels;
  int image_w = 0, image_h = 0;  // original frame size
  std::size_t boxes = 0;
};

Split load_split(const std::string& data_dir, const std::string& list_name, int max_images,
                 int in_w, int in_h) {
  namespace fs = std::filesystem;
  const fs::path root(data_dir);
  std::vector<std::string> list = read_image_list((root / list_name).string());
  if (max_images > 0 && list.size() > static_cast<std::size_t>(max_images))
    list.resize(static_cast<std::size_t>(max_images));
  Split s;
  const auto n = static_cast<std::int64_t>(list.size());
  s.images = torch::empty({n, in_h, in_w, 3}, torch::kUInt8);
  const std::size_t frame = static_cast<std::size_t>(in_w) * in_h * 3;
  for (std::int64_t i = 0; i < n; ++i) {
    const std::string img_path = (root / list[static_cast<std::size_t>(i)]).string();
    s.labels.push_back(read_yolo_labels(
        (root / label_path_for(list[static_cast<std::size_t>(i)])).string(), kConeClasses));
    s.boxes += s.labels.back().size();
    cv::Mat bgr = cv::imread(img_path, cv::IMREAD_COLOR);
    if (bgr.empty()) throw std::runtime_error("cannot read image " + img_path);
    if (s.image_w == 0) {
      s.image_w = bgr.cols;
      s.image_h = bgr.rows;
    } else if (bgr.cols != s.image_w || bgr.rows != s.image_h) {
      throw std::runtime_error(img_path + ": " + std::to_string(bgr.cols) + "x" +
                               std::to_string(bgr.rows) + " differs from the split's " +
                               std::to_string(s.image_w) + "x" + std::to_string(s.image_h));
    }
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    resize_rgb(rgb.ptr<std::uint8_t>(), rgb.cols, rgb.rows, in_w, in_h,
               s.images.data_ptr<std::uint8_t>() + static_cast<std::size_t>(i) * frame);
  }
  return s;
}

double wh_iou(const std::array<double, 2>& a, const std::array<double, 2>& b) {
  const double inter = std::min(a[0], b[0]) * std::min(a[1], b[1]);
  return inter / (a[0] * a[1] + b[0] * b[1] - inter);
}

// k-means of the training boxes' (w, h) in input pixels with 1 - IoU as the
// distance (YOLOv2, Redmon & Farhadi 2017); deterministic: the initial
// centres are the boxes at evenly spaced area quantiles.
void kmeans_anchors(const Split& s, YoloArch& a) {
  std::vector<std::array<double, 2>> wh;
  for (const auto& img : s.labels)
    for (const YoloLabel& l : img)
      wh.push_back({std::max(1.0, l.w * a.input_w), std::max(1.0, l.h * a.input_h)});
  constexpr int k = kYoloHeads * kYoloAnchorsPerHead;
  std::array<std::array<double, 2>, k> c{};
  if (wh.size() < static_cast<std::size_t>(k)) {
    // Too few boxes for statistics: a geometric ladder of cone-shaped boxes.
    for (int i = 0; i < k; ++i)
      c[static_cast<std::size_t>(i)] = {3.0 * std::pow(2.0, i * 0.8), 5.0 * std::pow(2.0, i * 0.8)};
  } else {
    std::sort(wh.begin(), wh.end(),
              [](const auto& x, const auto& y) { return x[0] * x[1] < y[0] * y[1]; });
    for (int i = 0; i < k; ++i)
      c[static_cast<std::size_t>(i)] = wh[static_cast<std::size_t>((i + 0.5) / k * wh.size())];
    for (int it = 0; it < 50; ++it) {
      std::array<std::array<double, 3>, k> sum{};
      for (const auto& b : wh) {
        std::size_t best = 0;
        for (std::size_t j = 1; j < k; ++j)
          if (wh_iou(b, c[j]) > wh_iou(b, c[best])) best = j;
        sum[best][0] += b[0];
        sum[best][1] += b[1];
        sum[best][2] += 1.0;
      }
      for (std::size_t j = 0; j < k; ++j)
        if (sum[j][2] > 0.0) c[j] = {sum[j][0] / sum[j][2], sum[j][1] / sum[j][2]};
    }
  }
  std::sort(c.begin(), c.end(),
            [](const auto& x, const auto& y) { return x[0] * x[1] < y[0] * y[1]; });
  for (int i = 0; i < k; ++i)
    a.anchors[static_cast<std::size_t>(i / kYoloAnchorsPerHead)]
             [static_cast<std::size_t>(i % kYoloAnchorsPerHead)] = c[static_cast<std::size_t>(i)];
}

// Assigned anchors of one head in a batch.
struct HeadTargets {
  std::vector<std::int64_t> b, a, gy, gx, cls;
  std::vector<float> box;  // cx, cy, w, h in input px, 4 per target
};

void assign(const std::vector<const std::vector<YoloLabel>*>& labels,
            const std::vector<bool>& flipped, const YoloArch& arch, YoloTargetSlots rule,
            std::array<HeadTargets, kYoloHeads>& out) {
  for (const YoloTarget& c : yolo_targets(labels, flipped, arch, rule)) {
    HeadTargets& t = out[static_cast<std::size_t>(c.head)];
    t.b.push_back(c.image);
    t.a.push_back(c.anchor);
    t.gx.push_back(c.gx);
    t.gy.push_back(c.gy);
    t.cls.push_back(c.cls);
    t.box.insert(t.box.end(), {static_cast<float>(c.cx), static_cast<float>(c.cy),
                               static_cast<float>(c.w), static_cast<float>(c.h)});
  }
}

torch::Tensor long_tensor(const std::vector<std::int64_t>& v) {
  return torch::tensor(v, torch::kInt64);
}

struct LossParts {
  torch::Tensor box, obj, cls;
};

// DIoU of predicted and target boxes, both [M, 4] (cx, cy, w, h).
torch::Tensor diou(const torch::Tensor& p, const torch::Tensor& t) {
  const torch::Tensor p1 = p.slice(1, 0, 2) - 0.5 * p.slice(1, 2, 4);
  const torch::Tensor p2 = p.slice(1, 0, 2) + 0.5 * p.slice(1, 2, 4);
  const torch::Tensor t1 = t.slice(1, 0, 2) - 0.5 * t.slice(1, 2, 4);
  const torch::Tensor t2 = t.slice(1, 0, 2) + 0.5 * t.slice(1, 2, 4);
  const torch::Tensor wh = (torch::min(p2, t2) - torch::max(p1, t1)).clamp_min(0.0);
  const torch::Tensor inter = wh.select(1, 0) * wh.select(1, 1);
  const torch::Tensor uni =
      p.select(1, 2) * p.select(1, 3) + t.select(1, 2) * t.select(1, 3) - inter + 1e-9;
  const torch::Tensor iou = inter / uni;
  const torch::Tensor cwh = torch::max(p2, t2) - torch::min(p1, t1);
  const torch::Tensor c2 = (cwh * cwh).sum(1) + 1e-9;
  const torch::Tensor d = p.slice(1, 0, 2) - t.slice(1, 0, 2);
  return iou - (d * d).sum(1) / c2;
}

LossParts yolo_loss(const std::vector<torch::Tensor>& heads,
                    const std::array<HeadTargets, kYoloHeads>& targets, const YoloArch& arch,
                    const YoloTrainConfig& cfg) {
  LossParts lp{torch::zeros({}), torch::zeros({}), torch::zeros({})};
  for (int l = 0; l < kYoloHeads; ++l) {
    const torch::Tensor& h = heads[static_cast<std::size_t>(l)];
    const HeadTargets& t = targets[static_cast<std::size_t>(l)];
    torch::Tensor tobj = torch::zeros({h.size(0), h.size(1), h.size(2), h.size(3)});
    if (!t.b.empty()) {
      const auto m = static_cast<std::int64_t>(t.b.size());
      const torch::Tensor bi = long_tensor(t.b), ai = long_tensor(t.a), yi = long_tensor(t.gy),
                          xi = long_tensor(t.gx);
      const torch::Tensor sel = h.index({bi, ai, yi, xi});  // [M, depth]
      std::vector<float> anc, cell;
      for (std::int64_t k = 0; k < m; ++k) {
        const auto& an = arch.anchors[static_cast<std::size_t>(l)]
                                     [static_cast<std::size_t>(t.a[static_cast<std::size_t>(k)])];
        anc.insert(anc.end(), {static_cast<float>(an[0]), static_cast<float>(an[1])});
        cell.insert(cell.end(), {static_cast<float>(t.gx[static_cast<std::size_t>(k)]),
                                 static_cast<float>(t.gy[static_cast<std::size_t>(k)])});
      }
      const torch::Tensor anchor_t = torch::tensor(anc).view({m, 2});
      const torch::Tensor cell_t = torch::tensor(cell).view({m, 2});
      const double s = kStrides[l];
      const torch::Tensor pxy = (torch::sigmoid(sel.slice(1, 0, 2)) * 2.0 - 0.5 + cell_t) * s;
      const torch::Tensor pwh = (torch::sigmoid(sel.slice(1, 2, 4)) * 2.0).pow(2) * anchor_t;
      const torch::Tensor tbox = torch::tensor(t.box).view({m, 4});
      const torch::Tensor d = diou(torch::cat({pxy, pwh}, 1), tbox);
      lp.box = lp.box + (1.0 - d).mean();
      tobj.index_put_({bi, ai, yi, xi}, d.detach().clamp_min(0.0));
      lp.cls = lp.cls +
               torch::nn::functional::cross_entropy(sel.slice(1, 5, kDepth), long_tensor(t.cls));
    }
    const double balance = l == 0 ? cfg.obj_balance_p3 : 1.0;
    lp.obj = lp.obj + balance * torch::nn::functional::binary_cross_entropy_with_logits(
                                    h.select(4, 4), tobj);
  }
  lp.box = lp.box * cfg.box_gain;
  lp.obj = lp.obj * cfg.obj_gain;
  lp.cls = lp.cls * cfg.cls_gain;
  return lp;
}

struct ValScore {
  double map = 0.0;
  std::array<double, kConeClasses> ap{};
};

ValScore validate_map(YoloNet& net, const Split& val, const YoloArch& arch) {
  ValScore out;
  if (val.labels.empty()) return out;
  torch::NoGradGuard no_grad;
  net->eval();
  ApAccumulator acc(0.5);
  const std::int64_t n = val.images.size(0);
  constexpr std::int64_t kBatch = 16;
  for (std::int64_t b0 = 0; b0 < n; b0 += kBatch) {
    const std::int64_t len = std::min(kBatch, n - b0);
    const std::vector<torch::Tensor> heads = net->forward(to_float(val.images.narrow(0, b0, len)));
    for (std::int64_t i = 0; i < len; ++i) {
      std::vector<ImageDetection> dets =
          nms_per_class(decode_yolo(head_views(heads, arch, i), arch.classes, arch.input_w,
                                    arch.input_h, val.image_w, val.image_h, 0.01),
                        0.45, 300);
      std::vector<TruthBox> truth;
      for (const YoloLabel& l : val.labels[static_cast<std::size_t>(b0 + i)])
        truth.push_back({(l.cx - 0.5 * l.w) * val.image_w - 0.5,
                         (l.cy - 0.5 * l.h) * val.image_h - 0.5,
                         (l.cx + 0.5 * l.w) * val.image_w - 0.5,
                         (l.cy + 0.5 * l.h) * val.image_h - 0.5, l.cls});
      acc.add_image(dets, truth);
    }
  }
  out.map = acc.map();
  for (int c = 0; c < kConeClasses; ++c) out.ap[static_cast<std::size_t>(c)] = acc.ap(c);
  return out;
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o.push_back('\\');
    if (static_cast<unsigned char>(c) < 0x20) continue;
    o.push_back(c);
  }
  return o;
}

void write_sidecar(const std::string& path, const std::string& data_dir, const YoloTrainConfig& cfg,
                   const YoloTrainResult& r) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f.precision(8);
  f << "{\n  \"model\": \"shark YOLO cone detector v" << kModelVersion
    << " (2 heads, strides 8 and 16, 3 anchors each)\",\n"
    << "  \"command\": \"" << json_escape(cfg.command) << "\",\n"
    << "  \"data\": \"" << json_escape(data_dir) << "\",\n"
    << "  \"init_model\": \"" << json_escape(cfg.init_model) << "\",\n"
    << "  \"extra_train_dirs\": [";
  for (std::size_t i = 0; i < cfg.extra_train_dirs.size(); ++i)
    f << (i ? ", " : "") << "\"" << json_escape(cfg.extra_train_dirs[i]) << "\"";
  f << "],\n"
    << "  \"input_w\": " << r.arch.input_w << ",\n  \"input_h\": " << r.arch.input_h << ",\n"
    << "  \"base_channels\": " << r.arch.base_channels << ",\n  \"anchors_px\": [";
  for (int l = 0; l < kYoloHeads; ++l)
    for (int a = 0; a < kYoloAnchorsPerHead; ++a) {
      const auto& an = r.arch.anchors[static_cast<std::size_t>(l)][static_cast<std::size_t>(a)];
      f << (l + a > 0 ? ", " : "") << "[" << an[0] << ", " << an[1] << "]";
    }
  f << "],\n"
    << "  \"train_images\": " << r.train_images << ",\n  \"train_boxes\": " << r.train_boxes
    << ",\n  \"val_images\": " << r.val_images << ",\n"
    << "  \"epochs\": " << cfg.epochs << ",\n  \"batch\": " << cfg.batch << ",\n"
    << "  \"learning_rate\": " << cfg.learning_rate << ",\n  \"seed\": " << cfg.seed << ",\n"
    << "  \"flip\": " << (cfg.flip ? "true" : "false") << ",\n"
    << "  \"crop\": [" << cfg.crop_w << ", " << cfg.crop_h << "],\n"
    << "  \"crop_top_fraction\": " << cfg.crop_top_fraction << ",\n"
    << "  \"crop_zoom_probability\": " << cfg.crop_zoom_probability << ",\n"
    << "  \"crop_zoom\": " << cfg.crop_zoom << ",\n"
    << "  \"zoom_rows\": [" << cfg.zoom_rows_lo << ", " << cfg.zoom_rows_hi << "],\n"
    << "  \"target_slots\": \""
    << (cfg.target_slots == YoloTargetSlots::SmallestBox   ? "smallest"
        : cfg.target_slots == YoloTargetSlots::OwnSlotEach ? "own"
                                                           : "shared")
    << "\",\n"
    << "  \"threads\": " << cfg.threads << ",\n"
    << "  \"train_wall_s\": " << r.wall_s << ",\n"
    << "  \"final_loss\": " << (r.epochs.empty() ? 0.0 : r.epochs.back().total) << ",\n"
    << "  \"final_val_map50\": " << r.final_val_map << ",\n  \"final_val_ap50\": [";
  for (int c = 0; c < kConeClasses; ++c)
    f << (c ? ", " : "") << r.final_val_ap[static_cast<std::size_t>(c)];
  f << "],\n  \"epoch_log\": [\n";
  for (std::size_t i = 0; i < r.epochs.size(); ++i) {
    const YoloEpochStats& e = r.epochs[i];
    f << "    {\"epoch\": " << e.epoch << ", \"loss\": " << e.total << ", \"box\": " << e.box
      << ", \"obj\": " << e.obj << ", \"cls\": " << e.cls << ", \"seconds\": " << e.seconds
      << ", \"val_map50\": " << e.val_map << "}" << (i + 1 < r.epochs.size() ? "," : "") << "\n";
  }
  f << "  ]\n}\n";
  if (!f) throw std::runtime_error("cannot write " + path);
}

}  // namespace

YoloTrainResult train_yolo_detector(const std::string& data_dir, const YoloTrainConfig& cfg,
                                    const std::string& out_path,
                                    const std::function<void(const YoloEpochStats&)>& progress,
                                    const std::function<void(const std::string&)>& log) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto bad = [](const std::string& what) {
    throw std::runtime_error("detector training: " + what);
  };
  if (cfg.epochs < 1) bad("epochs must be >= 1");
  if (cfg.batch < 1) bad("batch must be >= 1");
  if (!(cfg.learning_rate > 0.0) || !std::isfinite(cfg.learning_rate))
    bad("learning rate must be > 0");
  if (!(cfg.final_lr_fraction > 0.0 && cfg.final_lr_fraction <= 1.0))
    bad("final_lr_fraction must be in (0, 1]");
  if (cfg.warmup_iterations < 0) bad("warmup_iterations must be >= 0");
  if (cfg.max_images < 0 || cfg.max_val_images < 0) bad("image limits must be >= 0");
  if (cfg.val_every < 1) bad("val_every must be >= 1");
  if (cfg.threads < 1) bad("threads must be >= 1");
  const bool crop = cfg.crop_w > 0 || cfg.crop_h > 0;
  if (crop && (cfg.crop_w < 32 || cfg.crop_h < 32 || cfg.crop_w % 16 != 0 || cfg.crop_h % 16 != 0 ||
               cfg.crop_w > cfg.input_w || cfg.crop_h > cfg.input_h))
    bad("crop " + std::to_string(cfg.crop_w) + "x" + std::to_string(cfg.crop_h) +
        " must be multiples of 16, at least 32x32 and within the input " +
        std::to_string(cfg.input_w) + "x" + std::to_string(cfg.input_h));
  if (!(cfg.crop_top_fraction >= 0.0 && cfg.crop_top_fraction <= 1.0))
    bad("crop_top_fraction must be in [0, 1]");
  if (!(cfg.crop_min_area_px >= 0.0) || !std::isfinite(cfg.crop_min_area_px))
    bad("crop_min_area_px must be >= 0");
  if (!(cfg.crop_zoom_probability >= 0.0 && cfg.crop_zoom_probability <= 1.0))
    bad("crop_zoom_probability must be in [0, 1]");
  if (cfg.crop_zoom_probability > 0.0) {
    if (!crop) bad("zoomed crops need crops (crop_w x crop_h)");
    if (cfg.crop_zoom < 2 || cfg.crop_zoom > 4 || cfg.crop_w % cfg.crop_zoom != 0 ||
        cfg.crop_h % cfg.crop_zoom != 0)
      bad("crop_zoom must be in 2..4 and divide the crop size");
    const double zh = static_cast<double>(cfg.crop_h / cfg.crop_zoom) / cfg.input_h;
    if (!(cfg.zoom_rows_lo >= 0.0 && cfg.zoom_rows_hi <= 1.0 &&
          cfg.zoom_rows_hi - cfg.zoom_rows_lo >= zh - 1e-9))
      bad("zoom rows must lie in [0, 1] and hold a zoomed crop");
  }
  if (out_path.empty()) bad("no output path");
  YoloTrainResult r;
  r.arch.input_w = cfg.input_w;
  r.arch.input_h = cfg.input_h;
  r.arch.base_channels = cfg.base_channels;
  r.arch.anchors[0][0] = {1.0, 1.0};  // placeholder until k-means; check_arch needs > 0
  for (auto& head : r.arch.anchors)
    for (auto& wh : head) wh = {1.0, 1.0};
  check_arch(r.arch, "detector training");

  torch::set_num_threads(cfg.threads);
  torch::manual_seed(cfg.seed);
  Split train = load_split(data_dir, "train.txt", cfg.max_images, cfg.input_w, cfg.input_h);
  if (train.labels.empty()) bad(data_dir + "/train.txt lists no images");
  for (const std::string& extra : cfg.extra_train_dirs) {
    Split e = load_split(extra, "train.txt", 0, cfg.input_w, cfg.input_h);
    if (e.labels.empty()) bad(extra + "/train.txt lists no images");
    if (e.image_w != train.image_w || e.image_h != train.image_h)
      bad(extra + ": its frames are " + std::to_string(e.image_w) + "x" +
          std::to_string(e.image_h) + ", DATA's " + std::to_string(train.image_w) + "x" +
          std::to_string(train.image_h));
    train.images = torch::cat({train.images, e.images}, 0);
    train.labels.insert(train.labels.end(), std::make_move_iterator(e.labels.begin()),
                        std::make_move_iterator(e.labels.end()));
    train.boxes += e.boxes;
  }
  const std::string val_list = (std::filesystem::path(data_dir) / "val.txt").string();
  Split val;
  if (std::filesystem::exists(val_list))
    val = load_split(data_dir, "val.txt", cfg.max_val_images, cfg.input_w, cfg.input_h);
  r.train_images = train.labels.size();
  r.val_images = val.labels.size();
  r.train_boxes = train.boxes;
  YoloNet net{nullptr};
  if (cfg.init_model.empty()) {
    kmeans_anchors(train, r.arch);
    net = YoloNet(cfg.base_channels);
  } else {
    load_model(cfg.init_model, r.arch, net);
    if (r.arch.input_w != cfg.input_w || r.arch.input_h != cfg.input_h ||
        r.arch.base_channels != cfg.base_channels)
      bad(cfg.init_model + " is a " + std::to_string(r.arch.input_w) + "x" +
          std::to_string(r.arch.input_h) + " network of base width " +
          std::to_string(r.arch.base_channels) + ": give --input and --channels to match");
  }
  if (log) {
    std::ostringstream s;
    s.precision(3);
    s << r.train_images << " training images (" << r.train_boxes << " boxes), " << r.val_images
      << " validation images, input " << cfg.input_w << "x" << cfg.input_h << "; anchors (px):";
    for (const auto& head : r.arch.anchors)
      for (const auto& wh : head) s << " " << wh[0] << "x" << wh[1];
    log(s.str());
  }

  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(cfg.learning_rate));
  Rng rng(cfg.seed);
  const std::size_t n = train.labels.size();
  const std::size_t per_epoch = (n + static_cast<std::size_t>(cfg.batch) - 1) / cfg.batch;
  const double total_iters = static_cast<double>(per_epoch) * cfg.epochs;
  const double warm = std::min<double>(cfg.warmup_iterations, 0.5 * total_iters);
  std::vector<std::int64_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::int64_t>(i);
  std::size_t iter = 0;
  for (int epoch = 1; epoch <= cfg.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    // Fisher-Yates with the run's generator: the same seed, the same batches.
    for (std::size_t i = n - 1; i > 0; --i) {
      const auto j = static_cast<std::size_t>(rng.uniform_int(0, static_cast<std::int64_t>(i)));
      std::swap(order[i], order[j]);
    }
    net->train();
    YoloEpochStats st;
    st.epoch = epoch;
    for (std::size_t b0 = 0; b0 < n; b0 += static_cast<std::size_t>(cfg.batch), ++iter) {
      const std::size_t len = std::min(static_cast<std::size_t>(cfg.batch), n - b0);
      const double it = static_cast<double>(iter);
      double lr = cfg.learning_rate;
      if (it < warm) {
        lr = cfg.learning_rate * (it + 1.0) / (warm + 1.0);
      } else {
        const double f = (it - warm) / std::max(1.0, total_iters - warm);
        const double lo = cfg.learning_rate * cfg.final_lr_fraction;
        lr = lo + (cfg.learning_rate - lo) * 0.5 * (1.0 + std::cos(M_PI * f));
      }
      for (auto& g : opt.param_groups())
        static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);

      std::vector<std::int64_t> idx(order.begin() + static_cast<std::ptrdiff_t>(b0),
                                    order.begin() + static_cast<std::ptrdiff_t>(b0 + len));
      torch::Tensor x;
      std::vector<std::vector<YoloLabel>> cropped;  // the batch's labels in its crops
      YoloArch batch_arch = r.arch;                 // the grid the batch's targets go on
      if (crop) {
        const int top =
            std::min(cfg.input_h - cfg.crop_h,
                     static_cast<int>(std::lround(cfg.crop_top_fraction * cfg.input_h)));
        std::vector<torch::Tensor> parts;
        for (std::size_t i = 0; i < len; ++i) {
          const bool zoomed =
              cfg.crop_zoom_probability > 0.0 && rng.uniform(0.0, 1.0) < cfg.crop_zoom_probability;
          if (zoomed) {
            const int zw = cfg.crop_w / cfg.crop_zoom, zh = cfg.crop_h / cfg.crop_zoom;
            const int lo = static_cast<int>(std::lround(cfg.zoom_rows_lo * cfg.input_h));
            const int hi = static_cast<int>(std::lround(cfg.zoom_rows_hi * cfg.input_h));
            const auto x0 = static_cast<int>(rng.uniform_int(0, cfg.input_w - zw));
            const auto y0 = std::min(cfg.input_h - zh,
                                     static_cast<int>(rng.uniform_int(lo, std::max(lo, hi - zh))));
            const torch::Tensor frame = train.images[idx[i]];  // [H, W, 3], contiguous
            torch::Tensor big = torch::empty({cfg.crop_h, cfg.crop_w, 3}, torch::kUInt8);
            zoom_rgb(frame.data_ptr<std::uint8_t>(), cfg.input_w, cfg.input_h, x0, y0, zw, zh,
                     cfg.crop_w, cfg.crop_h, big.data_ptr<std::uint8_t>());
            parts.push_back(big);
            cropped.push_back(crop_yolo_labels(train.labels[static_cast<std::size_t>(idx[i])],
                                               cfg.input_w, cfg.input_h, x0, y0, zw, zh,
                                               cfg.crop_min_area_px));
            continue;
          }
          const auto x0 = static_cast<int>(rng.uniform_int(0, cfg.input_w - cfg.crop_w));
          const auto y0 = static_cast<int>(rng.uniform_int(top, cfg.input_h - cfg.crop_h));
          parts.push_back(train.images[idx[i]].narrow(0, y0, cfg.crop_h).narrow(1, x0, cfg.crop_w));
          cropped.push_back(crop_yolo_labels(train.labels[static_cast<std::size_t>(idx[i])],
                                             cfg.input_w, cfg.input_h, x0, y0, cfg.crop_w,
                                             cfg.crop_h, cfg.crop_min_area_px));
        }
        x = to_float(torch::stack(parts));
        batch_arch.input_w = cfg.crop_w;
        batch_arch.input_h = cfg.crop_h;
      } else {
        x = to_float(train.images.index_select(0, long_tensor(idx)));
      }
      std::vector<bool> flipped(len, false);
      std::vector<const std::vector<YoloLabel>*> labs;
      for (std::size_t i = 0; i < len; ++i) {
        labs.push_back(crop ? &cropped[i] : &train.labels[static_cast<std::size_t>(idx[i])]);
        if (cfg.flip && rng.uniform(0.0, 1.0) < 0.5) {
          flipped[i] = true;
          x[static_cast<std::int64_t>(i)] = x[static_cast<std::int64_t>(i)].flip({2});
        }
      }
      std::array<HeadTargets, kYoloHeads> targets;
      assign(labs, flipped, batch_arch, cfg.target_slots, targets);
      opt.zero_grad();
      const LossParts lp = yolo_loss(net->forward(x), targets, r.arch, cfg);
      const torch::Tensor loss = lp.box + lp.obj + lp.cls;
      loss.backward();
      opt.step();
      const double w = static_cast<double>(len) / static_cast<double>(n);
      st.box += lp.box.item<double>() * w;
      st.obj += lp.obj.item<double>() * w;
      st.cls += lp.cls.item<double>() * w;
    }
    st.total = st.box + st.obj + st.cls;
    if (!std::isfinite(st.total)) bad("loss is not finite at epoch " + std::to_string(epoch));
    if (!val.labels.empty() && (epoch % cfg.val_every == 0 || epoch == cfg.epochs)) {
      const ValScore v = validate_map(net, val, r.arch);
      st.val_map = v.map;
      r.final_val_map = v.map;
      r.final_val_ap = v.ap;
    }
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.epochs.push_back(st);
    if (progress) progress(st);
  }
  net->eval();
  save_model(net, r.arch, out_path);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  write_sidecar(out_path + ".json", data_dir, cfg, r);
  return r;
}

}  // namespace shark::autonomy
