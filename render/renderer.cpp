#include "render/renderer.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <GL/osmesa.h>

#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "render/cone_mesh.h"

namespace shark::render {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kGroundHalfM = 900.0;  // ground square half side, < far_m
constexpr int kTexSize = 512;
// Sky cells are left out where the ground surely hides them: its hit this far
// from the ground square's centre at most (half side 900 m), and at an NDC
// depth at most kSkyCullNdc (the sky is drawn at 0.99999), before the far plane.
constexpr double kSkyNdc = 0.99999;
constexpr double kSkyCullNdc = 0.99998;
constexpr double kSkyCullHalfM = kGroundHalfM - 50.0;

// The eye depth whose NDC depth is `ndc` for near and far planes zn, zf:
// NDC depth (zf + zn) / (zf - zn) - 2 zf zn / ((zf - zn) t) solved for t.
double eye_depth_at_ndc(double zn, double zf, double ndc) {
  return 2.0 * zf * zn / ((zf + zn) - ndc * (zf - zn));
}
// Cone triangles are left out when the camera lies behind their plane, seen
// at more than asin(0.1) = 5.7 deg from it: sin^2 of that angle.
constexpr float kBackFaceSin2 = 0.01f;
// A triangle is kept when its pixel bounding box, widened by this margin
// [px], holds a pixel centre of the canvas. llvmpipe snaps vertices to
// 1/256 px and projects in float; the margin covers both many times over.
constexpr float kPixelCullMarginPx = 0.02f;
constexpr std::uint64_t kTextureSeed = 0x6A09E667F3BCC908ull;
constexpr std::uint64_t kNoiseSeed = 0xBB67AE8584CAA73Bull;
constexpr std::size_t kNoiseOffsets = std::size_t{1} << 20;  // distinct noise frames
constexpr double kNoiseScale = 24.0;  // table value per sigma (int8: +-5.3 sigma)

std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t bits(double d) {
  std::uint64_t u = 0;
  std::memcpy(&u, &d, sizeof u);
  return u;
}

const char* kConeVs = R"(#version 130
uniform mat4 u_mvp;
uniform vec3 u_sun_dir;
uniform vec3 u_sun;
uniform vec3 u_amb;
out vec3 v_col;
void main() {
  gl_Position = u_mvp * gl_Vertex;
  gl_ClipDistance[0] = gl_Vertex.z;  // enabled with the CPU's ground: cut at z = 0
  v_col = gl_Color.rgb * (u_amb + u_sun * max(dot(gl_Normal, u_sun_dir), 0.0));
}
)";
const char* kConeFs = R"(#version 130
in vec3 v_col;
void main() { gl_FragColor = vec4(v_col, 1.0); }
)";

const char* kGroundVs = R"(#version 130
uniform mat4 u_mvp;
uniform mat2 u_tex_rot;
uniform vec2 u_tex_off;
uniform float u_tex_scale;
out vec2 v_uv;
void main() {
  gl_Position = u_mvp * gl_Vertex;
  v_uv = u_tex_rot * gl_Vertex.xy * u_tex_scale + u_tex_off;
}
)";
const char* kGroundFs = R"(#version 130
uniform sampler2D u_tex;
uniform vec3 u_lit;
uniform float u_contrast;
in vec2 v_uv;
void main() {
  float t = texture2D(u_tex, v_uv).r;
  gl_FragColor = vec4(u_lit * (1.0 + u_contrast * (2.0 * t - 1.0)), 1.0);
}
)";

// The sky: a 16 x 12 grid over the screen at the far plane, drawn last
// behind the depth test (only where nothing else is); the colour per vertex
// (the gradient varies slowly over the screen), so fragments only copy it.
const char* kSkyVs = R"(#version 130
uniform vec4 u_ray;
uniform mat3 u_eye_to_world;
uniform vec3 u_horizon;
uniform vec3 u_zenith;
uniform vec3 u_sun_dir;
uniform vec3 u_glow;
out vec3 v_col;
void main() {
  gl_Position = vec4(gl_Vertex.xy, 0.99999, 1.0);  // kSkyNdc
  vec3 eye = vec3((gl_Vertex.x + u_ray.x) * u_ray.y, (gl_Vertex.y + u_ray.z) * u_ray.w, -1.0);
  vec3 d = normalize(u_eye_to_world * eye);
  float e = sqrt(max(d.z, 0.0));
  v_col = mix(u_horizon, u_zenith, e) + u_glow * pow(max(dot(d, u_sun_dir), 0.0), 8.0);
}
)";
const char* kSkyFs = R"(#version 130
in vec3 v_col;
void main() { gl_FragColor = vec4(v_col, 1.0); }
)";

const char* kIdVs = R"(#version 130
uniform mat4 u_mvp;
flat out vec4 v_id;
void main() {
  gl_Position = u_mvp * gl_Vertex;
  v_id = gl_Color;
}
)";
const char* kIdFs = R"(#version 130
flat in vec4 v_id;
void main() { gl_FragColor = v_id; }
)";

GLuint compile(GLenum kind, const char* src) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024] = {0};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OsMesaRenderer: shader compile failed: ") + log);
  }
  return s;
}

GLuint program(const char* vs, const char* fs) {
  const GLuint p = glCreateProgram();
  const GLuint v = compile(GL_VERTEX_SHADER, vs), f = compile(GL_FRAGMENT_SHADER, fs);
  glAttachShader(p, v);
  glAttachShader(p, f);
  glLinkProgram(p);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[1024] = {0};
    glGetProgramInfoLog(p, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("OsMesaRenderer: program link failed: ") + log);
  }
  return p;
}

// Tileable value noise: a lattice of random values with period `cells`,
// smoothstep-interpolated.
double lattice(const std::vector<double>& g, int cells, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const double sx = fx * fx * (3.0 - 2.0 * fx), sy = fy * fy * (3.0 - 2.0 * fy);
  auto at = [&](int i, int j) {
    i = ((i % cells) + cells) % cells;
    j = ((j % cells) + cells) % cells;
    return g[static_cast<std::size_t>(j * cells + i)];
  };
  const double a = at(x0, y0) + sx * (at(x0 + 1, y0) - at(x0, y0));
  const double b = at(x0, y0 + 1) + sx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
  return a + sy * (b - a);
}

// Asphalt-like grey: fBm over 4..256 cells plus per-texel grain, mean ~0.5.
std::vector<std::uint8_t> ground_texture() {
  Rng rng(kTextureSeed);
  std::vector<double> acc(static_cast<std::size_t>(kTexSize * kTexSize), 0.0);
  double amp = 0.5, total = 0.0;
  for (int cells = 4; cells <= 256; cells *= 2) {
    std::vector<double> g(static_cast<std::size_t>(cells * cells));
    for (double& v : g) v = rng.uniform(-1.0, 1.0);
    const double k = static_cast<double>(cells) / kTexSize;
    for (int y = 0; y < kTexSize; ++y)
      for (int x = 0; x < kTexSize; ++x)
        acc[static_cast<std::size_t>(y * kTexSize + x)] += amp * lattice(g, cells, x * k, y * k);
    total += amp;
    amp *= 0.7;
  }
  std::vector<std::uint8_t> tex(acc.size());
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const double grain = rng.uniform(-1.0, 1.0);
    const double v = 0.5 + 0.35 * acc[i] / total + 0.15 * grain;
    tex[i] = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
  }
  return tex;
}

std::uint64_t hash_cones(const std::vector<SceneCone>& cones) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  auto eat = [&](std::uint64_t v) { h = (h ^ v) * 0x100000001B3ull; };
  eat(cones.size());
  for (const SceneCone& c : cones) {
    eat(bits(c.x_m));
    eat(bits(c.y_m));
    eat(bits(c.yaw_rad));
    eat(bits(c.tilt_rad));
    eat(static_cast<std::uint64_t>(c.color));
    for (float t : c.tint) eat(bits(t));
  }
  return h;
}

// RGBA -> RGB, four pixels a step with one byte shuffle (SSSE3, which
// baseline x86-64 does not assume: chosen at run time); each store writes 16
// bytes of which the last 4 the next step overwrites. Returns the pixels done.
[[gnu::target("ssse3")]] std::size_t rgba_to_rgb_ssse3(const std::uint8_t* src, std::size_t n,
                                                       std::uint8_t* dst) {
  const __m128i pick = _mm_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  std::size_t i = 0;
  for (; i + 6 <= n; i += 4) {  // 3 i + 16 <= 3 n
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + 4 * i));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + 3 * i), _mm_shuffle_epi8(v, pick));
  }
  return i;
}

// RGBA -> RGB: the SSSE3 steps, then four-byte copies that overlap the next
// pixel's first byte (rewritten by the next copy) instead of a byte loop.
void rgba_to_rgb(const std::uint8_t* src, std::size_t n, std::uint8_t* dst) {
  if (n == 0) return;
  static const bool ssse3 = __builtin_cpu_supports("ssse3");
  std::size_t i = ssse3 ? rgba_to_rgb_ssse3(src, n, dst) : 0;
  for (; i + 1 < n; ++i) std::memcpy(dst + 3 * i, src + 4 * i, 4);
  std::memcpy(dst + 3 * (n - 1), src + 4 * (n - 1), 3);
}

