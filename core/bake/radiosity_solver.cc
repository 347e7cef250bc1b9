#include "core/bake/radiosity_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/util/check.h"

namespace rad {
namespace {

// Safety margin on the measured decay ratio before extrapolating: float noise in the ratio
// (~1e-7 over many texels) is amplified by 1/(1-mu) in the tail; shrinking mu by 1e-5 keeps
// the tail an underestimate (on llvmpipe the furnace at albedo 0.999 converges from below).
constexpr double kRatioMargin = 1e-5;
// Plain passes between extrapolations: the two-step ratio needs D_k and D_{k-2}.
constexpr int kPlainPassesPerExtrapolation = 4;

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

// The hemicubes the gatherer rendered during this pass, when it counts them.
void NoteRendered(const Gatherer* g, int64_t before, PassStats* ps, SolveResult* res) {
  const int64_t now = g->hemicubes_rendered();
  if (before < 0 || now < 0) return;
  ps->rendered = now - before;
  res->total_rendered = std::max<int64_t>(res->total_rendered, 0) + ps->rendered;
}

}  // namespace

absl::StatusOr<SolveResult> SolveRadiosity(const Scene& scene, const Atlas& atlas,
                                           const BakeSettings& settings, Gatherer* gatherer,
                                           const SolveOptions& options) {
  const size_t n = atlas.texels.size();
  SolveResult res;
  res.h.assign(n, vec3(0.0f));
  res.valid.assign(n, 1);
  std::vector<vec3> d_prev(n, vec3(0.0f)), d_prev2(n, vec3(0.0f));  // d_{k-1}, d_{k-2}
  res.lightmap = BuildLightmap(atlas, res.h, res.valid);            // zero: what pass 1 draws with
  if (!scene.HasLightSources()) {
    res.stop_reason = "no_emitters";
    return res;
  }
  const vec3 rho_max = glm::min(scene.MaxAlbedo(), vec3(0.9999f));
  std::vector<GatherPoint> points(n);
  for (size_t i = 0; i < n; ++i)
    points[i] = {atlas.texels[i].position, atlas.texels[i].normal, static_cast<uint32_t>(i)};
  // The smooth-to-interpolate part of H is H - the exact direct term (zero if unknown).
  std::vector<vec3> direct;
  if (settings.interpolation_threshold <= 0 || !gatherer->ExactDirect(points, &direct) ||
      direct.size() != n)
    direct.assign(n, vec3(0.0f));

  // Neighbours in the same chart (8-connected), for the convergence skip.
  auto neighbours_converged = [&](size_t i, const std::vector<uint8_t>& conv) {
    const Texel& t = atlas.texels[i];
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int32_t j =
            atlas.TexelAt(t.page, static_cast<int>(t.x) + dx, static_cast<int>(t.y) + dy);
        if (j >= 0 && atlas.texels[j].chart == t.chart && !conv[j]) return false;
      }
    return true;
  };

