#include "autonomy/perception/vision/dnnl_yolo.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <oneapi/dnnl/dnnl.hpp>
#include <stdexcept>
#include <string>
#include <utility>

namespace shark::autonomy {

namespace {

using dnnl::memory;
using Tag = memory::format_tag;
constexpr memory::data_type kF32 = memory::data_type::f32;
constexpr memory::data_type kBf16 = memory::data_type::bf16;

// float -> bfloat16, rounded to nearest even (what oneDNN's reorder does).
std::uint16_t to_bf16(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  if ((u & 0x7fffffffu) > 0x7f800000u) return static_cast<std::uint16_t>((u >> 16) | 0x40u);
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<std::uint16_t>(u >> 16);
}

enum Layer { B1, B2, B3, B4, B5, B6, B7, Lat, Fuse, Head8, Head16 };

int out_size(int in, const DnnlConv& c) { return (in + 2 * c.pad - c.kernel) / c.stride + 1; }

// torch's upsample_nearest2d source index for an output size (ATen's
// nearest_idx without scale factors).
int nearest_index(int out_index, int in_size, int out_size) {
  if (out_size == in_size) return out_index;
  if (out_size == 2 * in_size) return out_index >> 1;
  const float scale = static_cast<float>(in_size) / static_cast<float>(out_size);
  return std::min(static_cast<int>(std::floor(static_cast<float>(out_index) * scale)), in_size - 1);
}

}  // namespace

struct DnnlYoloNet::Impl {
  std::array<DnnlConv, kLayers> layers;
  int anchors = 0, depth = 0;
  dnnl::engine eng{dnnl::engine::kind::cpu, 0};
  dnnl::stream strm{eng};

  // An activation, channels-last ([h, w, c] dense).
  struct Act {
    int c = 0, h = 0, w = 0;
    std::vector<float> v;          // f32 activations
    std::vector<std::uint16_t> b;  // bf16 activations
    memory mem;
  };
  bool bf16 = false;
  std::array<std::uint16_t, 256> u8_to_bf16{};  // bf16: the input's u8 / 255
  struct Conv {
    dnnl::convolution_forward prim;
    memory weights, bias, scratch;
    std::vector<float> scratch_buf;
    int src = 0, dst = 0;  // Act indices
  };
  // Everything for one input size.
  struct Plan {
    int h = 0, w = 0;
    // 0 input, 1..7 b1..b7, 8 lat, 9 cat [up(lat), p3], 10 fuse, 11 head8, 12 head16
    std::array<Act, 13> act;
    std::array<Conv, kLayers> conv;
    std::array<std::vector<float>, 2> heads;  // [A, gh, gw, D]
  };
  std::vector<std::unique_ptr<Plan>> plans;  // a few sizes (window, band)

  void make_act(Act& a, int c, int h, int w, bool f32 = false) {
    a.c = c;
    a.h = h;
    a.w = w;
    const auto n = static_cast<std::size_t>(c) * h * w;
    if (bf16 && !f32) {
      a.b.assign(n, 0);
      a.mem = memory(memory::desc({1, c, h, w}, kBf16, Tag::acdb), eng, a.b.data());
    } else {
      a.v.assign(n, 0.0f);
      a.mem = memory(memory::desc({1, c, h, w}, kF32, Tag::acdb), eng, a.v.data());
    }
  }

  // The convolution as libtorch's mkldnn_convolution sets it up (forward
  // training, channels-last source and destination, weights in the
  // kernel's choice of layout, user scratchpad), the activation a post-op.
  void make_conv(Plan& p, int layer, int src, int dst) {
    const DnnlConv& c = layers[static_cast<std::size_t>(layer)];
    Act& s = p.act[static_cast<std::size_t>(src)];
    Act& d = p.act[static_cast<std::size_t>(dst)];
    const memory::desc wd({c.out_channels, c.in_channels, c.kernel, c.kernel}, bf16 ? kBf16 : kF32,
                          Tag::any);
    const memory::desc bd({c.out_channels}, kF32, Tag::a);
    const dnnl::convolution_forward::desc desc(
        dnnl::prop_kind::forward_training, dnnl::algorithm::convolution_direct, s.mem.get_desc(),
        wd, bd, d.mem.get_desc(), {c.stride, c.stride}, {c.pad, c.pad}, {c.pad, c.pad});
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (c.leaky_relu) {
      dnnl::post_ops po;
      po.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, 0.1f, 0.0f);
      attr.set_post_ops(po);
    }
    dnnl::convolution_forward::primitive_desc pd;
    try {
      pd = dnnl::convolution_forward::primitive_desc(desc, attr, eng);
    } catch (const dnnl::error& e) {
      throw std::runtime_error(std::string("camera detector: oneDNN has no ") +
                               (bf16 ? "bf16" : "f32") + " convolution for layer " +
                               std::to_string(layer) + " on this CPU (" + e.what() +
                               "); set the detector's precision to f32");
    }
    Conv& k = p.conv[static_cast<std::size_t>(layer)];
    k.prim = dnnl::convolution_forward(pd);
    memory user_w(
        memory::desc({c.out_channels, c.in_channels, c.kernel, c.kernel}, kF32, Tag::oihw), eng,
        const_cast<float*>(c.weights.data()));
    k.weights = memory(pd.weights_desc(), eng);
    dnnl::reorder(user_w, k.weights).execute(strm, user_w, k.weights);
    k.bias = memory(bd, eng, const_cast<float*>(c.bias.data()));
    k.scratch_buf.assign(pd.scratchpad_desc().get_size() / sizeof(float) + 1, 0.0f);
    k.scratch = memory(pd.scratchpad_desc(), eng, k.scratch_buf.data());
    k.src = src;
    k.dst = dst;
  }