// The sky's grid: kSkyGx x kSkyGy cells over the screen (the sky program's
// vertices), the colour worked out per vertex and interpolated over each
// cell's two triangles.
constexpr int kSkyGx = 16, kSkyGy = 12;

// What the sky program gets: the view and the sky's colours.
struct SkyParams {
  float ray[4];  // u_ray: proj(0, 2), 1 / proj(0, 0), proj(1, 2), 1 / proj(1, 1)
  float e2w[9];  // u_eye_to_world, column-major
  float horizon[3], zenith[3], sun_dir[3], glow[3];
};

// kSkyVs's colour at the NDC point (x, y), in float as the shader has it.
std::array<float, 3> sky_vertex_colour(const SkyParams& p, float x, float y) {
  const float ex = (x + p.ray[0]) * p.ray[1], ey = (y + p.ray[2]) * p.ray[3], ez = -1.0f;
  float d[3];
  for (int r = 0; r < 3; ++r) d[r] = p.e2w[r] * ex + p.e2w[3 + r] * ey + p.e2w[6 + r] * ez;
  const float inv = 1.0f / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (float& v : d) v *= inv;
  const float e = std::sqrt(std::max(d[2], 0.0f));
  const float sd = std::max(d[0] * p.sun_dir[0] + d[1] * p.sun_dir[1] + d[2] * p.sun_dir[2], 0.0f);
  const float s2 = sd * sd, s4 = s2 * s2, g = s4 * s4;
  std::array<float, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[static_cast<std::size_t>(k)] = p.horizon[k] * (1.0f - e) + p.zenith[k] * e + p.glow[k] * g;
  return c;
}

// Pixels [u0, u1) of an RGBA row set to the colour a + s b (per channel,
// s = gx[u] - i the pixel centre's place in its grid cell), clamped to 0..1,
// scaled to 0..255 and rounded. Four pixels a step (SSE2, baseline x86-64).
void sky_segment(const float* gx, float i, const float a[3], const float b[3], int u0, int u1,
                 std::uint8_t* row) {
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), k255 = _mm_set1_ps(255.0f);
  const __m128 half = _mm_set1_ps(0.5f), vi = _mm_set1_ps(i);
  const __m128 ar = _mm_set1_ps(a[0]), ag = _mm_set1_ps(a[1]), ab = _mm_set1_ps(a[2]);
  const __m128 br = _mm_set1_ps(b[0]), bg = _mm_set1_ps(b[1]), bb = _mm_set1_ps(b[2]);
  const __m128i alpha = _mm_set1_epi32(static_cast<int>(0xFF000000u));
  auto unorm = [&](__m128 av, __m128 bv, __m128 sv) {
    const __m128 c = _mm_min_ps(_mm_max_ps(_mm_add_ps(av, _mm_mul_ps(sv, bv)), zero), one);
    return _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(c, k255), half));
  };
  auto four = [&](int u) {
    const __m128 sv = _mm_sub_ps(_mm_loadu_ps(gx + u), vi);
    return _mm_or_si128(_mm_or_si128(unorm(ar, br, sv), _mm_slli_epi32(unorm(ag, bg, sv), 8)),
                        _mm_or_si128(_mm_slli_epi32(unorm(ab, bb, sv), 16), alpha));
  };
  // Only where nothing is drawn yet (alpha 0): the sky lies behind everything.
  auto blend = [&](__m128i old, __m128i sky) {
    const __m128i empty = _mm_cmpeq_epi32(_mm_and_si128(old, alpha), _mm_setzero_si128());
    return _mm_or_si128(_mm_and_si128(empty, sky), _mm_andnot_si128(empty, old));
  };
  int u = u0;
  for (; u + 4 <= u1; u += 4) {
    __m128i* at = reinterpret_cast<__m128i*>(row + 4 * u);
    _mm_storeu_si128(at, blend(_mm_loadu_si128(at), four(u)));
  }
  if (u < u1) {  // gx has spare entries past the row
    alignas(16) std::uint32_t tmp[4] = {0, 0, 0, 0};
    const std::size_t bytes = 4 * static_cast<std::size_t>(u1 - u);
    std::memcpy(tmp, row + 4 * u, bytes);
    const __m128i old = _mm_load_si128(reinterpret_cast<const __m128i*>(tmp));
    _mm_store_si128(reinterpret_cast<__m128i*>(tmp), blend(old, four(u)));
    std::memcpy(row + 4 * u, tmp, bytes);
  }
}

