#include "core/radiosity_solver.h"

#include <chrono>
#include <cmath>

#include "core/check.h"

namespace rad {
namespace {

// Safety margin on the measured decay ratio before extrapolating: float noise in the ratio
// (~1e-7) is amplified by 1/(1-r) in the tail; shrinking r by 1e-5 keeps the tail an
// underestimate (the furnace at albedo 0.999 then converges from below, never above).
constexpr double kRatioMargin = 1e-5;

absl::Status GatherSharded(Gatherer* g, const std::vector<GatherPoint>& pts, int shards,
                           std::vector<GatherValue>* out) {
  out->clear();
  if (pts.empty()) return absl::OkStatus();
  const size_t n = pts.size();
  const size_t parts = std::max<size_t>(1, std::min<size_t>(shards, n));
  std::vector<GatherValue> part_out;
  for (size_t s = 0; s < parts; ++s) {
    const size_t b = n * s / parts, e = n * (s + 1) / parts;
    std::vector<GatherPoint> part(pts.begin() + b, pts.begin() + e);
    if (auto st = g->Gather(part, &part_out); !st.ok()) return st;
    RAD_CHECK_EQ(part_out.size(), part.size());
    out->insert(out->end(), part_out.begin(), part_out.end());
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<SolveResult> SolveRadiosity(const Scene& scene, const Atlas& atlas,
                                           const BakeSettings& settings, Gatherer* gatherer,
                                           const SolveOptions& options) {
  const size_t n = atlas.texels.size();
  SolveResult res;
  res.h.assign(n, vec3(0.0f));
  res.valid.assign(n, 1);
  std::vector<vec3> d_prev(n, vec3(0.0f));
  if (!scene.HasEmitters()) {
    res.stop_reason = "no_emitters";
    res.lightmap = BuildLightmap(atlas, res.h, res.valid);
    return res;
  }
  const vec3 rho_max = glm::min(scene.MaxAlbedo(), vec3(0.9999f));
  std::vector<GatherPoint> points(n);
  for (size_t i = 0; i < n; ++i) points[i] = {atlas.texels[i].position, atlas.texels[i].normal};

  // Neighbours in the same chart (8-connected), for the convergence skip.
  auto neighbours_converged = [&](size_t i, const std::vector<uint8_t>& conv) {
    const Texel& t = atlas.texels[i];
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int32_t j = atlas.TexelAt(t.page, static_cast<int>(t.x) + dx, static_cast<int>(t.y) + dy);
        if (j >= 0 && atlas.texels[j].chart == t.chart && !conv[j]) return false;
      }
    return true;
  };

  dvec3 l1_prev_d(0.0);
  bool prev_plain = false;
  std::vector<vec3> y(n);
  std::vector<uint8_t> known(n), skip(n), conv(n);
  std::vector<GatherPoint> batch;
  std::vector<size_t> batch_idx;
  std::vector<GatherValue> values;
  for (int pass = 1; pass <= settings.max_passes; ++pass) {
    const auto t0 = std::chrono::steady_clock::now();
    PassStats ps;
    ps.pass = pass;
    res.lightmap = BuildLightmap(atlas, res.h, res.valid);
    if (auto st = gatherer->SetLightmap(res.lightmap); !st.ok()) return st;
    // Which texels keep their value this pass.
    if (pass >= 3) {
      for (size_t i = 0; i < n; ++i) {
        const float mag = res.h[i].r + res.h[i].g + res.h[i].b;
        const float chg = std::fabs(d_prev[i].r) + std::fabs(d_prev[i].g) + std::fabs(d_prev[i].b);
        conv[i] = chg <= 0.1 * settings.tolerance * mag;
      }
    }
    for (size_t i = 0; i < n; ++i) {
      known[i] = 0;
      skip[i] = 0;
      if (!res.valid[i]) {
        skip[i] = 1;
        y[i] = vec3(0.0f);
        ++ps.skipped_invalid;
      } else if (pass >= 3 && settings.tolerance > 0 && neighbours_converged(i, conv)) {
        skip[i] = 1;
        known[i] = 1;
        y[i] = res.h[i];
        ++ps.skipped_converged;
      }
    }
    // Adaptive levels, coarse to fine.
    const int step0 = settings.interpolation_threshold > 0 ? settings.adaptive_step : 1;
    for (int s = step0; s >= 1; s /= 2) {
      batch.clear();
      batch_idx.clear();
      for (size_t i = 0; i < n; ++i) {
        if (skip[i]) continue;
        const Texel& t = atlas.texels[i];
        const Chart& ch = atlas.charts[t.chart];
        const int lx = static_cast<int>(t.x) - ch.x0, ly = static_cast<int>(t.y) - ch.y0;
        if (lx % s != 0 || ly % s != 0) continue;
        if (s < step0 && lx % (2 * s) == 0 && ly % (2 * s) == 0) continue;  // coarser level
        if (known[i]) continue;
        bool interpolate = false;
        if (s < step0) {
          int px[4], py[4], np = 0;
          const bool ox = lx % (2 * s) != 0, oy = ly % (2 * s) != 0;
          if (ox && !oy) {
            px[0] = lx - s; py[0] = ly; px[1] = lx + s; py[1] = ly; np = 2;
          } else if (!ox && oy) {
            px[0] = lx; py[0] = ly - s; px[1] = lx; py[1] = ly + s; np = 2;
          } else {
            px[0] = lx - s; py[0] = ly - s; px[1] = lx + s; py[1] = ly - s;
            px[2] = lx - s; py[2] = ly + s; px[3] = lx + s; py[3] = ly + s; np = 4;
          }
          vec3 vals[4];
          bool all = true;
          for (int k = 0; k < np && all; ++k) {
            const int32_t j = atlas.TexelAt(t.page, ch.x0 + px[k], ch.y0 + py[k]);
            all = j >= 0 && atlas.texels[j].chart == t.chart && known[j] && res.valid[j];
            if (all) vals[k] = y[j];
          }
          if (all) {
            vec3 mean(0.0f);
            for (int k = 0; k < np; ++k) mean += vals[k];
            mean /= static_cast<float>(np);
            bool agree = true;
            for (int k = 0; k < np && agree; ++k)
              for (int c = 0; c < 3; ++c)
                agree &= std::fabs(vals[k][c] - mean[c]) <= settings.interpolation_threshold * mean[c];
            if (agree) {
              y[i] = mean;
              known[i] = 1;
              interpolate = true;
              ++ps.interpolated;
            }
          }
        }
        if (!interpolate) {
          batch.push_back(points[i]);
          batch_idx.push_back(i);
        }
      }
      if (auto st = GatherSharded(gatherer, batch, options.shards, &values); !st.ok()) return st;
      for (size_t k = 0; k < batch_idx.size(); ++k) {
        const size_t i = batch_idx[k];
        y[i] = values[k].h;
        known[i] = 1;
        if (pass == 1 && values[k].backface > 0.5f) {
          res.valid[i] = 0;  // inside geometry: filled from neighbours, never gathered again
          y[i] = vec3(0.0f);
        }
      }
      ps.gathered += static_cast<int64_t>(batch_idx.size());
    }
    // Residual, decay ratio, error estimate.
    dvec3 l1_d(0.0), l1_y(0.0);
    std::vector<vec3> d(n);
    for (size_t i = 0; i < n; ++i) {
      if (!res.valid[i]) {
        d[i] = vec3(0.0f);
        continue;
      }
      d[i] = y[i] - res.h[i];
      l1_d += glm::abs(dvec3(d[i]));
      l1_y += glm::abs(dvec3(y[i]));
    }
    const double sum_y = l1_y.r + l1_y.g + l1_y.b;
    if (pass == 1 && sum_y == 0) {
      res.h = y;
      res.stop_reason = "no_emitter_reachable";
      ps.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      res.passes.push_back(ps);
      if (options.on_pass) options.on_pass(ps);
      break;
    }
    ps.residual = sum_y > 0 ? (l1_d.r + l1_d.g + l1_d.b) / sum_y : 0;
    ps.ratio_measured = prev_plain;
    double err = 0;
    for (int c = 0; c < 3; ++c) {
      double r = rho_max[c];
      if (prev_plain && l1_prev_d[c] > 0) r = std::min(r, l1_d[c] / l1_prev_d[c]);
      ps.ratio[c] = static_cast<float>(r);
      err += l1_d[c] * r / (1 - r);
    }
    ps.estimated_error = sum_y > 0 ? err / sum_y : 0;
    const bool extrapolate = settings.extrapolate && prev_plain;
    if (extrapolate) {
      vec3 tail;
      for (int c = 0; c < 3; ++c) {
        const double r = ps.ratio[c] * (1 - kRatioMargin);
        tail[c] = static_cast<float>(r / (1 - r));
      }
      for (size_t i = 0; i < n; ++i) y[i] = glm::max(y[i] + d[i] * tail, vec3(0.0f));
      ps.extrapolated = true;
    }
    prev_plain = !extrapolate;
    l1_prev_d = l1_d;
    res.h = y;
    d_prev = d;
    ps.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.total_gathered += ps.gathered;
    res.total_interpolated += ps.interpolated;
    res.total_skipped += ps.skipped_converged + ps.skipped_invalid;
    res.passes.push_back(ps);
    if (options.on_pass) options.on_pass(ps);
    if (ps.estimated_error < settings.tolerance) {
      res.stop_reason = "tolerance";
      break;
    }
    if (pass == settings.max_passes) res.stop_reason = "max_passes";
  }
  for (uint8_t v : res.valid) res.invalid_texels += v ? 0 : 1;
  res.lightmap = BuildLightmap(atlas, res.h, res.valid);
  return res;
}

}  // namespace rad