  Plan& plan(int h, int w) {
    for (auto& p : plans)
      if (p->h == h && p->w == w) return *p;
    if (plans.size() >= 4) plans.erase(plans.begin());
    auto p = std::make_unique<Plan>();
    p->h = h;
    p->w = w;
    auto lay = [&](int l) -> const DnnlConv& { return layers[static_cast<std::size_t>(l)]; };
    make_act(p->act[0], 3, h, w);
    int ch = h, cw = w;
    for (int l = B1; l <= B7; ++l) {
      ch = out_size(ch, lay(l));
      cw = out_size(cw, lay(l));
      make_act(p->act[static_cast<std::size_t>(l + 1)], lay(l).out_channels, ch, cw);
    }
    const Act& p3 = p->act[5];
    const Act& p4 = p->act[7];
    make_act(p->act[8], lay(Lat).out_channels, out_size(p4.h, lay(Lat)), out_size(p4.w, lay(Lat)));
    make_act(p->act[9], lay(Lat).out_channels + p3.c, p3.h, p3.w);
    make_act(p->act[10], lay(Fuse).out_channels, out_size(p3.h, lay(Fuse)),
             out_size(p3.w, lay(Fuse)));
    const Act& f3 = p->act[10];
    make_act(p->act[11], lay(Head8).out_channels, out_size(f3.h, lay(Head8)),
             out_size(f3.w, lay(Head8)), true);
    make_act(p->act[12], lay(Head16).out_channels, out_size(p4.h, lay(Head16)),
             out_size(p4.w, lay(Head16)), true);
    for (int l = B1; l <= B7; ++l) make_conv(*p, l, l, l + 1);
    make_conv(*p, Lat, 7, 8);
    make_conv(*p, Fuse, 9, 10);
    make_conv(*p, Head8, 10, 11);
    make_conv(*p, Head16, 7, 12);
    strm.wait();
    plans.push_back(std::move(p));
    return *plans.back();
  }

  void run(Plan& p, int layer) {
    Conv& k = p.conv[static_cast<std::size_t>(layer)];
    k.prim.execute(strm, {{DNNL_ARG_SRC, p.act[static_cast<std::size_t>(k.src)].mem},
                          {DNNL_ARG_WEIGHTS, k.weights},
                          {DNNL_ARG_BIAS, k.bias},
                          {DNNL_ARG_DST, p.act[static_cast<std::size_t>(k.dst)].mem},
                          {DNNL_ARG_SCRATCHPAD, k.scratch}});
  }

  // cat([nearest up-sampling of lat to p3's size, p3]) along channels.
  template <typename T>
  static void up_and_cat(const std::vector<T>& lat_v, const Act& lat, const std::vector<T>& p3_v,
                         const Act& p3, std::vector<T>& cat_v, const Act& cat) {
    const std::size_t lc = static_cast<std::size_t>(lat.c), pc = static_cast<std::size_t>(p3.c);
    for (int y = 0; y < cat.h; ++y) {
      const int sy = nearest_index(y, lat.h, cat.h);
      for (int x = 0; x < cat.w; ++x) {
        const int sx = nearest_index(x, lat.w, cat.w);
        T* o = cat_v.data() + (static_cast<std::size_t>(y) * cat.w + x) * (lc + pc);
        const T* a = lat_v.data() + (static_cast<std::size_t>(sy) * lat.w + sx) * lc;
        const T* b = p3_v.data() + (static_cast<std::size_t>(y) * p3.w + x) * pc;
        std::copy(a, a + lc, o);
        std::copy(b, b + pc, o + lc);
      }
    }
  }

