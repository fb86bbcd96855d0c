#include "kernels/winograd.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace cnnsvo::kernels {

namespace {

// The transforms as the shaders write them, term by term, so twin and shader round alike.

// B^T d B of a 4x4 patch d (row-major).
void inputTile(const float d[16], float v[16]) {
  float t[16];  // B^T d
  for (int c = 0; c < 4; ++c) {
    t[0 + c] = d[0 + c] - d[8 + c];
    t[4 + c] = d[4 + c] + d[8 + c];
    t[8 + c] = d[8 + c] - d[4 + c];
    t[12 + c] = d[4 + c] - d[12 + c];
  }
  for (int r = 0; r < 4; ++r) {
    const float* row = t + 4 * r;
    v[4 * r + 0] = row[0] - row[2];
    v[4 * r + 1] = row[1] + row[2];
    v[4 * r + 2] = row[2] - row[1];
    v[4 * r + 3] = row[1] - row[3];
  }
}

// G g G^T of a 3x3 filter g (row-major).
void filterTile(const float g[9], float u[16]) {
  float t[12];  // G g, 4x3
  for (int c = 0; c < 3; ++c) {
    t[0 + c] = g[0 + c];
    t[3 + c] = 0.5f * (g[0 + c] + g[3 + c] + g[6 + c]);
    t[6 + c] = 0.5f * (g[0 + c] - g[3 + c] + g[6 + c]);
    t[9 + c] = g[6 + c];
  }
  for (int r = 0; r < 4; ++r) {
    const float* row = t + 3 * r;
    u[4 * r + 0] = row[0];
    u[4 * r + 1] = 0.5f * (row[0] + row[1] + row[2]);
    u[4 * r + 2] = 0.5f * (row[0] - row[1] + row[2]);
    u[4 * r + 3] = row[2];
  }
}

// A^T m A of a 4x4 tile m: the 2x2 output, row-major.
void outputTile(const float m[16], float y[4]) {
  float t[8];  // A^T m, 2x4
  for (int c = 0; c < 4; ++c) {
    t[0 + c] = m[0 + c] + m[4 + c] + m[8 + c];
    t[4 + c] = m[4 + c] - m[8 + c] - m[12 + c];
  }
  for (int r = 0; r < 2; ++r) {
    const float* row = t + 4 * r;
    y[2 * r + 0] = row[0] + row[1] + row[2];
    y[2 * r + 1] = row[1] - row[2] - row[3];
  }
}

void requireTransformed(const Tensor& t, const char* what) {
  if (t.channels % kWinogradElements != 0 || t.height != 1)
    throw std::invalid_argument(std::string("winograd: ") + what + " is " +
                                shapeString(t.channels, t.height, t.width) +
                                ", expected 16*C x 1 x tiles");
}

}  // namespace

WinogradTiles winogradTiles(int out_h, int out_w) {
  if (out_h < 1 || out_w < 1)
    throw std::invalid_argument("winogradTiles: output " + std::to_string(out_w) + "x" +
                                std::to_string(out_h));
  return {(out_h + kWinogradTile - 1) / kWinogradTile, (out_w + kWinogradTile - 1) / kWinogradTile};
}

std::vector<float> winogradFilterTransform(const ConvWeights& w) {
  w.validate();
  if (w.kernel != 3)
    throw std::invalid_argument("winogradFilterTransform: kernel " + std::to_string(w.kernel) +
                                ", expected 3");
  std::vector<float> U(static_cast<std::size_t>(kWinogradElements) * w.cin * w.cout);
  for (int ci = 0; ci < w.cin; ++ci)
    for (int co = 0; co < w.cout; ++co) {
      float g[9], u[16];
      for (int ky = 0; ky < 3; ++ky)
        for (int kx = 0; kx < 3; ++kx) g[3 * ky + kx] = w.w(ky, kx, ci, co);
      filterTile(g, u);
      for (int e = 0; e < kWinogradElements; ++e)
        U[(static_cast<std::size_t>(e) * w.cin + ci) * w.cout + co] = u[e];
    }
  return U;
}

std::vector<float> packWinogradWeightsBlocked(const ConvWeights& w) {
  const std::vector<float> U = winogradFilterTransform(w);
  std::vector<float> packed;
  ConvWeights one(1, w.cin, w.cout);  // batch e as a 1x1 layer (HWIO with H = W = 1)
  const std::size_t batch = static_cast<std::size_t>(w.cin) * w.cout;
  for (int e = 0; e < kWinogradElements; ++e) {
    std::copy(U.begin() + static_cast<long>(e * batch), U.begin() + static_cast<long>((e + 1) * batch),
              one.hwio.begin());
    const std::vector<float> b = packConvWeightsBlocked(one);
    packed.insert(packed.end(), b.begin(), b.end());
  }
  return packed;
}