// sky_segment eight pixels a step (AVX2, chosen at run time; the same
// operations lane by lane, so the same bytes).
[[gnu::target("avx2"), gnu::always_inline]] inline __m256i sky_unorm_avx2(__m256 a, __m256 b,
                                                                          __m256 s) {
  const __m256 c =
      _mm256_min_ps(_mm256_max_ps(_mm256_add_ps(a, _mm256_mul_ps(s, b)), _mm256_setzero_ps()),
                    _mm256_set1_ps(1.0f));
  return _mm256_cvttps_epi32(
      _mm256_add_ps(_mm256_mul_ps(c, _mm256_set1_ps(255.0f)), _mm256_set1_ps(0.5f)));
}
[[gnu::target("avx2"), gnu::always_inline]] inline __m256i sky_eight_avx2(const float* gx,
                                                                          __m256 vi,
                                                                          const __m256 a[3],
                                                                          const __m256 b[3]) {
  const __m256 sv = _mm256_sub_ps(_mm256_loadu_ps(gx), vi);
  return _mm256_or_si256(_mm256_or_si256(sky_unorm_avx2(a[0], b[0], sv),
                                         _mm256_slli_epi32(sky_unorm_avx2(a[1], b[1], sv), 8)),
                         _mm256_or_si256(_mm256_slli_epi32(sky_unorm_avx2(a[2], b[2], sv), 16),
                                         _mm256_set1_epi32(static_cast<int>(0xFF000000u))));
}
// `fresh` where `old` has alpha 0 (nothing drawn there yet), else `old`.
[[gnu::target("avx2"), gnu::always_inline]] inline __m256i blend_empty_avx2(__m256i old,
                                                                            __m256i fresh) {
  const __m256i alpha = _mm256_set1_epi32(static_cast<int>(0xFF000000u));
  return _mm256_blendv_epi8(
      old, fresh, _mm256_cmpeq_epi32(_mm256_and_si256(old, alpha), _mm256_setzero_si256()));
}
[[gnu::target("avx2")]] void sky_segment_avx2(const float* gx, float i, const float a[3],
                                              const float b[3], int u0, int u1, std::uint8_t* row) {
  const __m256 vi = _mm256_set1_ps(i);
  const __m256 av[3] = {_mm256_set1_ps(a[0]), _mm256_set1_ps(a[1]), _mm256_set1_ps(a[2])};
  const __m256 bv[3] = {_mm256_set1_ps(b[0]), _mm256_set1_ps(b[1]), _mm256_set1_ps(b[2])};
  int u = u0;
  for (; u + 8 <= u1; u += 8) {
    __m256i* at = reinterpret_cast<__m256i*>(row + 4 * u);
    _mm256_storeu_si256(
        at, blend_empty_avx2(_mm256_loadu_si256(at), sky_eight_avx2(gx + u, vi, av, bv)));
  }
  if (u < u1) {  // gx has 7 spare entries past the row
    const __m256i keep =
        _mm256_cmpgt_epi32(_mm256_set1_epi32(u1 - u), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    int* at = reinterpret_cast<int*>(row + 4 * u);
    _mm256_maskstore_epi32(
        at, keep,
        blend_empty_avx2(_mm256_maskload_epi32(at, keep), sky_eight_avx2(gx + u, vi, av, bv)));
  }
}

// The pixels of the w x h RGBA canvas (row 0 at the top) that nothing covers
// yet (alpha 0), in the rows v with need[v], filled with the sky as the sky
// program draws it there: per pixel centre, the colour interpolated in the
// grid cell's triangle (the lower-right one when the centre is right of the
// cell's diagonal), clamped, scaled to 0..255 and rounded. use_avx2: eight
// pixels a step (the caller has checked that the CPU has AVX2).
void fill_sky(const SkyParams& p, int w, int h, const std::vector<std::uint8_t>& need,
              bool use_avx2, std::uint8_t* canvas) {
  int rows = h;  // rows [0, rows) hold every row in need
  while (rows > 0 && !need[static_cast<std::size_t>(rows) - 1]) --rows;
  if (rows <= 0) return;
  const float kx = static_cast<float>(kSkyGx) / static_cast<float>(w);
  const float ky = static_cast<float>(kSkyGy) / static_cast<float>(h);
  // Vertex colours of the grid rows the filled rows touch (j counts from the
  // bottom, as NDC y).
  std::array<std::array<float, 3>, (kSkyGx + 1) * (kSkyGy + 1)> col{};
  auto at = [&col](int i, int j) -> std::array<float, 3>& {
    return col[static_cast<std::size_t>(j * (kSkyGx + 1) + i)];
  };
  const int j_lo =
      std::max(0, static_cast<int>(std::floor((static_cast<float>(h - rows) + 0.5f) * ky)) - 1);
  for (int j = j_lo; j <= kSkyGy; ++j)
    for (int i = 0; i <= kSkyGx; ++i)
      at(i, j) = sky_vertex_colour(p, -1.0f + 2.0f * static_cast<float>(i) / kSkyGx,
                                   -1.0f + 2.0f * static_cast<float>(j) / kSkyGy);
  // The pixel centres' grid x, and where each cell's pixels begin.
  std::vector<float> gx(static_cast<std::size_t>(w) + 7, 0.0f);
  for (int u = 0; u < w; ++u) gx[static_cast<std::size_t>(u)] = (static_cast<float>(u) + 0.5f) * kx;
  std::array<int, kSkyGx + 1> start{};
  for (int i = 0, u = 0; i <= kSkyGx; ++i) {
    while (u < w && gx[static_cast<std::size_t>(u)] < static_cast<float>(i)) ++u;
    start[static_cast<std::size_t>(i)] = i == kSkyGx ? w : u;
  }
  const auto segment = use_avx2 ? sky_segment_avx2 : sky_segment;
  for (int v = 0; v < rows; ++v) {
    if (!need[static_cast<std::size_t>(v)]) continue;
    const float gy = (static_cast<float>(h - v) - 0.5f) * ky;  // the row's centres' grid y
    const int j = std::clamp(static_cast<int>(std::floor(gy)), 0, kSkyGy - 1);
    const float t = gy - static_cast<float>(j);
    std::uint8_t* row = canvas + static_cast<std::size_t>(v) * static_cast<std::size_t>(w) * 4;
    for (int i = 0; i < kSkyGx; ++i) {
      const auto &c00 = at(i, j), &c10 = at(i + 1, j), &c01 = at(i, j + 1), &c11 = at(i + 1, j + 1);
      float a0[3], b0[3], a1[3], b1[3];
      for (std::size_t k = 0; k < 3; ++k) {
        a0[k] = c00[k] + t * (c01[k] - c00[k]);  // upper left: c00 + t (c01 - c00) + s (c11 - c01)
        b0[k] = c11[k] - c01[k];
        a1[k] = c00[k] + t * (c11[k] - c10[k]);  // lower right: c00 + s (c10 - c00) + t (c11 - c10)
        b1[k] = c10[k] - c00[k];
      }
      const int u0 = start[static_cast<std::size_t>(i)],
                u1 = start[static_cast<std::size_t>(i) + 1];
      const float fi = static_cast<float>(i);
      // The first centre right of the diagonal (s > t): from the closed
      // form, then settled by the test itself.
      int us = std::clamp(static_cast<int>(std::ceil((fi + t) / kx - 0.5f)), u0, u1);
      while (us > u0 && !(gx[static_cast<std::size_t>(us) - 1] - fi <= t)) --us;
      while (us < u1 && gx[static_cast<std::size_t>(us)] - fi <= t) ++us;
      segment(gx.data(), fi, a0, b0, u0, us, row);
      segment(gx.data(), fi, a1, b1, us, u1, row);
    }
  }
}

// floor and ceil of a float well inside the int range, exact, without the
// libm calls that a build for baseline x86-64 (no SSE4.1 rounding) makes.
int floor_int(float x) {
  const int i = static_cast<int>(x);  // towards zero
  return x < static_cast<float>(i) ? i - 1 : i;
}
int ceil_int(float x) {
  const int i = static_cast<int>(x);
  return x > static_cast<float>(i) ? i + 1 : i;
}

// The textured ground as the ground program draws it, worked out on the CPU
// (OsMesaRenderer::BackgroundFill::Cpu). Canvas pixel (u, v)'s ray through
// its centre is d0 + u du + v dv (world, the eye-space ray (x, y, -1)) from
// the camera at `cam`; it meets the ground z = 0 at cam + s d, s = -cam_z /
// d_z, which is also the hit's eye depth. The ground shows there when d_z < 0,
// s < sky_depth (GL draws the sky at that depth, kSkyNdc, and the ground
// where it is nearer) and the hit lies inside the ground square (half side
// kGroundHalfM around (gx, gy)). Its texel: (tu, tv) = kTexSize (R (x, y)
// scale + off), the nearest texel with wrap-around (GL_NEAREST, GL_REPEAT),
// and its colour lut[texel value] (the program's formula in float, rounded).
struct GroundParams {
  Eigen::Vector3d cam, d0, du, dv;
  double gx = 0.0, gy = 0.0, sky_depth = 0.0;
  double ku = 0.0, kv = 0.0;      // the camera's own (tu, tv), reduced to [0, kTexSize)
  double mu[2] = {}, mv[2] = {};  // (tu, tv) per metre of world (x, y)
  std::array<std::uint32_t, 256> lut{};
  const std::uint8_t* tex = nullptr;  // kTexSize^2 texels and 3 spare bytes (gathers read 4)
};

// Row v's ground in float, per pixel u: dz = dz0 + u dz1 (the ray's d_z),
// tu = ku + (nu0 + u nu1) / dz, tv likewise (nu / dz = s (tu, tv) per metre
// of the ray).
struct GroundRow {
  float dz0, dz1, nu0, nu1, nv0, nv1, ku, kv;
};

GroundRow ground_row(const GroundParams& g, int v) {
  const Eigen::Vector3d r = g.d0 + static_cast<double>(v) * g.dv;
  const double cz = g.cam.z();
  auto f = [](double x) { return static_cast<float>(x); };
  return {f(r.z()),
          f(g.du.z()),
          f(-cz * (g.mu[0] * r.x() + g.mu[1] * r.y())),
          f(-cz * (g.mu[0] * g.du.x() + g.mu[1] * g.du.y())),
          f(-cz * (g.mv[0] * r.x() + g.mv[1] * r.y())),
          f(-cz * (g.mv[0] * g.du.x() + g.mv[1] * g.du.y())),
          f(g.ku),
          f(g.kv)};
}

// The pixels [ua, ub) of row v where the ground shows. They are one span:
// the row's rays lie in a plane, which meets the ground in a line, and each
// condition is a half-line or a segment of it. Each condition is linear in
// u once multiplied by d_z < 0; the span from those is settled by the exact
// test at its ends.
void ground_span(const GroundParams& g, int w, int v, int& ua, int& ub) {
  ua = ub = 0;
  const double cz = g.cam.z();
  if (!(cz > 0.0)) return;  // under the ground: it is seen from below, culled
  const Eigen::Vector3d r = g.d0 + static_cast<double>(v) * g.dv;
  auto shows = [&](int u) {
    const Eigen::Vector3d d = r + static_cast<double>(u) * g.du;
    if (!(d.z() < 0.0)) return false;
    const double s = -cz / d.z();
    return s < g.sky_depth && std::abs(g.cam.x() + s * d.x() - g.gx) < kGroundHalfM &&
           std::abs(g.cam.y() + s * d.y() - g.gy) < kGroundHalfM;
  };
  double lo = 0.0, hi = w - 1.0;
  auto below = [&](double a, double b) {  // a + b u < 0
    if (b > 0.0)
      hi = std::min(hi, -a / b);
    else if (b < 0.0)
      lo = std::max(lo, -a / b);
    else if (!(a < 0.0))
      lo = w;  // never
  };
  const double H = kGroundHalfM;
  const double ex = g.cam.x() - g.gx, ey = g.cam.y() - g.gy;
  below(r.z(), g.du.z());                                   // d_z < 0
  below(g.sky_depth * r.z() + cz, g.sky_depth * g.du.z());  // s < sky_depth
  // x - gx < H  <=>  (ex - H) d_z - cz d_x > 0, and x - gx > -H likewise.
  below(-((ex - H) * r.z() - cz * r.x()), -((ex - H) * g.du.z() - cz * g.du.x()));
  below((ex + H) * r.z() - cz * r.x(), (ex + H) * g.du.z() - cz * g.du.x());
  below(-((ey - H) * r.z() - cz * r.y()), -((ey - H) * g.du.z() - cz * g.du.y()));
  below((ey + H) * r.z() - cz * r.y(), (ey + H) * g.du.z() - cz * g.du.y());
  if (!(lo <= hi + 2.0)) return;
  ua = std::clamp(static_cast<int>(std::floor(lo)), 0, w);
  ub = std::clamp(static_cast<int>(std::ceil(hi)) + 1, ua, w);
  while (ua < ub && !shows(ua)) ++ua;
  while (ub > ua && !shows(ub - 1)) --ub;
  if (ua == ub) return;
  while (ua > 0 && shows(ua - 1)) --ua;
  while (ub < w && shows(ub)) ++ub;
}

// Pixels [ua, ub) of a row set to the ground where nothing is drawn yet
// (alpha 0), one at a time.
void ground_segment(const GroundParams& g, const GroundRow& k, int ua, int ub, std::uint32_t* row) {
  for (int u = ua; u < ub; ++u) {
    if (row[u] >> 24) continue;
    const float uf = static_cast<float>(u);
    const float dz = k.dz0 + uf * k.dz1;
    const float inv = 1.0f / dz;
    const float tu = k.ku + (k.nu0 + uf * k.nu1) * inv;
    const float tv = k.kv + (k.nv0 + uf * k.nv1) * inv;
    const int iu = floor_int(tu) & (kTexSize - 1), iv = floor_int(tv) & (kTexSize - 1);
    row[u] = g.lut[g.tex[static_cast<std::size_t>(iv) * kTexSize + static_cast<std::size_t>(iu)]];
  }
}

// ground_segment eight pixels a step (AVX2, chosen at run time; the same
// float operations lane by lane, so the same bytes).
[[gnu::target("avx2")]] void ground_segment_avx2(const GroundParams& g, const GroundRow& k, int ua,
                                                 int ub, std::uint32_t* row) {
  const __m256 lane = _mm256_setr_ps(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f);
  const __m256 dz0 = _mm256_set1_ps(k.dz0), dz1 = _mm256_set1_ps(k.dz1);
  const __m256 nu0 = _mm256_set1_ps(k.nu0), nu1 = _mm256_set1_ps(k.nu1);
  const __m256 nv0 = _mm256_set1_ps(k.nv0), nv1 = _mm256_set1_ps(k.nv1);
  const __m256 ku = _mm256_set1_ps(k.ku), kv = _mm256_set1_ps(k.kv), one = _mm256_set1_ps(1.0f);
  const __m256i mask = _mm256_set1_epi32(kTexSize - 1), byte = _mm256_set1_epi32(0xFF);
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const int* tex = reinterpret_cast<const int*>(g.tex);
  const int* lut = reinterpret_cast<const int*>(g.lut.data());
  for (int u = ua; u < ub; u += 8) {
    const __m256 uf = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(u)), lane);
    const __m256 dz = _mm256_add_ps(dz0, _mm256_mul_ps(uf, dz1));
    const __m256 inv = _mm256_div_ps(one, dz);
    const __m256 tu =
        _mm256_add_ps(ku, _mm256_mul_ps(_mm256_add_ps(nu0, _mm256_mul_ps(uf, nu1)), inv));
    const __m256 tv =
        _mm256_add_ps(kv, _mm256_mul_ps(_mm256_add_ps(nv0, _mm256_mul_ps(uf, nv1)), inv));
    const __m256i iu = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_floor_ps(tu)), mask);
    const __m256i iv = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_floor_ps(tv)), mask);
    const __m256i idx = _mm256_or_si256(_mm256_slli_epi32(iv, 9), iu);  // kTexSize = 512
    const __m256i t = _mm256_and_si256(_mm256_i32gather_epi32(tex, idx, 1), byte);
    const __m256i col = _mm256_i32gather_epi32(lut, t, 4);
    int* at = reinterpret_cast<int*>(row + u);
    if (u + 8 <= ub) {
      __m256i* p = reinterpret_cast<__m256i*>(at);
      _mm256_storeu_si256(p, blend_empty_avx2(_mm256_loadu_si256(p), col));
    } else {
      const __m256i keep = _mm256_cmpgt_epi32(_mm256_set1_epi32(ub - u), lanes);
      _mm256_maskstore_epi32(at, keep, blend_empty_avx2(_mm256_maskload_epi32(at, keep), col));
    }
  }
}
static_assert(kTexSize == 512, "ground_segment_avx2 packs the texel index as (iv << 9) | iu");