  // [gh, gw, A * D] -> [A, gh, gw, D] (YoloNetImpl::layout).
  void layout(const Act& h, std::vector<float>& out) const {
    const std::size_t cells = static_cast<std::size_t>(h.h) * h.w;
    const auto d = static_cast<std::size_t>(depth);
    out.resize(cells * static_cast<std::size_t>(anchors) * d);
    for (std::size_t a = 0; a < static_cast<std::size_t>(anchors); ++a)
      for (std::size_t cell = 0; cell < cells; ++cell) {
        const float* s = h.v.data() + cell * static_cast<std::size_t>(h.c) + a * d;
        std::copy(s, s + d, out.data() + (a * cells + cell) * d);
      }
  }
};

DnnlYoloNet::DnnlYoloNet(std::array<DnnlConv, kLayers> layers, int anchors, int depth,
                         Precision precision)
    : impl_(std::make_unique<Impl>()) {
  impl_->bf16 = precision == Precision::Bf16;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const DnnlConv& c = layers[i];
    const auto kk = static_cast<std::size_t>(c.kernel) * static_cast<std::size_t>(c.kernel);
    if (c.out_channels < 1 || c.in_channels < 1 || c.kernel < 1 || c.stride < 1 || c.pad < 0 ||
        c.weights.size() != static_cast<std::size_t>(c.out_channels) * c.in_channels * kk ||
        c.bias.size() != static_cast<std::size_t>(c.out_channels))
      throw std::invalid_argument("DnnlYoloNet: layer " + std::to_string(i) + " is malformed");
  }
  if (layers[Head8].out_channels != anchors * depth ||
      layers[Head16].out_channels != anchors * depth)
    throw std::invalid_argument("DnnlYoloNet: the heads must have anchors x depth channels");
  impl_->layers = std::move(layers);
  impl_->anchors = anchors;
  impl_->depth = depth;
  // bf16 on a CPU oneDNN cannot run it on: say so now, not at the first
  // frame (the camera pipeline turns a detector's throw into empty frames).
  if (impl_->bf16) {
    for (int i = 0; i < 256; ++i)
      impl_->u8_to_bf16[static_cast<std::size_t>(i)] = to_bf16(static_cast<float>(i) / 255.0f);
    impl_->plan(32, 32);
    impl_->plans.clear();
  }
}

DnnlYoloNet::~DnnlYoloNet() = default;

bool DnnlYoloNet::cpu_has_bf16() {
  // oneDNN's ISA values are bit sets: each includes the bits of the ones below.
  const auto isa = static_cast<unsigned>(dnnl::get_effective_cpu_isa());
  const auto want = static_cast<unsigned>(dnnl::cpu_isa::avx512_core_bf16);
  return (isa & want) == want;
}
DnnlYoloNet::DnnlYoloNet(DnnlYoloNet&&) noexcept = default;
DnnlYoloNet& DnnlYoloNet::operator=(DnnlYoloNet&&) noexcept = default;

std::array<DnnlYoloNet::Head, 2> DnnlYoloNet::forward(const unsigned char* rgb, int h, int w) {
  if (h < 32 || w < 32 || h % 16 != 0 || w % 16 != 0)
    throw std::invalid_argument("DnnlYoloNet: input " + std::to_string(w) + "x" +
                                std::to_string(h) + " must be multiples of 16, at least 32");
  Impl& m = *impl_;
  Impl::Plan& p = m.plan(h, w);
  // As to_float(): u8 -> float, divided by 255 (IEEE division, as torch's div).
  const std::size_t n = static_cast<std::size_t>(h) * w * 3;
  if (m.bf16) {
    std::uint16_t* x = p.act[0].b.data();
    for (std::size_t i = 0; i < n; ++i) x[i] = m.u8_to_bf16[rgb[i]];
  } else {
    float* x = p.act[0].v.data();
    for (std::size_t i = 0; i < n; ++i) x[i] = static_cast<float>(rgb[i]) / 255.0f;
  }
  for (int l = B1; l <= B7; ++l) m.run(p, l);
  m.run(p, Lat);
  m.strm.wait();
  if (m.bf16)
    Impl::up_and_cat(p.act[8].b, p.act[8], p.act[5].b, p.act[5], p.act[9].b, p.act[9]);
  else
    Impl::up_and_cat(p.act[8].v, p.act[8], p.act[5].v, p.act[5], p.act[9].v, p.act[9]);
  m.run(p, Fuse);
  m.run(p, Head8);
  m.run(p, Head16);
  m.strm.wait();
  m.layout(p.act[11], p.heads[0]);
  m.layout(p.act[12], p.heads[1]);
  return {Head{p.heads[0].data(), p.act[11].h, p.act[11].w},
          Head{p.heads[1].data(), p.act[12].h, p.act[12].w}};
}

}  // namespace shark::autonomy