  // L1 norms (per channel) of the two-step increments D_j = d_j + d_{j-1}, by pass.
  std::vector<dvec3> pair_l1(settings.max_passes + 2, dvec3(0.0));
  int plain_run = 0;  // plain passes since the last extrapolation (or the start)
  const double rho_top = std::max({rho_max.r, rho_max.g, rho_max.b});
  // Float32 lightmaps: each pass rounds H by about 2^-24; amplified by 1/(1 - rho).
  const double precision_floor = std::ldexp(1.0, -23) / (1.0 - rho_top);
  std::vector<vec3> y(n);
  std::vector<uint8_t> known(n), skip(n), conv(n);
  std::vector<GatherPoint> batch;
  std::vector<size_t> batch_idx;
  std::vector<GatherValue> values;
  for (int pass = 1; pass <= settings.max_passes; ++pass) {
    const auto t0 = std::chrono::steady_clock::now();
    PassStats ps;
    ps.pass = pass;
    const int64_t rendered_before = gatherer->hemicubes_rendered();
    // res.lightmap always holds the previous pass's H, filled and dilated.
    if (auto st = gatherer->SetLightmap(res.lightmap); !st.ok()) return st;
    // Which texels keep their value this pass.
    // Converged: lit, and changed by under tolerance/10 in each of the last two passes (one
    // pass is not enough: between facing surfaces light arrives every other pass).
    if (pass >= 4) {
      for (size_t i = 0; i < n; ++i) {
        const float mag = res.h[i].r + res.h[i].g + res.h[i].b;
        const vec3 a = glm::abs(d_prev[i]), b = glm::abs(d_prev2[i]);
        const double limit = 0.1 * settings.tolerance * mag;
        conv[i] = mag > 0 && a.r + a.g + a.b <= limit && b.r + b.g + b.b <= limit;
      }
    }
    for (size_t i = 0; i < n; ++i) {
      known[i] = 0;
      skip[i] = 0;
      if (!res.valid[i]) {
        skip[i] = 1;
        y[i] = vec3(0.0f);
        ++ps.skipped_invalid;
      } else if (pass >= 4 && settings.tolerance > 0 && neighbours_converged(i, conv)) {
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
        bool interpolate = false;
        if (s < step0) {
          int px[4], py[4], np = 0;
          const bool ox = lx % (2 * s) != 0, oy = ly % (2 * s) != 0;
          if (ox && !oy) {
            px[0] = lx - s;
            py[0] = ly;
            px[1] = lx + s;
            py[1] = ly;
            np = 2;
          } else if (!ox && oy) {
            px[0] = lx;
            py[0] = ly - s;
            px[1] = lx;
            py[1] = ly + s;
            np = 2;
          } else {
            px[0] = lx - s;
            py[0] = ly - s;
            px[1] = lx + s;
            py[1] = ly - s;
            px[2] = lx - s;
            py[2] = ly + s;
            px[3] = lx + s;
            py[3] = ly + s;
            np = 4;
          }
          vec3 vals[4];
          vec3 mean_h(0.0f);
          bool all = true;
          for (int k = 0; k < np && all; ++k) {
            const int32_t j = atlas.TexelAt(t.page, ch.x0 + px[k], ch.y0 + py[k]);
            all = j >= 0 && atlas.texels[j].chart == t.chart && known[j] && res.valid[j];
            if (all) {
              vals[k] = y[j] - direct[j];
              mean_h += y[j];
            }
          }
          if (all) {
            vec3 mean(0.0f);
            for (int k = 0; k < np; ++k) mean += vals[k];
            mean /= static_cast<float>(np);
            mean_h /= static_cast<float>(np);
            bool agree = true;
            for (int k = 0; k < np && agree; ++k)
              for (int c = 0; c < 3; ++c)
                agree &=
                    std::fabs(vals[k][c] - mean[c]) <= settings.interpolation_threshold * mean_h[c];
            if (agree) {
              y[i] = glm::max(mean + direct[i], vec3(0.0f));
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
      res.lightmap = BuildLightmap(atlas, res.h, res.valid);
      res.stop_reason = "no_emitter_reachable";
      res.total_gathered += ps.gathered;
      res.total_interpolated += ps.interpolated;
      ps.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      NoteRendered(gatherer, rendered_before, &ps, &res);
      res.passes.push_back(ps);
      if (options.on_pass) options.on_pass(ps);
      break;
    }
    ps.residual = sum_y > 0 ? (l1_d.r + l1_d.g + l1_d.b) / sum_y : 0;
    // Two-step increments D_k = d_k + d_{k-1} see through the oscillating (-lambda) modes of
    // facing surfaces, which a one-step ratio extrapolates wrongly.
    ++plain_run;
    dvec3 l1_pair(0.0);
    for (size_t i = 0; i < n; ++i) l1_pair += glm::abs(dvec3(d[i]) + dvec3(d_prev[i]));
    pair_l1[pass] = l1_pair;
    const bool measured = plain_run >= kPlainPassesPerExtrapolation;
    ps.ratio_measured = measured;
    double err = 0;
    vec3 tail_factor(0.0f);
    for (int c = 0; c < 3; ++c) {
      if (measured && pair_l1[pass - 2][c] > 0) {
        // mu = lambda^2, clamped by the albedo bound; error = |D_k| mu / (1 - mu).
        const double mu = std::min(static_cast<double>(rho_max[c]) * rho_max[c],
                                   l1_pair[c] / pair_l1[pass - 2][c]);
        ps.ratio[c] = static_cast<float>(std::sqrt(mu));
        err += l1_pair[c] * mu / (1 - mu);
        const double m = mu * (1 - kRatioMargin);
        tail_factor[c] = static_cast<float>(m / (1 - m));
      } else {
        // The bound: the gather contracts by at most the largest albedo.
        ps.ratio[c] = rho_max[c];
        err += l1_d[c] * rho_max[c] / (1 - rho_max[c]);
      }
    }
    // Never claim better than float32 lightmaps can hold.
    const double estimate = sum_y > 0 ? err / sum_y : 0;
    ps.estimated_error = std::max(estimate, precision_floor);
    const bool extrapolate = settings.extrapolate && measured;
    if (extrapolate) {
      for (size_t i = 0; i < n; ++i)
        y[i] = glm::max(y[i] + (d[i] + d_prev[i]) * tail_factor, vec3(0.0f));
      ps.extrapolated = true;
      plain_run = 0;
    }
    res.h = y;
    res.lightmap = BuildLightmap(atlas, res.h, res.valid);
    d_prev2.swap(d_prev);
    d_prev = d;
    ps.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.total_gathered += ps.gathered;
    res.total_interpolated += ps.interpolated;
    res.total_skipped += ps.skipped_converged + ps.skipped_invalid;
    NoteRendered(gatherer, rendered_before, &ps, &res);
    res.passes.push_back(ps);
    if (options.on_pass) options.on_pass(ps);
    if (options.on_pass_lightmap) options.on_pass_lightmap(ps, res.lightmap);
    if (ps.estimated_error < settings.tolerance) {
      res.stop_reason = "tolerance";
      break;
    }
    if (estimate < precision_floor && !ps.extrapolated) {
      res.stop_reason = "precision_floor";  // float32 lightmaps cannot get closer
      break;
    }
    if (pass == settings.max_passes) res.stop_reason = "max_passes";
  }
  for (uint8_t v : res.valid) res.invalid_texels += v ? 0 : 1;
  return res;
}

}  // namespace rad