// dst[j] += lround(k z[j]), clamped to 0..255. lround(k q) over the 256 int8
// values q is computed as sign(q) ((|q| mul + 2^15) >> 16) with an integer
// `mul` checked against lround for every q, so the pixels are those of the
// table lookup, in a loop the compiler vectorises (the lookup loop cost
// ~0.5 ms a frame). Falls back to the lookup if no `mul` reproduces the table.
void add_noise(const std::int8_t* z, double k, std::uint8_t* dst, std::size_t count) {
  std::int32_t table[256];
  for (int q = -128; q < 128; ++q) table[q + 128] = static_cast<std::int32_t>(std::lround(k * q));
  const double guess = std::round(k * 65536.0);
  std::int64_t mul = -1;
  for (const double cand : {guess, guess - 1.0, guess + 1.0}) {
    if (cand < 0.0 || cand > 8.0e6) continue;  // |q| mul + 2^15 must fit in 31 bits
    const std::int64_t c = static_cast<std::int64_t>(cand);
    bool same = true;
    for (int q = -128; q < 128 && same; ++q) {
      const std::int64_t aq = q < 0 ? -q : q, r = (aq * c + 32768) >> 16;
      same = (q < 0 ? -r : r) == table[q + 128];
    }
    if (same) {
      mul = c;
      break;
    }
  }
  if (mul < 0) {
    for (std::size_t j = 0; j < count; ++j) {
      const int v = dst[j] + table[z[j] + 128];
      dst[j] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
    }
    return;
  }
  const std::int32_t m32 = static_cast<std::int32_t>(mul);
  for (std::size_t j = 0; j < count; ++j) {
    const std::int32_t q = z[j];
    const std::int32_t aq = q < 0 ? -q : q;
    const std::int32_t r = (aq * m32 + 32768) >> 16;
    const std::int32_t v = dst[j] + (q < 0 ? -r : r);
    dst[j] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  }
}

void set_mat4(GLint loc, const Eigen::Matrix4d& m) {
  const Eigen::Matrix4f f = m.cast<float>();  // column-major, as GL wants
  glUniformMatrix4fv(loc, 1, GL_FALSE, f.data());
}

}  // namespace

autonomy::CameraImage NullRenderer::render(const Scene&, const tracks::Pose2&, double stamp_s) {
  autonomy::CameraImage img;
  img.stamp_s = stamp_s;
  return img;
}

bool NullRenderer::render_ids(const Scene&, const tracks::Pose2&, IdImage& out) {
  out = IdImage{};
  return false;
}

struct OsMesaRenderer::Impl {
  OSMesaContext ctx = nullptr;
  int cw = 0, ch = 0;                // canvas (the pinhole render)
  double ccx = 0.0, ccy = 0.0;       // canvas principal point
  std::vector<std::uint8_t> canvas;  // RGBA, top row first
  std::vector<std::int8_t> noise;    // kNoiseScale N(0, 1), kNoiseOffsets + w h 3 entries
  std::vector<std::int8_t> scaled;   // lround(scaled_k noise), for runs at one sigma
  double scaled_k = -1.0, last_k = -1.0;
  cv::Mat map1, map2;  // distortion warp (empty: none), fixed point for the colour pass
  cv::Mat mapx, mapy;  // the same as floats: nearest for the id pass rounds with
                       // them (with fixed-point maps OpenCV's nearest floors)
  cv::Mat warped;      // RGBA after the warp
  GLuint cone_prog = 0, ground_prog = 0, sky_prog = 0, id_prog = 0;
  GLuint vbo = 0, tex = 0;
  std::uint64_t cone_hash = 0;
  bool have_cones = false;
  std::size_t triangles_near = 0;  // of all cones' near meshes
  std::size_t drawn = 0;           // triangles in the last frame's draw ranges
  // Per cone: first index, index count (near meshes, then far meshes),
  // bounding sphere (world).
  std::vector<GLsizei> first, count;
  std::vector<Eigen::Vector4d> spheres;
  std::vector<std::uint32_t> indices;         // the buffer's indices
  std::vector<std::uint32_t> vfirst, vcount;  // per mesh (as first/count): its vertex range
  std::vector<float> vpos;                    // vertex positions (world), xyz
  std::vector<float> vuv;                     // this frame: canvas pixel (u, v), u NaN if near
  std::vector<std::uint32_t> vuv_frame;       // the cull() call that last set vuv[2k..2k+1]
  std::uint32_t frame_no = 0;
  bool pixel_cull = true;
  BackgroundFill background = BackgroundFill::Cpu;
  std::vector<std::uint8_t> tex_cpu;   // the ground texture, kTexSize^2 and 3 spare bytes
  std::vector<std::uint8_t> sky_rows;  // this frame: rows with pixels for the sky
  std::vector<float> faces;            // per triangle: centroid xyz, unit normal xyz (world)
  // The frame's triangles: the cones in view less their surely back-facing
  // triangles; in frame_ibo.
  std::vector<std::uint32_t> frame_idx;
  GLuint frame_ibo = 0;

  void make_current() {
    if (!OSMesaMakeCurrent(ctx, canvas.data(), GL_UNSIGNED_BYTE, cw, ch))
      throw std::runtime_error("OsMesaRenderer: OSMesaMakeCurrent failed");
  }
  // Uploads the buffers if the cone list changed; far meshes too if `far`.
  void bind_cones(const Scene& scene, bool far);
  void cull(const CameraModel& cam, const Eigen::Isometry3d& w2c, const Eigen::Vector3d& cam_pos);
  void draw_cones(bool ids);
  void draw_ground(const Eigen::Vector3d& cam_pos);
  void to_rgba(bool ids);  // canvas -> (warped) image; sets src
  const std::uint8_t* src = nullptr;
};