Tensor winogradInputTransform(const Tensor& in) {
  const WinogradTiles tiles = winogradTiles(in.height, in.width);
  Tensor V(kWinogradElements * in.channels, 1, tiles.padded());  // padding columns stay 0
  for (int ci = 0; ci < in.channels; ++ci)
    for (int ty = 0; ty < tiles.tiles_y; ++ty)
      for (int tx = 0; tx < tiles.tiles_x; ++tx) {
        float d[16], v[16];
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) {
            const int y = kWinogradTile * ty - 1 + r, x = kWinogradTile * tx - 1 + c;
            const bool inside = y >= 0 && y < in.height && x >= 0 && x < in.width;
            d[4 * r + c] = inside ? in.at(ci, y, x) : 0.0f;
          }
        inputTile(d, v);
        const int t = ty * tiles.tiles_x + tx;
        for (int e = 0; e < kWinogradElements; ++e) V.at(e * in.channels + ci, 0, t) = v[e];
      }
  return V;
}

Tensor winogradBatchedProduct(const Tensor& V, const std::vector<float>& U, int cin, int cout) {
  requireTransformed(V, "V");
  if (V.channels != kWinogradElements * cin ||
      U.size() != static_cast<std::size_t>(kWinogradElements) * cin * cout)
    throw std::invalid_argument("winogradBatchedProduct: V has " + std::to_string(V.channels) +
                                " channels and U " + std::to_string(U.size()) + " values, expected " +
                                std::to_string(kWinogradElements * cin) + " and 16*cin*cout");
  const int T = V.width;
  Tensor M(kWinogradElements * cout, 1, T);
  for (int e = 0; e < kWinogradElements; ++e)
    for (int co = 0; co < cout; ++co) {
      float* m = &M.data[M.index(e * cout + co, 0, 0)];
      for (int ci = 0; ci < cin; ++ci) {
        const float u = U[(static_cast<std::size_t>(e) * cin + ci) * cout + co];
        const float* v = &V.data[V.index(e * cin + ci, 0, 0)];
        for (int t = 0; t < T; ++t) m[t] += u * v[t];
      }
    }
  return M;
}

void winogradOutputTransform(const Tensor& M, const std::vector<float>& bias, Epilogue epilogue,
                             const Tensor* residual, Tensor& out, int out_c_offset) {
  requireTransformed(M, "M");
  const int cout = M.channels / kWinogradElements;
  const WinogradTiles tiles = winogradTiles(out.height, out.width);
  if (M.width != tiles.padded() || static_cast<int>(bias.size()) < cout || out_c_offset < 0 ||
      out.channels < out_c_offset + cout)
    throw std::invalid_argument("winogradOutputTransform: M is " +
                                shapeString(M.channels, M.height, M.width) + ", output " +
                                shapeString(out.channels, out.height, out.width) + " at channel " +
                                std::to_string(out_c_offset));
  if ((epilogue == Epilogue::ResidualElu) != (residual != nullptr))
    throw std::invalid_argument(
        "winogradOutputTransform: a residual is given exactly with the residual+elu epilogue");
  if (residual && (residual->channels != cout || residual->height != out.height ||
                   residual->width != out.width))
    throw std::invalid_argument("winogradOutputTransform: residual is " +
                                shapeString(residual->channels, residual->height, residual->width) +
                                ", expected " + shapeString(cout, out.height, out.width));
  for (int co = 0; co < cout; ++co)
    for (int ty = 0; ty < tiles.tiles_y; ++ty)
      for (int tx = 0; tx < tiles.tiles_x; ++tx) {
        const int t = ty * tiles.tiles_x + tx;
        float m[16], y[4];
        for (int e = 0; e < kWinogradElements; ++e) m[e] = M.at(e * cout + co, 0, t);
        outputTile(m, y);
        for (int r = 0; r < kWinogradTile; ++r)
          for (int c = 0; c < kWinogradTile; ++c) {
            const int oy = kWinogradTile * ty + r, ox = kWinogradTile * tx + c;
            if (oy >= out.height || ox >= out.width) continue;
            const float res = residual ? residual->at(co, oy, ox) : 0.0f;
            out.at(out_c_offset + co, oy, ox) =
                applyEpilogue(epilogue, y[kWinogradTile * r + c] + bias[static_cast<std::size_t>(co)], res);
          }
      }
}

void conv3x3Winograd(const Tensor& in, const ConvWeights& w, Epilogue epilogue,
                     const Tensor* residual, Tensor& out, int out_c_offset) {
  w.validate();
  if (w.kernel != 3 || in.channels != w.cin)
    throw std::invalid_argument("conv3x3Winograd: input " +
                                shapeString(in.channels, in.height, in.width) + ", kernel " +
                                std::to_string(w.kernel) + " with " + std::to_string(w.cin) +
                                " input channels (expected 3x3 and matching channels)");
  if (out.height != in.height || out.width != in.width)
    throw std::invalid_argument("conv3x3Winograd: output " +
                                shapeString(out.channels, out.height, out.width) +
                                ", expected the input's height and width");
  const Tensor M = winogradBatchedProduct(winogradInputTransform(in), winogradFilterTransform(w),
                                          w.cin, w.cout);
  winogradOutputTransform(M, w.bias, epilogue, residual, out, out_c_offset);
}

}  // namespace cnnsvo::kernels