OsMesaRenderer::OsMesaRenderer(const CameraConfig& cfg) : camera_(cfg), impl_(new Impl) {
  // One rasteriser thread: deterministic and, per DEPENDENCIES.md, faster
  // here than llvmpipe's default thread pool.
  setenv("LP_NUM_THREADS", "0", 0);
  // Likewise OpenCV (the distortion remap, the id pass): its worker pool only
  // contends with the lockstep loop for the cores (whole stack: 10.6 s -> 7.8 s
  // wall for the default scenario on 2 cores).
  cv::setNumThreads(1);
  Impl& m = *impl_;
  const int w = camera_.width(), h = camera_.height();
  m.cw = w;
  m.ch = h;
  m.ccx = camera_.cx();
  m.ccy = camera_.cy();
  if (camera_.has_distortion()) {
    // The pinhole canvas must hold every undistorted ray of the image: take
    // the bounding box of the undistorted border (plus a margin).
    double umin = 1e30, umax = -1e30, vmin = 1e30, vmax = -1e30;
    auto take = [&](double u, double v) {
      const Eigen::Vector2d xn = camera_.undistort(
          Eigen::Vector2d((u - camera_.cx()) / camera_.fx(), (v - camera_.cy()) / camera_.fy()));
      const double pu = camera_.fx() * xn.x(), pv = camera_.fy() * xn.y();
      umin = std::min(umin, pu), umax = std::max(umax, pu);
      vmin = std::min(vmin, pv), vmax = std::max(vmax, pv);
    };
    for (int u = 0; u <= w; ++u) take(u - 0.5, -0.5), take(u - 0.5, h - 0.5);
    for (int v = 0; v <= h; ++v) take(-0.5, v - 0.5), take(w - 0.5, v - 0.5);
    if (!(umax - umin < 3.0 * w && vmax - vmin < 3.0 * h))
      throw std::invalid_argument(
          "CameraConfig: distortion too strong for the renderer's warp (the undistorted image "
          "would be over 3x the frame)");
    m.ccx = std::ceil(-umin) + 2.0;
    m.ccy = std::ceil(-vmin) + 2.0;
    m.cw = static_cast<int>(std::ceil(m.ccx + umax)) + 3;
    m.ch = static_cast<int>(std::ceil(m.ccy + vmax)) + 3;
    cv::Mat mx(h, w, CV_32FC1), my(h, w, CV_32FC1);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector2d xn = camera_.undistort(
            Eigen::Vector2d((u - camera_.cx()) / camera_.fx(), (v - camera_.cy()) / camera_.fy()));
        mx.at<float>(v, u) = static_cast<float>(camera_.fx() * xn.x() + m.ccx);
        my.at<float>(v, u) = static_cast<float>(camera_.fy() * xn.y() + m.ccy);
      }
    cv::convertMaps(mx, my, m.map1, m.map2, CV_16SC2);
    m.mapx = mx;
    m.mapy = my;
  }
  m.canvas.assign(static_cast<std::size_t>(m.cw) * m.ch * 4, 0);
  {
    Rng rng(kNoiseSeed);
    m.noise.resize(kNoiseOffsets + static_cast<std::size_t>(w) * h * 3);
    for (std::int8_t& v : m.noise)
      v = static_cast<std::int8_t>(
          std::lround(std::clamp(kNoiseScale * rng.normal(), -127.0, 127.0)));
  }
  const int attribs[] = {
      OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE, 0};
  m.ctx = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!m.ctx) throw std::runtime_error("OsMesaRenderer: cannot create an OSMesa context");
  m.make_current();
  OSMesaPixelStore(OSMESA_Y_UP, 0);  // row 0 of the buffer = top of the image
  m.cone_prog = program(kConeVs, kConeFs);
  m.ground_prog = program(kGroundVs, kGroundFs);
  m.sky_prog = program(kSkyVs, kSkyFs);
  m.id_prog = program(kIdVs, kIdFs);
  glGenBuffers(1, &m.vbo);
  glGenBuffers(1, &m.frame_ibo);
  glGenTextures(1, &m.tex);
  const std::vector<std::uint8_t> tex = ground_texture();
  m.tex_cpu = tex;
  m.tex_cpu.resize(tex.size() + 3, 0);
  glBindTexture(GL_TEXTURE_2D, m.tex);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, kTexSize, kTexSize, 0, GL_RED, GL_UNSIGNED_BYTE,
               tex.data());
  // Nearest texel, no mipmaps: on llvmpipe the textured ground cost 1.3 ms
  // trilinear, 1.2 ms bilinear, 0.6 ms nearest per frame (measured); the far
  // ground's aliasing looks like the grain it is.
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  glViewport(0, 0, m.cw, m.ch);
  glDisable(GL_DITHER);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glDepthFunc(GL_LEQUAL);
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("OsMesaRenderer: GL setup failed");
}

OsMesaRenderer::~OsMesaRenderer() {
  if (impl_ && impl_->ctx) OSMesaDestroyContext(impl_->ctx);
}

std::size_t OsMesaRenderer::cone_triangles() const { return impl_->triangles_near; }
std::size_t OsMesaRenderer::drawn_cone_triangles() const { return impl_->drawn; }
void OsMesaRenderer::set_pixel_cull(bool on) { impl_->pixel_cull = on; }
void OsMesaRenderer::set_background_fill(BackgroundFill how) { impl_->background = how; }

namespace {

struct FrameGl {
  Eigen::Isometry3d w2c;
  Eigen::Matrix4d proj;
  Eigen::Matrix4d mvp;
  Eigen::Matrix3d eye_to_world;
  Eigen::Vector3d cam_pos;
};

FrameGl frame_matrices(const CameraModel& cam, const tracks::Pose2& car, int cw, int ch, double ccx,
                       double ccy) {
  FrameGl f;
  f.w2c = cam.world_to_camera(car);
  Eigen::Matrix4d optical_to_eye = Eigen::Matrix4d::Identity();
  optical_to_eye(1, 1) = -1.0;
  optical_to_eye(2, 2) = -1.0;
  f.proj = cam.gl_projection(cw, ch, ccx, ccy);
  f.mvp = f.proj * optical_to_eye * f.w2c.matrix();
  f.eye_to_world = f.w2c.linear().transpose() * optical_to_eye.topLeftCorner<3, 3>();
  f.cam_pos = f.w2c.inverse().translation();
  return f;
}

void uniform3(GLuint prog, const char* name, const Eigen::Vector3d& v) {
  glUniform3f(glGetUniformLocation(prog, name), static_cast<float>(v.x()),
              static_cast<float>(v.y()), static_cast<float>(v.z()));
}

// The ground program's uniforms: the texture turned (cos, sin), shifted,
// scaled; its colour and contrast.
struct GroundLook {
  float c = 1.0f, s = 0.0f, off_u = 0.0f, off_v = 0.0f, scale = 1.0f, contrast = 0.0f;
  Eigen::Vector3d lit = Eigen::Vector3d::Zero();
};

// GroundParams of a frame on the cw x ch canvas (its texels still to set).
GroundParams ground_params(const FrameGl& f, int cw, int ch, double zn, double zf,
                           const GroundLook& look) {
  GroundParams g;
  g.cam = f.cam_pos;
  const double px = 2.0 / cw, py = 2.0 / ch;  // NDC per canvas pixel
  auto ray = [&](double x, double y) {        // world ray through the NDC point (x, y)
    return Eigen::Vector3d(f.eye_to_world * Eigen::Vector3d((x + f.proj(0, 2)) / f.proj(0, 0),
                                                            (y + f.proj(1, 2)) / f.proj(1, 1),
                                                            -1.0));
  };
  g.d0 = ray(-1.0 + 0.5 * px, 1.0 - 0.5 * py);
  g.du = ray(-1.0 + 1.5 * px, 1.0 - 0.5 * py) - g.d0;
  g.dv = ray(-1.0 + 0.5 * px, 1.0 - 1.5 * py) - g.d0;
  g.gx = std::round(f.cam_pos.x());
  g.gy = std::round(f.cam_pos.y());
  g.sky_depth = eye_depth_at_ndc(zn, zf, kSkyNdc);
  // (tu, tv) = kTexSize (scale R (x, y) + off), R = [c -s; s c].
  const double sc = kTexSize * static_cast<double>(look.scale);
  const double c = look.c, sn = look.s;
  g.mu[0] = sc * c, g.mu[1] = -sc * sn;
  g.mv[0] = sc * sn, g.mv[1] = sc * c;
  auto wrap_tex = [](double t) { return t - kTexSize * std::floor(t / kTexSize); };
  g.ku = wrap_tex(g.mu[0] * g.cam.x() + g.mu[1] * g.cam.y() + kTexSize * double{look.off_u});
  g.kv = wrap_tex(g.mv[0] * g.cam.x() + g.mv[1] * g.cam.y() + kTexSize * double{look.off_v});
  const float litf[3] = {static_cast<float>(look.lit.x()), static_cast<float>(look.lit.y()),
                         static_cast<float>(look.lit.z())};
  for (int t = 0; t < 256; ++t) {
    const float k = 1.0f + look.contrast * (2.0f * (static_cast<float>(t) / 255.0f) - 1.0f);
    std::uint32_t px32 = 0xFF000000u;
    for (int ch3 = 0; ch3 < 3; ++ch3) {
      const float v = std::clamp(litf[ch3] * k, 0.0f, 1.0f);
      px32 |= static_cast<std::uint32_t>(v * 255.0f + 0.5f) << (8 * ch3);
    }
    g.lut[static_cast<std::size_t>(t)] = px32;
  }
  return g;
}

}  // namespace

void OsMesaRenderer::Impl::bind_cones(const Scene& scene, bool far) {
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  const std::uint64_t h = hash_cones(scene.cones);
  if (have_cones && h == cone_hash) return;
  std::vector<MeshVertex> verts;
  std::vector<std::uint32_t> idx;
  verts.reserve(scene.cones.size() * (far ? 210 : 140));
  idx.reserve(scene.cones.size() * (far ? 630 : 420));
  first.clear();
  count.clear();
  spheres.clear();
  vfirst.clear();
  vcount.clear();
  // Near meshes of all cones, then (with `far`) the far meshes: cone i's
  // far mesh is range n + i.
  const std::size_t nc = scene.cones.size();
  for (const int segments : {kConeSegments, far ? kConeSegmentsFar : 0})
    for (std::size_t i = 0; i < nc && segments > 0; ++i) {
      const std::size_t v0 = verts.size(), i0 = idx.size();
      append_cone_mesh(scene.cones[i], static_cast<std::uint32_t>(i + 1), verts, idx, segments);
      first.push_back(static_cast<GLsizei>(i0));
      count.push_back(static_cast<GLsizei>(idx.size() - i0));
      vfirst.push_back(static_cast<std::uint32_t>(v0));
      vcount.push_back(static_cast<std::uint32_t>(verts.size() - v0));
      if (segments != kConeSegments) continue;
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
      for (std::size_t k = v0; k < verts.size(); ++k) {
        const Eigen::Vector3d p(verts[k].p[0], verts[k].p[1], verts[k].p[2]);
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      const Eigen::Vector3d c = 0.5 * (lo + hi);
      spheres.emplace_back(c.x(), c.y(), c.z(), 0.5 * (hi - lo).norm() + 1e-3);
    }
  triangles_near = 0;
  for (std::size_t i = 0; i < nc; ++i) triangles_near += static_cast<std::size_t>(count[i]) / 3;
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(verts.size() * sizeof(MeshVertex)),
               verts.data(), GL_STATIC_DRAW);
  vpos.resize(verts.size() * 3);
  for (std::size_t k = 0; k < verts.size(); ++k) std::copy_n(verts[k].p, 3, &vpos[3 * k]);
  vuv.assign(verts.size() * 2, 0.0f);
  vuv_frame.assign(verts.size(), 0);
  frame_no = 0;
  faces.resize(idx.size() * 2);
  for (std::size_t t = 0; t < idx.size() / 3; ++t) {
    const float* a = verts[idx[3 * t]].p;
    const float* b = verts[idx[3 * t + 1]].p;
    const float* c = verts[idx[3 * t + 2]].p;
    const Eigen::Vector3d pa(a[0], a[1], a[2]), pb(b[0], b[1], b[2]), pc(c[0], c[1], c[2]);
    const Eigen::Vector3d nrm = (pb - pa).cross(pc - pa);
    const double len = nrm.norm();
    const Eigen::Vector3d n = len > 0.0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d cen = (pa + pb + pc) / 3.0;
    for (int k = 0; k < 3; ++k) {
      faces[6 * t + k] = static_cast<float>(cen[k]);
      faces[6 * t + 3 + k] = static_cast<float>(n[k]);
    }
  }
  indices = std::move(idx);
  cone_hash = h;
  have_cones = true;
}

// Keeps the cones whose bounding sphere meets the view frustum (the canvas's
// four side planes and the near plane), each at its level of detail, and of
// their triangles those that might face the camera: a triangle is left out
// only if the camera lies clearly behind its plane (GL would cull it; the
// margin keeps triangles whose snapped screen winding could differ), so the
// pixels are those of drawing every triangle, with ~40 % fewer triangles
// through llvmpipe. Of the rest, those whose projected bounding box holds no
// pixel centre are left out too (pixel_cull): GL samples coverage at pixel
// centres only, so they make no fragment, but each still cost llvmpipe its
// vertex and setup work (on the benchmark's ring half the drawn triangles,
// the far cones' bands; bench_render ~3 % of a frame). Triangles with a
// vertex behind the camera or nearer than 1.01 x the near plane are kept
// (GL clips them; their projection here would mean nothing).
void OsMesaRenderer::Impl::cull(const CameraModel& cam, const Eigen::Isometry3d& w2c,
                                const Eigen::Vector3d& cam_pos) {
  frame_idx.clear();
  if (++frame_no == 0) {  // wrapped: every stamp is stale again
    std::fill(vuv_frame.begin(), vuv_frame.end(), 0u);
    frame_no = 1;
  }
  const double a0 = (-0.5 - ccx) / cam.fx(), a1 = (cw - 0.5 - ccx) / cam.fx();
  const double b0 = (-0.5 - ccy) / cam.fy(), b1 = (ch - 0.5 - ccy) / cam.fy();
  const double na0 = std::sqrt(1.0 + a0 * a0), na1 = std::sqrt(1.0 + a1 * a1);
  const double nb0 = std::sqrt(1.0 + b0 * b0), nb1 = std::sqrt(1.0 + b1 * b1);
  const double near = cam.config().near_m, far = cam.config().far_m;
  // Far mesh where the sphere's diameter spans under lod_px pixels: depth >
  // 2 r fx / lod_px.
  const double lod_k = cam.config().lod_px > 0.0 ? 2.0 * cam.fx() / cam.config().lod_px : 1e300;
  const float ex = static_cast<float>(cam_pos.x()), ey = static_cast<float>(cam_pos.y()),
              ez = static_cast<float>(cam_pos.z());
  const double fx = cam.fx(), fy = cam.fy(), zmin = 1.01 * near;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Canvas pixel centres are at whole (u, v) in 0..cw-1 x 0..ch-1. False only
  // if the triangle surely misses them all (a NaN vertex: kept).
  const auto covers_pixel_centre = [u_hi = static_cast<float>(cw) - 0.5f,
                                    v_hi = static_cast<float>(ch) - 0.5f](
                                       const float* a, const float* b, const float* c) {
    if (std::isnan(a[0]) || std::isnan(b[0]) || std::isnan(c[0])) return true;
    const float u0 = std::max(std::min({a[0], b[0], c[0]}) - kPixelCullMarginPx, -0.5f);
    const float u1 = std::min(std::max({a[0], b[0], c[0]}) + kPixelCullMarginPx, u_hi);
    const float v0 = std::max(std::min({a[1], b[1], c[1]}) - kPixelCullMarginPx, -0.5f);
    const float v1 = std::min(std::max({a[1], b[1], c[1]}) + kPixelCullMarginPx, v_hi);
    return ceil_int(u0) <= floor_int(u1) && ceil_int(v0) <= floor_int(v1);
  };
  const std::size_t nc = spheres.size();
  drawn = 0;
  for (std::size_t cone = 0; cone < nc; ++cone) {
    const Eigen::Vector3d p = w2c * spheres[cone].head<3>();
    const double r = spheres[cone].w();
    const bool in = p.z() > near - r && p.z() < far + r && (a0 * p.z() - p.x()) / na0 <= r &&
                    (p.x() - a1 * p.z()) / na1 <= r && (b0 * p.z() - p.y()) / nb0 <= r &&
                    (p.y() - b1 * p.z()) / nb1 <= r;
    if (!in) continue;
    const std::size_t i = p.z() > lod_k * r ? nc + cone : cone;
    const std::size_t t0 = static_cast<std::size_t>(first[i]) / 3;
    const std::size_t t1 = t0 + static_cast<std::size_t>(count[i]) / 3;
    // A vertex's pixel, worked out the first time a face that is not culled
    // as facing away uses it (about half of a cone's vertices are on faces
    // turned away): the same numbers as for every vertex up front.
    const auto uv = [&](std::uint32_t k) -> const float* {
      if (vuv_frame[k] != frame_no) {
        vuv_frame[k] = frame_no;
        const Eigen::Vector3d q =
            w2c * Eigen::Vector3d(vpos[3 * k], vpos[3 * k + 1], vpos[3 * k + 2]);
        const bool ok = q.z() > zmin;
        vuv[2 * k] = ok ? static_cast<float>(fx * q.x() / q.z() + ccx) : nan;
        vuv[2 * k + 1] = ok ? static_cast<float>(fy * q.y() / q.z() + ccy) : nan;
      }
      return &vuv[2 * k];
    };
    for (std::size_t t = t0; t < t1; ++t) {
      const float* fc = &faces[6 * t];
      const float dx = ex - fc[0], dy = ey - fc[1], dz = ez - fc[2];
      const float along = dx * fc[3] + dy * fc[4] + dz * fc[5];
      if (along < 0.0f && along * along > kBackFaceSin2 * (dx * dx + dy * dy + dz * dz)) continue;
      const std::uint32_t* tri = &indices[3 * t];
      if (pixel_cull && !covers_pixel_centre(uv(tri[0]), uv(tri[1]), uv(tri[2]))) continue;
      frame_idx.insert(frame_idx.end(), tri, tri + 3);
    }
  }
  drawn = frame_idx.size() / 3;
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, frame_ibo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(frame_idx.size() * sizeof(std::uint32_t)), frame_idx.data(),
               GL_STREAM_DRAW);
}

// The frame's cone triangles (cull() bound the buffers): shaded, or in id colours.
void OsMesaRenderer::Impl::draw_cones(bool ids) {
  if (frame_idx.empty()) return;
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  if (!ids) glEnableClientState(GL_NORMAL_ARRAY);
  glVertexPointer(3, GL_FLOAT, sizeof(MeshVertex),
                  reinterpret_cast<const void*>(offsetof(MeshVertex, p)));
  if (!ids)
    glNormalPointer(GL_FLOAT, sizeof(MeshVertex),
                    reinterpret_cast<const void*>(offsetof(MeshVertex, n)));
  glColorPointer(4, GL_UNSIGNED_BYTE, sizeof(MeshVertex),
                 ids ? reinterpret_cast<const void*>(offsetof(MeshVertex, id))
                     : reinterpret_cast<const void*>(offsetof(MeshVertex, c)));
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(frame_idx.size()), GL_UNSIGNED_INT, nullptr);
  if (!ids) glDisableClientState(GL_NORMAL_ARRAY);
  glDisableClientState(GL_COLOR_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
}

void OsMesaRenderer::Impl::draw_ground(const Eigen::Vector3d& cam_pos) {
  // Centred on whole metres so the texture does not swim with the car.
  const float gx = static_cast<float>(std::round(cam_pos.x()));
  const float gy = static_cast<float>(std::round(cam_pos.y()));
  const float g = static_cast<float>(kGroundHalfM);
  glBegin(GL_TRIANGLE_STRIP);
  glVertex3f(gx - g, gy - g, 0.0f);
  glVertex3f(gx + g, gy - g, 0.0f);
  glVertex3f(gx - g, gy + g, 0.0f);
  glVertex3f(gx + g, gy + g, 0.0f);
  glEnd();
}

void OsMesaRenderer::Impl::to_rgba(bool ids) {
  src = canvas.data();
  if (map1.empty()) return;
  const cv::Mat c(ch, cw, CV_8UC4, canvas.data());
  if (ids)
    cv::remap(c, warped, mapx, mapy, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
              cv::Scalar(0, 0, 0, 0));
  else
    cv::remap(c, warped, map1, map2, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  src = warped.data;
}

autonomy::CameraImage OsMesaRenderer::render(const Scene& scene, const tracks::Pose2& car,
                                             double stamp_s) {
  validate(scene.look);
  Impl& m = *impl_;
  m.make_current();
  const Appearance& a = scene.look;
  const FrameGl f = frame_matrices(camera_, car, m.cw, m.ch, m.ccx, m.ccy);
  const double light = a.exposure * camera_.config().gain;
  const Eigen::Vector3d sun_dir(std::cos(a.sun_elevation_rad) * std::cos(a.sun_azimuth_rad),
                                std::cos(a.sun_elevation_rad) * std::sin(a.sun_azimuth_rad),
                                std::sin(a.sun_elevation_rad));
  const Eigen::Vector3d sun =
      Eigen::Vector3d(a.sun_rgb[0], a.sun_rgb[1], a.sun_rgb[2]) * (a.sun_intensity * light);
  const Eigen::Vector3d amb = Eigen::Vector3d::Constant(a.ambient * light);
  auto rgb = [](const Rgb& c, double k) { return Eigen::Vector3d(c[0] * k, c[1] * k, c[2] * k); };

  // The sky's parameters (the sky program's uniforms).
  SkyParams sky{};
  sky.ray[0] = static_cast<float>(f.proj(0, 2));
  sky.ray[1] = static_cast<float>(1.0 / f.proj(0, 0));
  sky.ray[2] = static_cast<float>(f.proj(1, 2));
  sky.ray[3] = static_cast<float>(1.0 / f.proj(1, 1));
  {
    const Eigen::Matrix3f e2w = f.eye_to_world.cast<float>();
    std::copy(e2w.data(), e2w.data() + 9, sky.e2w);
    auto put = [](float* dst, const Eigen::Vector3d& v) {
      for (int k = 0; k < 3; ++k) dst[k] = static_cast<float>(v[k]);
    };
    put(sky.horizon, rgb(a.sky_horizon_rgb, light));
    put(sky.zenith, rgb(a.sky_zenith_rgb, light));
    put(sky.sun_dir, sun_dir);
    put(sky.glow, rgb(a.sun_rgb, 0.3 * a.sun_intensity * light));
  }
  // The ground's (the ground program's uniforms): the texture turned and
  // shifted by the appearance's seed (rotation first, then the u and v
  // offsets, one statement each: as two arguments of one call their order
  // was the compiler's), scaled, and lit by the ambient light and the sun.
  GroundLook look;
  {
    Rng place(a.ground_seed);
    const double rot = place.uniform(-kPi, kPi);
    look.off_u = static_cast<float>(place.uniform());
    look.off_v = static_cast<float>(place.uniform());
    look.c = static_cast<float>(std::cos(rot));
    look.s = static_cast<float>(std::sin(rot));
    look.scale = static_cast<float>(1.0 / a.ground_texture_m);
    look.lit = rgb(a.ground_rgb, 1.0).cwiseProduct(amb + std::max(0.0, sun_dir.z()) * sun);
    look.contrast = static_cast<float>(a.ground_contrast);
  }
  const bool cpu_background = m.background != BackgroundFill::Gl;

  if (cpu_background) {
    // GL draws what stands on the ground (markers, cones) on an empty
    // canvas (alpha 0); the CPU fills the rest with the ground and the sky
    // after the frame. Cones are clipped at z = 0, which the ground's depth
    // did (parts of fallen cones below it).
    glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LEQUAL);
  } else {
    // Sky: first, at the far plane, without the depth test (it cost a
    // quarter of the sky's time when the sky came last behind it); the depth
    // buffer is cleared to the sky's depth, so what lies beyond it (the far
    // ground at the horizon) stays sky.
    glClearDepth(0.5 * kSkyNdc + 0.5);
    glClear(GL_DEPTH_BUFFER_BIT);
    glClearDepth(1.0);  // the id pass and the CPU background clear to the far plane
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    glUseProgram(m.sky_prog);
    glUniform4f(glGetUniformLocation(m.sky_prog, "u_ray"), sky.ray[0], sky.ray[1], sky.ray[2],
                sky.ray[3]);
    glUniformMatrix3fv(glGetUniformLocation(m.sky_prog, "u_eye_to_world"), 1, GL_FALSE, sky.e2w);
    glUniform3fv(glGetUniformLocation(m.sky_prog, "u_horizon"), 1, sky.horizon);
    glUniform3fv(glGetUniformLocation(m.sky_prog, "u_zenith"), 1, sky.zenith);
    glUniform3fv(glGetUniformLocation(m.sky_prog, "u_sun_dir"), 1, sky.sun_dir);
    glUniform3fv(glGetUniformLocation(m.sky_prog, "u_glow"), 1, sky.glow);
    // The grid's cells whose four corner rays all meet the ground square
    // well inside it and short of the far plane are covered by the ground
    // (the ground under a convex cell is convex), which overwrites every
    // sky fragment there: they are left out (same pixels, the sky was a
    // quarter of the frame's time). The triangles of the other cells are the
    // strip's, vertex order included.
    const Eigen::Matrix4d inv = f.mvp.inverse();
    const double gx = std::round(f.cam_pos.x()), gy = std::round(f.cam_pos.y());
    const double zn = camera_.config().near_m, zf = camera_.config().far_m;
    static_assert(kSkyCullNdc < kSkyNdc);
    const double max_depth = std::min(0.95 * zf, eye_depth_at_ndc(zn, zf, kSkyCullNdc));
    // The ray through the NDC point (x, y) meets the ground well inside its
    // square and short of the sky's depth.
    auto meets_ground = [&](double x, double y) {
      const Eigen::Vector4d pn = inv * Eigen::Vector4d(x, y, -1.0, 1.0);
      const Eigen::Vector4d pf = inv * Eigen::Vector4d(x, y, 1.0, 1.0);
      const Eigen::Vector3d p0 = pn.head<3>() / pn.w(), p1 = pf.head<3>() / pf.w();
      const double dz = p1.z() - p0.z();
      if (!(p0.z() > 0.0 && dz < 0.0)) return false;
      const Eigen::Vector3d g = p0 + (-p0.z() / dz) * (p1 - p0);
      return (f.w2c * g).z() < max_depth && std::abs(g.x() - gx) < kSkyCullHalfM &&
             std::abs(g.y() - gy) < kSkyCullHalfM;
    };
    bool hit[kSkyGy + 1][kSkyGx + 1];
    for (int j = 0; j <= kSkyGy; ++j)
      for (int i = 0; i <= kSkyGx; ++i)
        hit[j][i] = meets_ground(-1.0 + 2.0 * i / kSkyGx, -1.0 + 2.0 * j / kSkyGy);
    glBegin(GL_TRIANGLES);
    for (int j = 0; j < kSkyGy; ++j) {
      const float y0 = -1.0f + 2.0f * j / kSkyGy, y1 = -1.0f + 2.0f * (j + 1) / kSkyGy;
      for (int i = 0; i < kSkyGx; ++i) {
        if (hit[j][i] && hit[j][i + 1] && hit[j + 1][i] && hit[j + 1][i + 1]) continue;
        const float x0 = -1.0f + 2.0f * i / kSkyGx, x1 = -1.0f + 2.0f * (i + 1) / kSkyGx;
        // The strip's triangles 2i and 2i + 1 (counter-clockwise: not culled).
        glVertex2f(x0, y1);
        glVertex2f(x0, y0);
        glVertex2f(x1, y1);
        glVertex2f(x1, y1);
        glVertex2f(x0, y0);
        glVertex2f(x1, y0);
      }
    }
    glEnd();
    // Ground and sky cover every pixel: colour needs no clearing. The ground
    // shows where it is strictly nearer than the sky.
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    glUseProgram(m.ground_prog);
    const float r[4] = {look.c, look.s, -look.s, look.c};  // column-major
    glUniformMatrix2fv(glGetUniformLocation(m.ground_prog, "u_tex_rot"), 1, GL_FALSE, r);
    glUniform2f(glGetUniformLocation(m.ground_prog, "u_tex_off"), look.off_u, look.off_v);
    glUniform1f(glGetUniformLocation(m.ground_prog, "u_tex_scale"), look.scale);
    uniform3(m.ground_prog, "u_lit", look.lit);
    glUniform1f(glGetUniformLocation(m.ground_prog, "u_contrast"), look.contrast);
    glUniform1i(glGetUniformLocation(m.ground_prog, "u_tex"), 0);
    set_mat4(glGetUniformLocation(m.ground_prog, "u_mvp"), f.mvp);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, m.tex);
    m.draw_ground(f.cam_pos);
    glDepthFunc(GL_LEQUAL);
  }

  // The lit program (markers and cones): the view and the sun.
  auto use_lit = [&] {
    glUseProgram(m.cone_prog);
    set_mat4(glGetUniformLocation(m.cone_prog, "u_mvp"), f.mvp);
    uniform3(m.cone_prog, "u_sun_dir", sun_dir);
    uniform3(m.cone_prog, "u_sun", sun);
    uniform3(m.cone_prog, "u_amb", amb);
  };

  // Ground markers: on the ground plane, pulled towards the camera in depth
  // (polygon offset) so they win over the coplanar ground but not over cones.
  if (!scene.markers.empty()) {
    use_lit();
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(-1.0f, -4.0f);
    glBegin(GL_TRIANGLES);
    glNormal3f(0.0f, 0.0f, 1.0f);
    for (const GroundMarker& g : scene.markers) {
      glColor3f(g.rgb[0], g.rgb[1], g.rgb[2]);
      const auto c = marker_corners(g);
      for (const int i : {0, 1, 2, 0, 2, 3})
        glVertex3f(static_cast<float>(c[static_cast<std::size_t>(i)][0]),
                   static_cast<float>(c[static_cast<std::size_t>(i)][1]), 0.0f);
    }
    glEnd();
    glDisable(GL_POLYGON_OFFSET_FILL);
  }

  // Cones.
  m.bind_cones(scene, camera_.config().lod_px > 0.0);
  m.cull(camera_, f.w2c, f.cam_pos);
  if (!m.frame_idx.empty()) {
    use_lit();
    if (cpu_background) glEnable(GL_CLIP_DISTANCE0);  // kConeVs: world z >= 0
    m.draw_cones(false);
    glDisable(GL_CLIP_DISTANCE0);
  }
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);

  glUseProgram(0);
  glFinish();
  if (cpu_background) {
    // The ground, then the sky where neither it nor GL drew (GroundParams).
    // Under callgrind llvmpipe had spent ~9 M of a frame's ~22 M
    // instructions on the textured ground.
    GroundParams g =
        ground_params(f, m.cw, m.ch, camera_.config().near_m, camera_.config().far_m, look);
    g.tex = m.tex_cpu.data();
    static const bool avx2 = __builtin_cpu_supports("avx2");
    const bool use_avx2 = avx2 && m.background == BackgroundFill::Cpu;
    std::vector<std::uint8_t>& need = m.sky_rows;  // rows the ground leaves pixels of
    need.assign(static_cast<std::size_t>(m.ch), 1);
    for (int v = 0; v < m.ch; ++v) {
      int ua = 0, ub = 0;
      ground_span(g, m.cw, v, ua, ub);
      if (ua >= ub) continue;
      std::uint32_t* row =
          reinterpret_cast<std::uint32_t*>(m.canvas.data()) + static_cast<std::size_t>(v) * m.cw;
      const GroundRow k = ground_row(g, v);
      if (use_avx2)
        ground_segment_avx2(g, k, ua, ub, row);
      else
        ground_segment(g, k, ua, ub, row);
      need[static_cast<std::size_t>(v)] = !(ua == 0 && ub == m.cw);
    }
    fill_sky(sky, m.cw, m.ch, need, use_avx2, m.canvas.data());
  }

  m.to_rgba(false);
  const int w = camera_.width(), h = camera_.height();
  autonomy::CameraImage img;
  img.stamp_s = stamp_s;
  img.width = w;
  img.height = h;
  img.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  const double sigma = std::hypot(camera_.config().noise_sigma_dn, a.noise_sigma_dn);
  const std::size_t n = static_cast<std::size_t>(w) * h;
  rgba_to_rgb(m.src, n, img.rgb.data());
  if (sigma > 0.0) {
    // The frame's noise: the renderer's table of N(0, 1) draws, read from an
    // offset the noise seed and the stamp pick.
    const std::size_t off =
        static_cast<std::size_t>(mix64(a.noise_seed ^ mix64(bits(stamp_s))) % kNoiseOffsets);
    const double k = sigma / kNoiseScale;
    std::uint8_t* dst = img.rgb.data();
    if (k != m.scaled_k && k == m.last_k && k * 128.0 < 127.0) {
      // The same sigma twice in a row (a run, not a dataset's varied
      // frames): scale the whole table once, later frames only add it.
      m.scaled.resize(m.noise.size());
      for (std::size_t j = 0; j < m.noise.size(); ++j)
        m.scaled[j] = static_cast<std::int8_t>(std::lround(k * m.noise[j]));
      m.scaled_k = k;
    }
    m.last_k = k;
    if (k == m.scaled_k) {
      const std::int8_t* z = m.scaled.data() + off;
      for (std::size_t j = 0; j < 3 * n; ++j) {
        const int v = dst[j] + z[j];
        dst[j] = static_cast<std::uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
      }
    } else {
      add_noise(m.noise.data() + off, k, dst, 3 * n);
    }
  }
  return img;
}

bool OsMesaRenderer::render_ids(const Scene& scene, const tracks::Pose2& car, IdImage& out) {
  if (scene.cones.size() >= (1u << 24) - 1)
    throw std::invalid_argument("OsMesaRenderer: too many cones for the id pass");
  Impl& m = *impl_;
  m.make_current();
  const FrameGl f = frame_matrices(camera_, car, m.cw, m.ch, m.ccx, m.ccy);
  glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glUseProgram(m.id_prog);
  set_mat4(glGetUniformLocation(m.id_prog, "u_mvp"), f.mvp);
  // The ground, id 0, to hide what lies below it (parts of fallen cones).
  glColor4ub(0, 0, 0, 0);
  m.draw_ground(f.cam_pos);
  m.bind_cones(scene, camera_.config().lod_px > 0.0);
  m.cull(camera_, f.w2c, f.cam_pos);
  m.draw_cones(true);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, 0);
  glUseProgram(0);
  glFinish();

  m.to_rgba(true);
  const int w = camera_.width(), h = camera_.height();
  out.width = w;
  out.height = h;
  out.id.resize(static_cast<std::size_t>(w) * h);
  const std::uint8_t* src = m.src;
  for (std::size_t i = 0; i < out.id.size(); ++i)
    out.id[i] = static_cast<std::uint32_t>(src[4 * i]) |
                (static_cast<std::uint32_t>(src[4 * i + 1]) << 8) |
                (static_cast<std::uint32_t>(src[4 * i + 2]) << 16);
  return true;
}

std::unique_ptr<Renderer> make_renderer(const std::string& kind, const CameraConfig& cfg) {
  if (kind == "osmesa") return std::make_unique<OsMesaRenderer>(cfg);
  if (kind == "null") return std::make_unique<NullRenderer>(cfg);
  throw std::invalid_argument("renderer: unknown kind '" + kind + "' (osmesa or null)");
}

}  // namespace shark::render
